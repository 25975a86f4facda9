"""The paper's own Table I, printed beside ours and always labelled as the paper's (never measured here).

Source: *Adaptive Linear Path Model-Based Diffusion*, Table I: the per-step reward of
open-loop trajectory optimization on six Brax tasks, mean and std over 5 seeds, with the paper's
bold. The paper gives its budget only as "the same diffusion steps T, horizon H, and sampling number"
for every method; ``N = 2048, T = 100, H = 50`` (our ``paper`` scale) are the MBD reference code's
defaults, not numbers the paper states.
"""

from __future__ import annotations

PAPER_TITLE = "Adaptive Linear Path Model-Based Diffusion"
PAPER_SOURCE = f"{PAPER_TITLE}, Table I (5 seeds; the same T, H and N for every method, values not given)"
"""Where :data:`PAPER_TABLE` comes from (recorded in ``table1.json``)."""

PAPER_COLUMNS = (("cem", "CEM"), ("mppi", "MPPI"), ("vp", "VP-MBD"), ("lp", "LP-MBD"))
"""The paper's columns: ``(method name, the paper's label)``, in the paper's order."""
PAPER_COLUMN_OF = {m: column for column in ("cem", "mppi", "vp") for m in (column, f"{column}-ref")} | {"lp": "lp"}
"""The paper's column a registered method stands for (ours or the MBD reference code's variant)."""
DIFFUSION_COLUMNS = ("vp", "lp")
"""The paper's diffusion columns (each above MPPI on every row of the paper's table)."""
PAPER_ROWS = (("ant", "Ant"), ("hopper", "Hopper"), ("halfcheetah", "HalfCheetah"))
PAPER_ROWS += (("walker2d", "Walker2D"), ("reacher", "Reacher"), ("pusher", "Pusher"))
"""The paper's rows: ``(task name, the paper's label)``, in the paper's order."""

PAPER_TABLE = {
    "ant": {
        "cem": (3.80, 0.43, True),
        "mppi": (2.06, 0.44, False),
        "vp": (3.67, 0.29, False),
        "lp": (3.76, 0.15, False),
    },
    "hopper": {
        "cem": (2.24, 0.05, False),
        "mppi": (2.31, 0.05, False),
        "vp": (2.74, 0.03, False),
        "lp": (2.74, 0.01, True),
    },
    "halfcheetah": {
        "cem": (1.65, 2.33, False),
        "mppi": (2.10, 0.11, False),
        "vp": (2.53, 0.31, False),
        "lp": (2.73, 0.12, True),
    },
    "walker2d": {
        "cem": (2.07, 0.02, False),
        "mppi": (2.08, 0.04, False),
        "vp": (2.31, 0.02, False),
        "lp": (2.36, 0.02, True),
    },
    "reacher": {
        "cem": (-0.28, 0.04, False),
        "mppi": (-0.81, 0.06, False),
        "vp": (-0.17, 0.04, True),
        "lp": (-0.17, 0.04, True),
    },
    "pusher": {
        "cem": (-0.95, 0.11, False),
        "mppi": (-3.47, 0.26, False),
        "vp": (-0.53, 0.11, True),
        "lp": (-0.74, 0.10, False),
    },
}
"""The paper's Table I: ``task -> method -> (mean, std, bold in the paper)`` of the per-step
reward over 5 seeds (:data:`PAPER_SOURCE`)."""


def paper_leaders(task: str) -> tuple[str, ...]:
    """The paper's columns with the highest mean on ``task`` (ties share it: VP and LP on hopper and reacher)."""
    row = PAPER_TABLE[task]
    top = max(v[0] for v in row.values())
    return tuple(m for m, v in row.items() if v[0] == top)


def ordering_check(rows: dict, methods) -> dict | None:
    """Whether our table orders each of the paper's rows as the paper does, from ``assemble``'s ``rows``.

    Two things per row: the method with the highest mean is one of the paper's leaders
    (:func:`paper_leaders`), and both diffusion columns have a higher mean than MPPI (as on every row of
    the paper). Only for a selection of methods that stands for the paper's four columns once each
    (:data:`PAPER_COLUMN_OF`); None otherwise.

    Returns:
      ``{"columns": {paper column: method}, "rows": {task: {"leader", "paper_leaders", "leader_matches",
      "diffusion_above_mppi", "matches"}}, "matching_rows": k, "rows_compared": n}`` over the tasks of the
      paper's table that have every column's mean.
    """
    columns = {PAPER_COLUMN_OF[m]: m for m in methods if m in PAPER_COLUMN_OF}
    if len(columns) != len(PAPER_COLUMNS) or sum(m in PAPER_COLUMN_OF for m in methods) != len(PAPER_COLUMNS):
        return None
    out = {}
    for task, row in rows.items():
        means = {c: row["methods"][m]["score"]["mean"] for c, m in columns.items()}
        if task not in PAPER_TABLE or any(v is None for v in means.values()):
            continue
        leader, theirs = max(means, key=means.get), paper_leaders(task)
        above = all(means[c] > means["mppi"] for c in DIFFUSION_COLUMNS)
        matches = leader in theirs
        out[task] = {
            "leader": columns[leader],
            "paper_leaders": list(theirs),
            "leader_matches": matches,
            "diffusion_above_mppi": above,
            "matches": matches and above,
        }
    return {
        "columns": columns,
        "rows": out,
        "matching_rows": sum(r["matches"] for r in out.values()),
        "rows_compared": len(out),
    }


def ordering_markdown(check: dict | None, method_labels: dict, task_labels: dict) -> list[str]:
    """``table1.md``'s lines comparing each row's ordering with the paper's (:func:`ordering_check`); none
    without a check."""
    if check is None or not check["rows"]:
        return []
    paper_labels = dict(PAPER_COLUMNS)
    lines = [
        "## Row orderings against the paper's",
        "",
        "Per row: which method has the highest mean (the paper's leader in brackets), and whether both diffusion "
        "methods are above MPPI (as on every row of the paper's table). The paper's columns are "
        + ", ".join(f"{paper_labels[c]}: {method_labels[m]}" for c, m in check["columns"].items())
        + f". Rows ordered as in the paper: {check['matching_rows']} of {check['rows_compared']}.",
        "",
        "| Task | leader (paper's) | diffusion above MPPI | ordered as in the paper |",
        "|---|---|---|---|",
    ]
    for task, r in check["rows"].items():
        theirs = " or ".join(paper_labels[c] for c in r["paper_leaders"])
        lines.append(
            f"| {task_labels.get(task, task)} | {method_labels[r['leader']]} ({theirs}) | "
            f"{'yes' if r['diffusion_above_mppi'] else 'no'} | {'yes' if r['matches'] else 'no'} |"
        )
    return lines


def paper_record() -> dict:
    """The paper's table as JSON (``table1.json``'s ``paper`` entry): its source and ``{task: {method: stats}}``."""
    rows = {t: {m: {"mean": v[0], "std": v[1], "bold": v[2]} for m, v in r.items()} for t, r in PAPER_TABLE.items()}
    return {"source": PAPER_SOURCE, "rows": rows}


def paper_markdown() -> list[str]:
    """The lines of ``table1.md``'s block with the paper's table (heading, source, table; bold as in the paper)."""
    lines = [
        "## The paper's Table I (for reference; not measured here)",
        "",
        f"From the paper *{PAPER_TITLE}*, Table I: 5 seeds, the same T, H and N for every method (the paper gives "
        "no values; N = 2048, T = 100, H = 50, our paper scale, are the MBD reference code's defaults); bold as in "
        "the paper.",
        "",
        "| Task | " + " | ".join(label for _, label in PAPER_COLUMNS) + " |",
        "|---" * (len(PAPER_COLUMNS) + 1) + "|",
    ]
    for task, label in PAPER_ROWS:
        cells = []
        for method, _ in PAPER_COLUMNS:
            mean, std, bold = PAPER_TABLE[task][method]
            text = f"{mean:.2f} ± {std:.2f}"
            cells.append(f"**{text}**" if bold else text)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return lines

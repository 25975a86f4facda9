"""The table from the cells: per-row statistics and the best method, ``table1.md`` and the terminal summary.

Rows follow :data:`alpmbd.tasks.brax_tasks.TASK_SPECS` (the paper's order), columns
:data:`alpmbd.methods.METHOD_SPECS` (registry order), both restricted to the selection;
labels come from the same registries. The paper's own table is a separate block
(:mod:`alpmbd.experiments.table1.paper`).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections import Counter
from collections.abc import Iterable

from alpmbd import methods as methods_lib
from alpmbd.experiments.common import mean_std, t_interval
from alpmbd.experiments.table1.config import Table1Config
from alpmbd.experiments.table1.paper import ordering_check, ordering_markdown, paper_markdown
from alpmbd.tasks import brax_tasks


def ordered(selected: Iterable[str], order: Iterable[str]) -> list[str]:
    """``selected`` in the order of ``order``; names ``order`` lacks follow, as given (none is dropped)."""
    selected, order = list(selected), list(order)
    return [x for x in order if x in selected] + [x for x in selected if x not in order]


def method_order(methods: Iterable[str]) -> list[str]:
    """``methods`` in the registry's order (Table I's columns)."""
    return ordered(methods, methods_lib.method_names())


def task_order(tasks: Iterable[str]) -> list[str]:
    """``tasks`` in the paper's row order (Table I's rows)."""
    return ordered(tasks, brax_tasks.TABLE_TASKS)


def method_labels(methods: Iterable[str]) -> dict[str, str]:
    """``{method: label}`` from the registry (the name itself for a method no longer registered)."""
    specs = methods_lib.METHOD_SPECS
    return {m: specs[m].label if m in specs else m for m in methods}


def task_labels(tasks: Iterable[str]) -> dict[str, str]:
    """``{task: label}`` from :data:`alpmbd.tasks.brax_tasks.TASK_SPECS`."""
    specs = brax_tasks.TASK_SPECS
    return {t: specs[t].label if t in specs else t for t in tasks}


PROTOCOL_TEXT = {
    "ours": "this library's baselines (CEM with the std adapted to its top 10%, MPPI at std 0.3) and VP-MBD with "
    "the paper's Eq. 7 std.",
    "paper": "as the MBD reference code runs it: its CEM (the mean of the top 10 samples, a fixed std 1.0), its "
    "MPPI (a fixed std 1.0) and VP-MBD with its std sqrt(1 - abar).",
}
TEMPERATURE_SOURCE = {
    "ours": "each task's own, chosen on seeds 100-104, see `docs/brax.md`",
    "paper": "the MBD reference code's",
}
"""One sentence per protocol (:data:`~alpmbd.experiments.table1.config.PROTOCOLS`) for ``table1.md``, and where
its temperatures come from."""


def assemble(config: Table1Config, cells: dict) -> dict:
    """The table from cell records ``{(task, method, seed): record}``: per-row stats and the best method."""
    rows = {}
    for task in config.tasks:
        row = {}
        for method in config.methods:
            recs = [cells.get((task, method, s)) for s in config.seed_range]
            recs = [r for r in recs if r is not None]
            row[method] = {
                "score": mean_std(r["score"] for r in recs),
                "per_seed": [r["score"] for r in recs],
                "seeds_done": len(recs),
                "nonfinite_finals": sum(r["score"] is None for r in recs),
                "best_sample_reward": mean_std(r["best_sample_reward"] for r in recs),
                "solve_s": mean_std(r["solve_s"] for r in recs),
                "compile_s": max((r["compile_s"] for r in recs), default=None),
                "devices": sorted({r["devices"] for r in recs}),
            }
        zero_by_seed = {}  # the zero-action score depends on the seed only
        for m in config.methods:
            for s in config.seed_range:
                if (r := cells.get((task, m, s))) is not None:
                    zero_by_seed[s] = r["zero_action_score"]
        rows[task] = {
            "methods": row,
            "best": best_methods({m: row[m]["score"] for m in config.methods}),
            "zero_action": mean_std(zero_by_seed[s] for s in sorted(zero_by_seed)),
            "paired": paired_differences(config, cells, task),
        }
    return rows


def best_methods(stats: dict[str, dict]) -> list[str]:
    """The methods of ``{method: mean_std stats}`` whose mean is the highest to 2 decimals (a row's bold; ties
    share it); none without data."""
    means = {m: s["mean"] for m, s in stats.items() if s["mean"] is not None}
    best_value = max((round(v, 2) for v in means.values()), default=None)
    return [m for m, v in means.items() if round(v, 2) == best_value]


def paired_differences(config: Table1Config, cells: dict, task: str, level: float = 0.95) -> list[dict]:
    """Every pair of methods on ``task``, compared seed by seed (all methods of a seed start from one state).

    For methods ``a`` before ``b`` in the registry's order, over the seeds where both scores
    are finite: ``score(a) - score(b)``'s mean and Student-t ``level`` interval
    (:func:`~alpmbd.experiments.common.t_interval`; None bounds below two seeds), ``n`` seeds
    and ``wins``, the seeds where ``a`` scored higher.

    Returns:
      ``[{"a", "b", "mean", "low", "high", "n", "wins"}, ...]`` in ``itertools.combinations`` order.
    """
    out = []
    for a, b in itertools.combinations(method_order(config.methods), 2):
        pairs = []
        for s in config.seed_range:
            ra, rb = cells.get((task, a, s)), cells.get((task, b, s))
            if ra is not None and rb is not None and ra["score"] is not None and rb["score"] is not None:
                pairs.append((ra["score"], rb["score"]))
        diff = t_interval((x - y for x, y in pairs), level)
        out.append({"a": a, "b": b, **diff, "wins": sum(x > y for x, y in pairs)})
    return out


NOT_RECORDED = "not recorded"
"""The label of a cell record without ``code_revision`` or ``machine`` (written before records held them)."""


def revision_label(revision: dict | None) -> str:
    """A cell's ``code_revision`` as one label: the commit (``+dirty`` when tracked files differed), else a phrase.

    ``None`` (no field) is :data:`NOT_RECORDED`; a commit of ``None`` (not run from a git checkout) is
    ``no git checkout``.
    """
    if revision is None:
        return NOT_RECORDED
    if revision.get("commit") is None:
        return "no git checkout"
    return revision["commit"] + ("+dirty" if revision.get("dirty") else "")


def machine_label(machine: dict | None) -> str:
    """A cell's ``machine`` (:func:`alpmbd.provenance.machine`) as one label: ``CPU model, K logical cores``.

    ``None`` (no field) is :data:`NOT_RECORDED`.
    """
    if machine is None:
        return NOT_RECORDED
    return f"{machine.get('cpu') or 'unknown CPU'}, {machine.get('logical_cores', '?')} logical cores"


def _count(labels: Iterable[str]) -> dict[str, int]:
    """``{label: occurrences}``, most first, ties by label."""
    return dict(sorted(Counter(labels).items(), key=lambda kv: (-kv[1], kv[0])))


def code_revisions(cells: dict) -> dict[str, int]:
    """``{revision label: number of cells}`` over cell records ``{(task, method, seed): record}``, most cells first.

    Labels are :func:`revision_label`'s, so a table assembled from cells of several sessions says which code
    solved them.
    """
    return _count(revision_label(r.get("code_revision")) for r in cells.values())


def cells_seconds(cells: dict) -> float:
    """Seconds of solving and compiling summed over cell records ``{(task, method, seed): record}``.

    A process compiles each task and method once, and each of its cells records that compile's
    ``compile_s``; only the cell that paid for it (``compiled_in_this_cell``; records without the
    flag count it) adds it, so a compile shared by five seeds is counted once, not five times.
    """
    return float(
        sum(r["solve_s"] + (r["compile_s"] if r.get("compiled_in_this_cell", True) else 0.0) for r in cells.values())
    )


def cell_machines(cells: dict) -> dict[str, int]:
    """``{machine label: number of cells}`` (:func:`machine_label`) over cell records, most cells first.

    A cell's timings are those of the machine that solved it, which need not be the one that assembled the table.
    """
    return _count(machine_label(r.get("machine")) for r in cells.values())


def _fmt_counts(counts: dict[str, int]) -> str:
    """``Intel Xeon, 2 logical cores (4 cells), not recorded (93 cells)``."""
    return ", ".join(f"{k} ({n} cell{'' if n == 1 else 's'})" for k, n in counts.items())


def _fmt_revisions(counts: dict[str, int]) -> str:
    """``9fa7d42 (4 cells), not recorded (93 cells)``: commits shortened to 7 hex digits."""

    def short(label: str) -> str:
        sha, _, dirty = label.partition("+")
        return (sha[:7] + ("+" + dirty if dirty else "")) if len(sha) == 40 else label

    return _fmt_counts({short(k): n for k, n in counts.items()})


def _fmt_paired(p: dict) -> str:
    """``+0.19 [+0.07, +0.31] 3/3``: mean difference, interval (bold when it excludes 0), wins of ``a``."""
    if p["n"] == 0:
        return "n/a"
    if p["low"] is None:
        return f"{p['mean']:+.3f} ({p['wins']}/1)"
    text = f"{p['mean']:+.3f} [{p['low']:+.3f}, {p['high']:+.3f}]"
    if p["low"] > 0 or p["high"] < 0:
        text = f"**{text}**"
    return f"{text} {p['wins']}/{p['n']}"


def _fmt(stats: dict) -> str:
    """``mean ± std`` to 2 decimals, or ``n/a`` without data."""
    if stats["mean"] is None:
        return "n/a"
    return f"{stats['mean']:.2f} ± {stats['std']:.2f}"


def _temperatures_text(config: Table1Config, meta: dict, tasks: list[str], row_labels: dict) -> str:
    """`` Temperatures: Ant 1, Hopper 0.1* (...)`` of the tasks ``meta["temperatures"]`` holds ("" without any):
    a star marks a value set by ``--temperature``, the others are the protocol's."""
    temperatures = meta.get("temperatures") or {}
    per_task = dict(config.temperatures)
    set_here = {t for t in tasks if config.temperature is not None or t in per_task}
    known = [f"{row_labels[t]} {temperatures[t]:g}{'*' if t in set_here else ''}" for t in tasks if t in temperatures]
    if not known:
        return ""
    notes = [f"the protocol's: {TEMPERATURE_SOURCE[config.protocol]}"] if set(tasks) - set_here else []
    notes += ["* set by --temperature"] if set_here else []
    return f" Temperatures: {', '.join(known)} ({'; '.join(notes)})."


def format_markdown(config: Table1Config, rows: dict, meta: dict) -> str:
    """``table1.md``: our table (bold = best mean per row at 2 decimals), timings, the paper's table."""
    b = config.budget
    tasks = task_order(config.tasks)
    config = dataclasses.replace(config, methods=tuple(method_order(config.methods)))
    labels, row_labels = method_labels(config.methods), task_labels(tasks)
    head = "| Task | " + " | ".join(labels[m] for m in config.methods) + " | zero actions |"
    sep = "|---" * (len(config.methods) + 2) + "|"
    lines = [
        "# Table I: per-step reward of open-loop trajectory optimization on Brax",
        "",
        f"Protocol `{config.protocol}`: {PROTOCOL_TEXT[config.protocol]}"
        + _temperatures_text(config, meta, tasks, row_labels),
        "",
        f"Measured by `alpmbd table1` ({config.scale} scale): N = {b.num_samples} samples, T = {b.T} levels "
        f"({b.T - 1} iterations), H = {b.horizon}, the same for every method; mean ± std over "
        f"{config.seeds} seed{'' if config.seeds == 1 else 's'} (population std); "
        "bold = best mean in the row (to 2 decimals). "
        f"Devices: {meta['devices']} x {meta['platform']}.",
        "",
        head,
        sep,
    ]
    for task in tasks:
        row = rows[task]
        cells = []
        for m in config.methods:
            text = _fmt(row["methods"][m]["score"])
            n = row["methods"][m]["seeds_done"]
            if n < config.seeds:
                text += f" ({n}/{config.seeds} seeds)"
            cells.append(f"**{text}**" if m in row["best"] else text)
        lines.append(f"| {row_labels[task]} | " + " | ".join(cells) + f" | {_fmt(row['zero_action'])} |")
    lines += [
        "",
        "The best sample's score, from the same cells: the per-step reward of the best action sequence the "
        "sampler scored at any level (mean ± std over the seeds; bold = best mean in the row). The table above "
        "scores the returned mean sequence, the convention of the paper and of the MBD reference code; the mean "
        "of good samples need not be good itself (it can cut between two of them). A user who plans open-loop "
        "and executes the plan should keep the best sample: it is a sequence whose reward was measured.",
        "",
        head.replace(" | zero actions |", " |"),
        sep[: -len("|---|")] + "|",
    ]
    for task in tasks:
        best_samples = {m: rows[task]["methods"][m]["best_sample_reward"] for m in config.methods}
        bold = best_methods(best_samples)
        cells = [f"**{_fmt(best_samples[m])}**" if m in bold else _fmt(best_samples[m]) for m in config.methods]
        lines.append(f"| {row_labels[task]} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Wall time per cell: solve seconds (mean over seeds, after compile) / compile seconds (once per task and "
        "method in a process).",
        "",
        "| Task | " + " | ".join(labels[m] for m in config.methods) + " |",
        "|---" * (len(config.methods) + 1) + "|",
    ]
    for task in tasks:
        cells = []
        for m in config.methods:
            r = rows[task]["methods"][m]
            if r["solve_s"]["mean"] is None:
                cells.append("n/a")
            else:
                cells.append(f"{r['solve_s']['mean']:.1f} s / {r['compile_s']:.1f} s")
        lines.append(f"| {row_labels[task]} | " + " | ".join(cells) + " |")
    pairs = list(itertools.combinations(config.methods, 2))
    if pairs:
        lines += [
            "",
            "Paired by seed (every method of a seed starts from the same initial state): the first method's score "
            "minus the second's, mean over the seeds both finished, its 95% Student-t interval (bold: the interval "
            "excludes 0) and the seeds the first won.",
            "",
            "| Task | " + " | ".join(f"{labels[a]} − {labels[b]}" for a, b in pairs) + " |",
            "|---" * (len(pairs) + 1) + "|",
        ]
        for task in tasks:
            by_pair = {(p["a"], p["b"]): p for p in rows[task]["paired"]}
            lines.append(f"| {row_labels[task]} | " + " | ".join(_fmt_paired(by_pair[ab]) for ab in pairs) + " |")
    if meta.get("sweep_wall_s") is not None:
        lines += [
            "",
            f"This invocation: {meta['cells_run']} cells run, {meta['cells_reused']} reused from disk, "
            f"{meta['sweep_wall_s']:.0f} s wall in total (compiles, renders and plots included).",
        ]
    if meta.get("cells_wall_s") is not None:
        machine = meta.get("machine") or {}
        lines += [
            "",
            f"Cells in this table: {meta['cells_wall_s']:.0f} s of solve and compile time summed over the finished "
            f"cells (each cell's own measurement, whichever run made it); "
            f"{len(meta.get('cells_missing', []))} cells missing. Assembled on: {machine_label(machine)}, "
            f"{machine.get('os', 'unknown OS')}.",
        ]
        if meta.get("cells_machines"):
            lines[-1] += f" Machines that solved them: {_fmt_counts(meta['cells_machines'])}."
        if meta.get("cells_code_revisions"):
            lines[-1] += f" Code revisions that solved them: {_fmt_revisions(meta['cells_code_revisions'])}."
    if ordering := ordering_markdown(ordering_check(rows, config.methods), labels, row_labels):
        lines += ["", *ordering]
    lines += ["", *paper_markdown()]
    return "\n".join(lines) + "\n"


def format_summary(payload: dict) -> str:
    """A short plain-text view of the table (a ``table1.json`` payload) for the terminal."""
    methods = method_order(payload["methods"])
    labels = method_labels(methods) | payload.get("labels", {}).get("methods", {})
    lines = [f"{'task':<12} " + " ".join(f"{labels[m]:>16}" for m in methods) + f" {'zero actions':>16}"]
    for task in task_order(payload["tasks"]):
        row = payload["rows"][task]
        cells = []
        for m in methods:
            text = _fmt(row["methods"][m]["score"]).replace("±", "+-")
            cells.append(f"{('*' + text) if m in row['best'] else text:>16}")
        lines.append(f"{task:<12} " + " ".join(cells) + f" {_fmt(row['zero_action']).replace('±', '+-'):>16}")
    b = payload["budget"]
    lines.append(
        f"(* = best; N={b['num_samples']}, T={b['T']}, H={b['horizon']}; {payload['cells_run']} cells run, "
        f"{payload['cells_reused']} reused; {payload['sweep_wall_s']:.0f} s)"
    )
    return "\n".join(lines)

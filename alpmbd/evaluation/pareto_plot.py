"""The sweep's figure (``pareto.png``): where the decision is, the front, the candidates, and their paired differences.

Three panels:

1. reward against mean ``T`` per step, 2. against the measured ms per step: every fixed
   point (LP joined per ``sigma_max``, VP by ``T``, MPPI and CEM alone) with its 95% interval,
   the fixed points' Pareto front as a step line, and the candidates (ALP policies, the
   oracle, best-of-K points: every ``kind == "alp"`` row) as labelled stars. The reward axis
   spans the front and the candidates (with a margin); points below it are drawn as
   triangles on its lower edge and named in the caption, so one poor schedule does not
   squash the rest. A point with a collision gets a red cross;
3. every candidate's paired difference to each fixed point on the reward axis (candidate
   minus fixed, mean and 95% Student-t interval, from the target check) against that
   point's mean ``T``: above zero, the candidate did better on the same episodes.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

from alpmbd import methods, plotting

MARKERS = {"lp": "o", "vp": "s", "mppi": "^", "cem": "v"}
"""Marker of each fixed method."""
CANDIDATE_MARKER = "*"
CANDIDATE_COLOURS = ("tab:green", "tab:purple", "tab:brown", "tab:olive", "tab:cyan", "tab:pink")


def _front(rows: Sequence[dict], cost: str) -> list[dict]:
    """The fixed points no other fixed point beats on (cost, reward), by increasing cost."""
    pts = [r for r in rows if r["summary"]["reward"]["mean"] is not None and r["summary"][cost] is not None]
    front = []
    for r in pts:
        c, w = r["summary"][cost], r["summary"]["reward"]["mean"]
        beaten = any(
            o["summary"][cost] <= c
            and o["summary"]["reward"]["mean"] >= w
            and o is not r
            and (o["summary"][cost] < c or o["summary"]["reward"]["mean"] > w)
            for o in pts
        )
        if not beaten:
            front.append(r)
    return sorted(front, key=lambda r: r["summary"][cost])


def _label(row: dict) -> str:
    s = row["scheduler"]
    if s.get("kind") == "oracle":
        return "oracle"
    if s.get("kind") == "best_of":
        return f"{s['method']} T{s['T']} best of {s['k']}"
    return Path(s.get("path") or row["name"]).name + (" + guard" if s.get("guard") else "")


def plot_pareto(rows: Sequence[dict], path: Path, target: dict | None = None) -> None:
    """Write the figure of the module docstring to ``path`` (``rows``: ``sweep.json``'s points; ``target``: its
    target check, for the third panel)."""
    plt = plotting.pyplot()
    grid = [r for r in rows if r["kind"] == "grid"]
    cands = [r for r in rows if r["kind"] == "alp"]
    colour = {r["name"]: CANDIDATE_COLOURS[i % len(CANDIDATE_COLOURS)] for i, r in enumerate(cands)}
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.4), layout="constrained")
    lp_sigmas = sorted({r["scheduler"]["params"]["sigma_max"] for r in grid if r["scheduler"]["method"] == "lp"})
    reds = plt.get_cmap("Reds")

    def lp_colour(sigma: float):
        return reds(0.35 + 0.65 * lp_sigmas.index(sigma) / max(1, len(lp_sigmas) - 1))

    focus = [r["summary"]["reward"]["mean"] for r in (*_front(grid, "mean_T"), *cands)]
    focus = [v for v in focus if v is not None]
    if focus:
        span = max(focus) - min(focus) or 1.0
        low, high = min(focus) - 0.6 * span, max(focus) + 0.25 * span
    else:
        low, high = -1.0, 0.0
    below: set[str] = set()

    def draw(ax, r, x, edge, marker, size=45):
        s, rw = r["summary"], r["summary"]["reward"]
        if rw["mean"] is None or x is None:
            return
        if rw["mean"] < low:
            below.add(r["name"])
            ax.scatter(x, low, marker="v", s=30, color=edge, clip_on=False, zorder=4)
            return
        if rw["low"] is not None:
            ax.errorbar(
                x,
                rw["mean"],
                yerr=[[rw["mean"] - rw["low"]], [rw["high"] - rw["mean"]]],
                fmt="none",
                ecolor=edge,
                lw=0.8,
                alpha=0.7,
            )
        ax.scatter(x, rw["mean"], marker=marker, s=size, facecolors="none", edgecolors=edge, linewidths=1.2, zorder=3)
        if (s["collision_rate"] or 0) > 0:  # None: a task without a collision metric
            ax.scatter(x, rw["mean"], marker="x", s=size * 0.8, color="red", linewidths=1.5, zorder=4)

    for ax, cost, xlabel in (
        (axes[0], "mean_T", "mean T per step (noise levels, fallback solves included)"),
        (axes[1], "mean_ms_per_step", "measured ms per control step"),
    ):
        for sigma in lp_sigmas:
            members = sorted(
                (
                    r
                    for r in grid
                    if r["scheduler"]["method"] == "lp" and r["scheduler"]["params"]["sigma_max"] == sigma
                ),
                key=lambda r: (r["summary"][cost] is None, r["summary"][cost] or 0.0),
            )
            inside = [
                r
                for r in members
                if r["summary"][cost] is not None and (r["summary"]["reward"]["mean"] or low - 1) >= low
            ]
            ax.plot(
                [r["summary"][cost] for r in inside],
                [r["summary"]["reward"]["mean"] for r in inside],
                "-",
                color=lp_colour(sigma),
                lw=0.8,
                alpha=0.7,
                label=f"LP sigma_max={sigma:g}",
            )
            for r in members:
                draw(ax, r, r["summary"][cost], lp_colour(sigma), "o")
        for name in ("vp", "mppi", "cem"):
            spec = methods.get_spec(name)
            members = sorted(
                (r for r in grid if r["scheduler"]["method"] == name),
                key=lambda r: (r["summary"][cost] is None, r["summary"][cost] or 0.0),
            )
            for r in members:
                draw(ax, r, r["summary"][cost], spec.colour, MARKERS[name], 55)
            if members:
                ax.scatter([], [], marker=MARKERS[name], facecolors="none", edgecolors=spec.colour, label=spec.label)
        front = _front(grid, cost)
        ax.step(
            [r["summary"][cost] for r in front],
            [r["summary"]["reward"]["mean"] for r in front],
            where="post",
            color="black",
            lw=1.6,
            alpha=0.8,
            label="fixed-schedule front",
        )
        for i, r in enumerate(cands):
            x, y = r["summary"][cost], r["summary"]["reward"]["mean"]
            draw(ax, r, x, colour[r["name"]], CANDIDATE_MARKER, 170)
            if x is not None and y is not None and y >= low:
                ax.annotate(
                    _label(r),
                    (x, y),
                    xytext=(6, 8 + 9 * (i % 3)),
                    textcoords="offset points",
                    fontsize=7,
                    color=colour[r["name"]],
                    arrowprops={"arrowstyle": "-", "color": colour[r["name"]], "lw": 0.5},
                )
        ax.set_ylim(low, high)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
        if not any(r["summary"][cost] is not None for r in rows):  # a non-vehicle task's sweep: no latency
            ax.text(0.5, 0.5, "not measured on this task", ha="center", va="center", transform=ax.transAxes)
    axes[0].set_ylabel("mean episode reward (95% t CI); red x: collided")
    axes[0].legend(fontsize=6.5, loc="lower right", ncol=2)

    ax = axes[2]
    policies = (target or {}).get("policies", [])
    for i, p in enumerate(policies):
        c = colour.get(p["name"], CANDIDATE_COLOURS[i % len(CANDIDATE_COLOURS)])
        pts = [
            q
            for q in p.get("all_compared", [])
            if q["difference"]["mean"] is not None and q["mean_T"] is not None and q["name"] not in below
        ]  # the fixed points on the reward axis: those near the decision
        pts.sort(key=lambda q: q["mean_T"])
        for j, q in enumerate(pts):
            d = q["difference"]
            x = q["mean_T"] * (1 + 0.012 * (i - (len(policies) - 1) / 2))  # side by side at one T
            if d["low"] is not None:
                ax.errorbar(
                    x,
                    d["mean"],
                    yerr=[[d["mean"] - d["low"]], [d["high"] - d["mean"]]],
                    fmt="o",
                    ms=3,
                    color=c,
                    lw=0.8,
                    label=_label_of(p, cands) if j == 0 else None,
                )
    ax.axhline(0.0, color="black", lw=1)
    ax.set_xscale("log")
    ax.set_xlabel("the fixed point's mean T (log)")
    ax.set_ylabel("paired difference: candidate - fixed (95% t CI)")
    ax.set_title("candidate against every fixed point, same episodes", fontsize=9)
    ax.grid(alpha=0.3)
    if policies:
        ax.legend(fontsize=7, loc="best")
    if not policies:
        ax.text(0.5, 0.5, "no candidates in this sweep", ha="center", va="center", transform=ax.transAxes)
    note = textwrap.fill(f"below the axis (triangles): {', '.join(sorted(below))}", 170) if below else ""
    fig.suptitle(
        "Reward against compute: the fixed-schedule front and the candidates" + (f"\n{note}" if note else ""),
        fontsize=10,
    )
    plotting.save_figure(fig, path)


def _label_of(policy: dict, cands: Sequence[dict]) -> str:
    for r in cands:
        if r["name"] == policy["name"]:
            return _label(r)
    return policy["name"]

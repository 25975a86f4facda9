"""``pareto.md`` of ``alpmbd sweep``: every point sorted by mean ``T``, the Pareto fronts over mean ``T`` and ms per
step, and the target and risk sections of the candidates (:mod:`alpmbd.evaluation.sweep_target`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from alpmbd.evaluation import statistics

LP_SIGMAS: tuple[float, ...] = (0.1, 0.2, 0.3, 0.5, 0.8, 1.2, 1.8)
"""LP-MBD's ``sigma_max`` values of the grid."""
LP_TS: tuple[int, ...] = (5, 9, 17, 25)
"""LP-MBD's ``T`` values of the grid."""
VP_TS: tuple[int, ...] = (5, 9, 17, 25, 50)
"""VP-MBD's ``T`` values of the grid (default betas)."""


def pareto_front(rows: Sequence[dict], cost: str) -> list[str]:
    """Names of the points no other point beats: reward at least as high at a cost at most as low, one strictly.

    ``cost`` is a summary field (``mean_T`` or ``mean_ms_per_step``); points without a
    finite reward are left out. Sorted by cost.
    """
    pts = [
        (r["summary"][cost], r["summary"]["reward"]["mean"], r["name"])
        for r in rows
        if r["summary"]["reward"]["mean"] is not None and r["summary"][cost] is not None
    ]
    front = [
        (c, name)
        for c, rew, name in pts
        if not any(c2 <= c and r2 >= rew and (c2 < c or r2 > rew) for c2, r2, _ in pts)
    ]
    return [name for _, name in sorted(front)]


def _params_text(row: dict) -> str:
    s = row["scheduler"]
    if s["kind"] == "fixed":
        return ", ".join(f"{k}={v:g}" for k, v in s["params"].items()) or "-"
    if s["kind"] == "best_of":
        return ", ".join([f"T={s['T']}", *(f"{k}={v:g}" for k, v in s["params"].items()), f"best of {s['k']}"])
    if s["kind"] == "oracle":
        how = "" if s.get("outcome") is None else f", {s['outcome']} every {s['segment']} steps"
        return f"T in {s['Ts']}, sigma_max in {s['sigmas']}, tolerance {s['tolerance']:g}{how}"
    seed = s.get("seed")
    return f"{Path(s['path']).name}" + ("" if seed is None else f" (seed {seed})")


def _f(x: float | None, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def to_markdown(payload: dict) -> str:
    """``pareto.md``: every point sorted by mean ``T``, then the Pareto fronts over mean ``T`` and ms per step."""
    rows = sorted(payload["points"], key=lambda r: (r["summary"]["mean_T"] or 0.0, r["name"]))
    front_T, front_ms = set(payload["pareto"]["T"]), set(payload["pareto"]["ms"])
    c = payload["config"]
    task = c.get("task", "vehicle")
    where = (
        f"{c['tracks']} ({c['seeds']} seed(s) per track"
        if task == "vehicle"
        else f"task {task} ({c['episodes']} episodes from its random starts"
    )
    lines = [
        f"# Sweep on {where}, N={c['num_samples']}, H={c['horizon']})",
        "",
        "| point | method | parameters | mean T | reward (95% CI) | collision rate | goal rate | ms/step "
        "| front (T) | front (ms) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        s = r["summary"]
        rw = s["reward"]
        reward = "-" if rw["mean"] is None else statistics.format_interval(rw)
        lines.append(
            f"| {r['name']} | {r['method']} | {_params_text(r)} | {_f(s['mean_T'], '.2f')} | {reward} | "
            f"{_f(s['collision_rate'], '.3f')} | {_f(s.get('goal_rate'), '.3f')} | "
            f"{_f(s['mean_ms_per_step'], '.2f')} | "
            f"{'yes' if r['name'] in front_T else ''} | {'yes' if r['name'] in front_ms else ''} |"
        )
    by_name = {r["name"]: r for r in rows}
    for title, names, cost, unit in (
        ("mean T per step", payload["pareto"]["T"], "mean_T", ""),
        ("measured ms per step", payload["pareto"]["ms"], "mean_ms_per_step", " ms"),
    ):
        lines += ["", f"## Pareto front: reward against {title}", ""]
        for n in names:
            s = by_name[n]["summary"]
            lines.append(f"- {n}: reward {s['reward']['mean']:.2f} at {s[cost]:.2f}{unit}")
    if task != "vehicle":
        lines += [
            "",
            "Reward: the summed task reward of an episode, mean over episodes with a 95% Student-t interval. mean T:",
            "the mean over episodes of the per-episode means. ms/step is not measured on a non-vehicle task; a",
            "collision rate of - is a task without a collision metric.",
        ]
        return "\n".join(lines) + "\n"
    lines += [
        "",
        "Reward: the summed task reward of an episode, mean over episodes (a track's seeds averaged first) with a",
        "95% Student-t interval. mean T and",
        "ms/step: means over episodes of the per-episode means; ms/step is the measured median latency of one",
        "compiled control step at each step's T on this machine.",
    ]
    return "\n".join(lines) + "\n"

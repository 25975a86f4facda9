"""Does ALP-MBD earn its place? Its points against every fixed schedule of a sweep, paired by episode.

For every ALP point (one trained policy) and the sweep's fixed-schedule points, on the
same episodes (same tracks, seeds and keys):

* **collisions**: ALP's collision rate (episodes with at least one collision step) next to
  that of the fixed schedule with the best mean reward, and the lowest of any fixed schedule;
* **reward at no more compute**: for every fixed schedule whose mean ``T`` per step is at
  least ALP's, the paired comparison of :func:`alpmbd.evaluation.risk.compare` (pairs
  matched by ``(track_index, seed)``, a track's seeds averaged first; a paired interval,
  since tracks differ far more than schedules do): the mean difference ``ALP - fixed`` with
  its 95% Student-t interval, the worst episode, the mean of the worst 10% of episodes and
  the episodes where ALP collides and the fixed schedule does not.

The target holds for a policy when no compared fixed schedule's mean reward is above its
own (every paired mean difference >= 0) and there is no episode where ALP collides and a
compared fixed schedule does not; :func:`target_check` also says whether every interval
lies above 0, and gives the same comparison against every grid point (``all_compared``).
"""

from __future__ import annotations

from collections.abc import Sequence

from alpmbd.evaluation import risk, statistics


def paired_difference(a: dict, b: dict) -> dict:
    """Mean and 95% Student-t interval of ``reward(a) - reward(b)`` over the episodes both have (a track's
    seeds averaged first)."""
    return risk.compare(a["episodes"], b["episodes"])["difference"]


def compute_saving(best: dict, point: dict) -> float | None:
    """Levels per step a point saves against the best fixed schedule (by mean reward) at that schedule's
    reward: ``mean T(best) - mean T(point)`` when the point's mean reward reaches the best's, else None."""
    reward, best_reward = point["summary"]["reward"]["mean"], best["summary"]["reward"]["mean"]
    if reward is None or best_reward is None or reward < best_reward:
        return None
    return float(best["summary"]["mean_T"] - point["summary"]["mean_T"])


def headroom(check: dict) -> dict | None:
    """The oracle's compute saving at the best fixed schedule's reward, and the share of it each other
    candidate captures (``saving / oracle saving``; 0 for a candidate that does not reach that reward).
    None without an oracle point (``kind == "oracle"``)."""
    oracles = [p for p in check["policies"] if p.get("kind") == "oracle"]
    if not oracles:
        return None
    o = oracles[0]
    shares = {}
    for p in check["policies"]:
        if p is o:
            continue
        saving = p["saving_T"] or 0.0
        shares[p["name"]] = None if not o["saving_T"] or o["saving_T"] <= 0 else max(saving, 0.0) / o["saving_T"]
    return {"oracle": o["name"], "oracle_saving_T": o["saving_T"], "share": shares}


def target_check(fixed: Sequence[dict], alp: Sequence[dict]) -> dict:
    """The target of every ALP point (see the module docstring).

    Args:
      fixed: the fixed-schedule point payloads (``name``, ``summary``, ``episodes``).
      alp: the ALP point payloads, the same fields.

    Returns:
      ``{"best_fixed", "lowest_collision_rate", "policies": [...]}``, a policy entry holding
      its ``name``, ``summary`` numbers, the ``compared`` fixed points (name, mean T,
      reward, paired difference) and the verdicts ``collides_no_more``,
      ``reward_not_below`` and ``reward_above_with_ci``, plus ``shortfall`` (the largest
      fixed-minus-ALP mean reward among the compared points; <= 0 when the target holds).
    """
    ranked = [p for p in fixed if p["summary"]["reward"]["mean"] is not None]
    if not ranked:
        return {"best_fixed": None, "lowest_collision_rate": None, "policies": []}
    best = max(ranked, key=lambda p: p["summary"]["reward"]["mean"])
    lowest = min(
        (p["summary"]["collision_rate"] for p in fixed if p["summary"]["collision_rate"] is not None), default=None
    )
    out = []
    for a in alp:
        s = a["summary"]
        every = []
        for f in fixed:
            c = risk.compare(a["episodes"], f["episodes"])
            every.append(
                {
                    "name": f["name"],
                    "mean_T": f["summary"]["mean_T"],
                    "reward": f["summary"]["reward"]["mean"],
                    "collision_rate": f["summary"]["collision_rate"],
                    **c,
                }
            )
        compared = [c for c in every if c["mean_T"] is not None and c["mean_T"] >= s["mean_T"]]
        diffs = [c["difference"] for c in compared if c["difference"]["mean"] is not None]
        out.append(
            {
                "name": a["name"],
                "kind": a.get("scheduler", {}).get("kind"),
                "saving_T": compute_saving(best, a),
                "mean_T": s["mean_T"],
                "reward": s["reward"],
                "collision_rate": s["collision_rate"],
                "mean_ms_per_step": s["mean_ms_per_step"],
                "compared": sorted(compared, key=lambda c: c["mean_T"]),
                "all_compared": sorted(every, key=lambda c: (c["mean_T"] is None, c["mean_T"] or 0.0, c["name"])),
                "risk": risk.episode_risk(a["episodes"]),
                "collides_where_fixed_does_not": sum(c["a_collides_only"] for c in compared),
                "no_collision_where_fixed_does_not": all(c["a_collides_only"] == 0 for c in compared),
                "collides_no_more": _at_most(s["collision_rate"], best["summary"]["collision_rate"]),
                "collides_no_more_than_any": _at_most(s["collision_rate"], lowest),
                "reward_not_below": all(d["mean"] >= 0 for d in diffs),
                "target_met": all(d["mean"] >= 0 for d in diffs) and all(c["a_collides_only"] == 0 for c in compared),
                "reward_above_with_ci": all(d["low"] is not None and d["low"] > 0 for d in diffs),
                "shortfall": max((-d["mean"] for d in diffs), default=None),
            }
        )
    check = {
        "best_fixed": {
            "name": best["name"],
            "reward": best["summary"]["reward"],
            "mean_T": best["summary"]["mean_T"],
            "collision_rate": best["summary"]["collision_rate"],
        },
        "lowest_collision_rate": lowest,
        "policies": out,
    }
    check["headroom"] = headroom(check)
    return check


def to_markdown(check: dict) -> str:
    """The target and risk sections of ``pareto.md``."""
    if not check["policies"]:
        return ""
    best = check["best_fixed"]
    lines = [
        "## The target: ALP against every fixed schedule with as much compute",
        "",
        f"Best fixed schedule by mean reward: {best['name']} (reward {best['reward']['mean']:.2f}, mean T "
        f"{best['mean_T']:.2f}, collision rate {_rate(best['collision_rate'])}); lowest fixed collision rate "
        f"{_rate(check['lowest_collision_rate'])}.",
        "",
        "| ALP point | mean T | reward | worst episode | mean of worst 10% | collision rate "
        "| fixed points with mean T >= ALP's | episodes where ALP collides and such a point does not "
        "| worst paired difference ALP - fixed (95% t CI) | reward not below | above with CI |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for p in check["policies"]:
        worst = min(
            (c for c in p["compared"] if c["difference"]["mean"] is not None),
            key=lambda c: c["difference"]["mean"],
            default=None,
        )
        worst_text = "-" if worst is None else f"{worst['name']}: {statistics.format_interval(worst['difference'])}"
        own = p.get("risk") or {}
        lines.append(
            f"| {p['name']} | {p['mean_T']:.2f} | {p['reward']['mean']:.2f} | {_num(own.get('worst'))} | "
            f"{_num(own.get('tail_mean'))} | {_rate(p['collision_rate'])} | {len(p['compared'])} | "
            f"{p.get('collides_where_fixed_does_not', '-')} | {worst_text} | "
            f"{'yes' if p['reward_not_below'] else 'no'} | {'yes' if p['reward_above_with_ci'] else 'no'} |"
        )
    lines += [
        "",
        "Paired differences: per episode (same track, seed and key), ALP's reward minus the fixed schedule's;",
        "with several seeds a track's episodes are averaged first, and the 95% Student-t interval is over tracks.",
    ]
    room = check.get("headroom")
    if room is not None:
        saving = room["oracle_saving_T"]
        lines += [
            "",
            "## The headroom of adaptivity",
            "",
            f"The best fixed schedule, {best['name']}, reaches {best['reward']['mean']:.2f} at mean T "
            f"{best['mean_T']:.2f}. "
            + (
                f"The oracle ({room['oracle']}) reaches at least that reward with {saving:.2f} fewer levels per step."
                if saving is not None
                else f"The oracle ({room['oracle']}) does not reach that reward: no compute saving to capture."
            ),
            "",
            "| candidate | mean T | reward | levels saved at the best fixed reward | share of the oracle's saving |",
            "| --- | --- | --- | --- | --- |",
        ]
        for p in check["policies"]:
            if p["name"] == room["oracle"]:
                continue
            share = room["share"].get(p["name"])
            lines.append(
                f"| {p['name']} | {p['mean_T']:.2f} | {p['reward']['mean']:.2f} | "
                f"{'-' if p['saving_T'] is None else format(p['saving_T'], '.2f')} | "
                f"{'-' if share is None else format(share, '.0%')} |"
            )
    for p in check["policies"]:
        if not p.get("all_compared"):
            continue
        lines += [
            "",
            f"### Risk of {p['name']} against every fixed schedule",
            "",
            risk.TABLE_HEADER,
        ]
        lines += [
            risk.format_comparison(f"{c['name']} (mean T {c['mean_T']:.2f})", c)
            for c in p["all_compared"]
            if c["mean_T"] is not None
        ]
    return "\n".join(lines) + "\n"


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.2f}"


def _rate(x: float | None) -> str:
    """A collision rate to 3 decimals; ``-`` for a task without a collision metric."""
    return "-" if x is None else f"{x:.3f}"


def _at_most(a: float | None, b: float | None) -> bool | None:
    """``a <= b``; None when either is None (a task without a collision metric)."""
    return None if a is None or b is None else a <= b

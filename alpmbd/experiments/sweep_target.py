"""Does ALP-MBD earn its place? Its points against every fixed schedule of a sweep, paired by episode.

For every ALP point (one trained policy) and the sweep's fixed-schedule points, on the
same episodes (same tracks, seeds and keys):

* **collisions**: ALP's collision rate (episodes with at least one collision step) next to
  that of the fixed schedule with the best mean reward, and the lowest of any fixed schedule;
* **reward at no more compute**: for every fixed schedule whose mean ``T`` per step is at
  least ALP's, the paired difference ``ALP - fixed`` of the episode rewards, its mean and
  95% normal interval (pairs matched by ``(track_index, seed)``; a paired interval, since
  tracks differ far more than schedules do).

The target holds for a policy when its collision rate is at most the best-reward fixed
schedule's and no compared fixed schedule's mean reward is above its own (every paired
mean difference >= 0); :func:`target_check` also says whether every interval lies above 0.
"""

from __future__ import annotations

from collections.abc import Sequence

from alpmbd.experiments import common


def _rewards(payload: dict) -> dict[tuple[int, int], float]:
    return {(e["track_index"], e["seed"]): e["reward"] for e in payload["episodes"] if e["reward"] is not None}


def paired_difference(a: dict, b: dict) -> dict:
    """Mean and 95% interval of ``reward(a) - reward(b)`` over the episodes both have (``n`` pairs)."""
    ra, rb = _rewards(a), _rewards(b)
    return common.confidence_interval(ra[k] - rb[k] for k in sorted(ra.keys() & rb.keys()))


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
    lowest = min(p["summary"]["collision_rate"] for p in fixed)
    out = []
    for a in alp:
        s = a["summary"]
        compared = []
        for f in fixed:
            if f["summary"]["mean_T"] is None or f["summary"]["mean_T"] < s["mean_T"]:
                continue
            diff = paired_difference(a, f)
            compared.append(
                {
                    "name": f["name"],
                    "mean_T": f["summary"]["mean_T"],
                    "reward": f["summary"]["reward"]["mean"],
                    "collision_rate": f["summary"]["collision_rate"],
                    "difference": diff,
                }
            )
        diffs = [c["difference"] for c in compared if c["difference"]["mean"] is not None]
        out.append(
            {
                "name": a["name"],
                "mean_T": s["mean_T"],
                "reward": s["reward"],
                "collision_rate": s["collision_rate"],
                "mean_ms_per_step": s["mean_ms_per_step"],
                "compared": sorted(compared, key=lambda c: c["mean_T"]),
                "collides_no_more": s["collision_rate"] <= best["summary"]["collision_rate"],
                "collides_no_more_than_any": s["collision_rate"] <= lowest,
                "reward_not_below": all(d["mean"] >= 0 for d in diffs),
                "reward_above_with_ci": all(d["low"] is not None and d["low"] > 0 for d in diffs),
                "shortfall": max((-d["mean"] for d in diffs), default=None),
            }
        )
    return {
        "best_fixed": {
            "name": best["name"],
            "reward": best["summary"]["reward"],
            "mean_T": best["summary"]["mean_T"],
            "collision_rate": best["summary"]["collision_rate"],
        },
        "lowest_collision_rate": lowest,
        "policies": out,
    }


def to_markdown(check: dict) -> str:
    """The target section of ``pareto.md``."""
    if not check["policies"]:
        return ""
    best = check["best_fixed"]
    lines = [
        "## The target: ALP against every fixed schedule with as much compute",
        "",
        f"Best fixed schedule by mean reward: {best['name']} (reward {best['reward']['mean']:.2f}, mean T "
        f"{best['mean_T']:.2f}, collision rate {best['collision_rate']:.3f}); lowest fixed collision rate "
        f"{check['lowest_collision_rate']:.3f}.",
        "",
        "| ALP point | mean T | reward | collision rate | collides no more | fixed points with mean T >= ALP's "
        "| worst paired difference ALP - fixed (95% CI) | reward not below | above with CI |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for p in check["policies"]:
        worst = min(
            (c for c in p["compared"] if c["difference"]["mean"] is not None),
            key=lambda c: c["difference"]["mean"],
            default=None,
        )
        worst_text = (
            "-"
            if worst is None
            else f"{worst['name']}: {worst['difference']['mean']:.2f} "
            f"[{worst['difference']['low']:.2f}, {worst['difference']['high']:.2f}]"
        )
        lines.append(
            f"| {p['name']} | {p['mean_T']:.2f} | {p['reward']['mean']:.2f} | {p['collision_rate']:.3f} | "
            f"{'yes' if p['collides_no_more'] else 'no'} | {len(p['compared'])} | {worst_text} | "
            f"{'yes' if p['reward_not_below'] else 'no'} | {'yes' if p['reward_above_with_ci'] else 'no'} |"
        )
    lines += [
        "",
        "Paired differences: per episode (same track, seed and key), ALP's reward minus the fixed schedule's,",
        "mean with a 95% normal interval.",
    ]
    return "\n".join(lines) + "\n"

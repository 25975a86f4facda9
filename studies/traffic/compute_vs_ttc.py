"""Where a traffic policy spends its compute: ``T`` and ``sigma_max`` per step against the time to collision, and
their means while overtaking against those in free cruising, with 95% intervals.

Run from the repository root:
``python studies/traffic/compute_vs_ttc.py POLICY [POLICY ...] --set SET --count N [--guard] --out DIR``.
Each policy drives the first ``N`` scenarios of ``SET`` once each, with the scenarios and keys of ``alpmbd
evaluate --task traffic --episodes N`` (with ``--guard``, of ``evaluate --guard`` with the guard's defaults). The
episodes are not bit for bit the evaluation's: this program's outputs and batches (25) differ, XLA rounds the
batched arithmetic differently, and the closed loop amplifies it (on test2 the three policies' mean rewards came
out 0.06 to 0.40 above their evaluations'; ``phases.json`` keeps them as ``episode_rewards``). Per step it
records the chosen ``T`` and ``sigma_max``, the levels spent (``T_spent``: ``T`` plus a guard's fallback levels)
and the observation the choice was made from. Written to ``DIR``: ``compute_vs_ttc.png`` (per step, binned by
the smallest time to collision over every lane, ahead and behind) and ``phases.json``.

The phases (a definition made before any result was seen):

* **cruising**: every step of a ``free`` scenario (the one other car stays in lane 1 at ``v_ref``);
* **overtaking**: every step of an ``overtake`` scenario with the ego more than a quarter lane from its lane's
  centre (it is passing the slow car, the fast one behind it in the passing lane);
* **close**: every step of any scenario with the smallest time to collision below 3 s, and **clear**: every
  step with none below 10 s (the cap).

Each policy's episode means are averaged with a Student-t interval over episodes; the difference between two
phases is Welch's (the episodes differ, so nothing is paired). With several policies (training seeds), each
seed's mean is taken first and the interval is across seeds, as the paper reports.
"""

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import mpc, plotting
from alpmbd.adaptive.controller import choose_schedule
from alpmbd.evaluation import batched_episodes, statistics, task_evaluation
from alpmbd.tasks import registry
from alpmbd.tasks.traffic import KINDS
from alpmbd.tasks.traffic.observation import PER_LANE, TTC_CAP

CLOSE_TTC = 3.0
"""A step is *close* when its smallest time to collision is below this (s)."""
OUT_OF_LANE = 0.25
"""The ego is *passing* when it is more than this fraction of a lane from its lane's centre."""


def ttc_columns() -> list[int]:
    """Observation indices of every ``ttc`` (ahead and behind, each lane)."""
    return [3 + PER_LANE * lane + offset for lane in range(3) for offset in (3, 6)]


def record(policy_dir: str, set_name: str, count: int, guard: bool = False) -> dict[str, np.ndarray]:
    """Per step ``(episodes, steps)``: ``T``, ``T_spent``, ``sigma_max``, ``ttc`` (smallest), ``d_lat``, ``valid``;
    ``kind``. ``guard``: with the guard of ``alpmbd evaluate --guard`` (its defaults)."""
    task = registry.make_task("traffic", {"scenarios": set_name, "count": count})
    policy = task_evaluation.load_task_policy(policy_dir, "traffic", 100, 0.03)
    config = mpc.MPCConfig(horizon=50, sampler=policy.sampler)  # the policy space's sampler (ACEM: CEM's)
    num_steps = task.max_steps
    columns = jnp.asarray(ttc_columns())
    fallback = (
        mpc.Guard.lp(batched_episodes.GUARD_THRESHOLD, batched_episodes.GUARD_T, batched_episodes.GUARD_SIGMA_MAX)
        if guard
        else None
    )

    def one(index, key):
        state0 = task.indexed_start(index)

        def choose(state, k):
            T, schedule, _, _ = choose_schedule(policy.policy, policy.params, task.observation(state), k, True)
            return T, schedule

        result = mpc.run_scheduled_episode(task, config, key, state0, num_steps, choose, fallback)
        before = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b[:-1]]), state0, result.states)
        obs = jax.vmap(task.observation)(before)
        return {
            "T": result.info.T,
            "T_spent": result.info.T + result.info.extra_T,
            "sigma_max": result.info.sigma_max,
            "ttc": jnp.min(obs[:, columns], axis=1),
            "d_lat": obs[:, 0],
            "valid": result.valid,
            "kind": state0.scenario.kind,
            "reward": jnp.sum(jnp.where(result.valid, result.metrics.reward, 0.0)),
        }

    _, keys = task_evaluation.episode_keys(0, count)
    run = jax.jit(jax.vmap(one))
    chunks = [jax.device_get(run(jnp.arange(b, min(b + 25, count), dtype=jnp.int32), keys[b : b + 25]))
              for b in range(0, count, 25)]  # fmt: skip
    out = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    out["lane_width"] = float(task.scenario.lane_width)
    return out


def phase_masks(rec: dict) -> dict[str, np.ndarray]:
    """``(episodes, steps)`` masks of each phase (module docstring)."""
    kind = np.asarray([KINDS[int(k)] for k in rec["kind"]])[:, None]
    valid = rec["valid"]
    passing = np.abs(rec["d_lat"]) > OUT_OF_LANE * rec["lane_width"]
    return {
        "cruising": valid & (kind == "free"),
        "overtaking": valid & (kind == "overtake") & passing,
        "close": valid & (rec["ttc"] < CLOSE_TTC),
        "clear": valid & (rec["ttc"] >= TTC_CAP - 1e-6),
    }


def episode_means(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The mean of ``values`` over each episode's masked steps (episodes without one left out)."""
    keep = mask.any(axis=1)
    return np.asarray([values[i][mask[i]].mean() for i in np.flatnonzero(keep)])


def welch(a: np.ndarray, b: np.ndarray) -> dict:
    """Mean of ``a`` minus mean of ``b`` with Welch's 95% interval."""
    va, vb = a.var(ddof=1) / len(a), b.var(ddof=1) / len(b)
    df = (va + vb) ** 2 / (va**2 / (len(a) - 1) + vb**2 / (len(b) - 1))
    half = statistics.student_t_quantile(0.975, int(df)) * float(np.sqrt(va + vb))
    d = float(a.mean() - b.mean())
    return {"mean": d, "low": d - half, "high": d + half, "df": float(df)}


def summarize(recs: list[dict]) -> dict:
    """Per phase and field: a single policy's t interval over episodes, or the across-seed one of several."""
    out: dict = {"phases": {}, "differences": {}}
    for field in ("T", "T_spent", "sigma_max"):
        per_policy = [{p: episode_means(r[field], m) for p, m in phase_masks(r).items()} for r in recs]
        for phase in per_policy[0]:
            if len(recs) == 1:
                values = per_policy[0][phase]
            else:
                values = np.asarray([pp[phase].mean() for pp in per_policy])
            out["phases"].setdefault(phase, {})[field] = {
                **statistics.t_interval(values),
                "episodes": [len(pp[phase]) for pp in per_policy],
            }
        for hi, lo in (("overtaking", "cruising"), ("close", "clear")):
            if len(recs) == 1:
                d = welch(per_policy[0][hi], per_policy[0][lo])
            else:  # the same seeds in both phases: paired across seeds
                d = statistics.t_interval([pp[hi].mean() - pp[lo].mean() for pp in per_policy])
            out["differences"].setdefault(f"{hi} - {lo}", {})[field] = d
    return out


def plot(recs: list[dict], labels: list[str], path: Path) -> None:
    """``T`` and ``sigma_max`` per step against the smallest time to collision, binned (mean per bin)."""
    plt = plotting.pyplot()
    edges = np.asarray([0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, TTC_CAP - 1e-6, TTC_CAP + 1.0])
    centres = np.asarray([0.25, 0.75, 1.25, 1.75, 2.5, 3.5, 5.0, 7.0, 9.0, 10.5])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for rec, label in zip(recs, labels, strict=True):
        valid = rec["valid"]
        ttc = rec["ttc"][valid]
        which = np.clip(np.digitize(ttc, edges) - 1, 0, len(centres) - 1)
        for ax, field in zip(axes, ("T", "sigma_max"), strict=True):
            values = rec[field][valid].astype(float)
            means = [values[which == b].mean() if (which == b).any() else np.nan for b in range(len(centres))]
            ax.plot(centres, means, marker="o", label=label)
    for ax, name in zip(axes, ("T (levels)", "sigma_max"), strict=True):
        ax.set_xlabel("smallest TTC over all lanes (s); 10.5 = none closing")
        ax.set_ylabel(f"mean {name} per step")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Where the policy spends compute: per step, binned by time to collision")
    plotting.save_figure(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policies", nargs="+")
    parser.add_argument("--set", required=True, choices=("val", "test", "ood", "test2", "ood2", "test3", "ood3"))
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--guard", action="store_true", help="drive with evaluate --guard's guard")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    recs = [record(p, args.set, args.count, args.guard) for p in args.policies]
    labels = [Path(p).name for p in args.policies]
    payload = {
        "set": args.set,
        "count": args.count,
        "policies": args.policies,
        "guard": args.guard,
        "episode_rewards": {lab: statistics.t_interval(r["reward"]) for lab, r in zip(labels, recs, strict=True)},
        **summarize(recs),
    }
    (out / "phases.json").write_text(json.dumps(payload, indent=1) + "\n")
    plot(recs, labels, out / "compute_vs_ttc.png")
    print(json.dumps(payload["differences"], indent=1))


if __name__ == "__main__":
    main()

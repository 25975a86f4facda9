"""Paper Table II: VP-MBD, LP-MBD and ALP-MBD on the S track (``alpmbd table2``).

VP-MBD (``T=17``, ``beta0=1e-4, beta1=1e-2``) and LP-MBD (``T=17, sigma_max=1.8``) run with
their fixed schedules; ALP-MBD runs with a trained scheduler policy (the shipped one by
default) choosing ``(T, sigma_max)`` at every step (its most likely action). Same task,
``N = 100``, ``H = 50`` and seeds for all three; every method on the per-step path, the
runtime being the median latency of a control step after compile (ALP's includes the
policy forward pass, in the same compiled call).

Writes ``table2.md``, ``table2.json``, ``table2.png`` (ALP-MBD's trajectory coloured by
``T`` and by ``sigma_max``) and ``config.json``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import jax
import numpy as np

from alpmbd import io, methods, mpc, provenance, validation
from alpmbd.adaptive.controller import AdaptiveController
from alpmbd.adaptive.policy_io import load_policy, observation_kind
from alpmbd.adaptive.spaces import SPACE_LABELS
from alpmbd.evaluation import risk
from alpmbd.experiments import adaptive_run, command, common, vehicle_tracking
from alpmbd.experiments.config_args import option
from alpmbd.policies import SHIPPED_POLICY
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import track_files

PAPER_TABLE2 = [
    {"method": "VP-MBD", "T": "17", "sigma_max": "-", "reward": "-3498 ± 116", "runtime_ms": "38.3"},
    {"method": "LP-MBD", "T": "17", "sigma_max": "1.8", "reward": "-3465 ± 147", "runtime_ms": "36.9"},
    {
        "method": "ALP-MBD",
        "T": "16.9 ± 1.14",
        "sigma_max": "1.82 ± 0.18",
        "reward": "-3342 ± 128",
        "runtime_ms": "45.5",
    },
]
"""The paper's Table II as printed (its own reward weights and track; PyTorch on an RTX 4090)."""


@dataclasses.dataclass(frozen=True)
class Table2Config:
    """The Table II evaluation (the fields declared with :func:`~alpmbd.experiments.config_args.option` are
    ``alpmbd table2``'s options).

    Attributes:
      policy: folder of the ALP policy (``policy.npz`` + ``policy.json``).
      track: evaluation track.
      seeds: episodes per method, >= 1.
      T: fixed methods' noise levels.
      sigma_max: LP-MBD's top std.
      beta0, beta1: VP-MBD's schedule.
      num_samples, horizon, temperature: the sampler, identical for all methods.
      deterministic: ALP uses its most likely action (else it samples).
      seed: base seed; episode ``i`` of every method uses ``key(seed + i)``.
    """

    policy: str = option(str(SHIPPED_POLICY), "trained policy folder", metavar="DIR", shown="the shipped one")
    track: str = option("s", "s, oval, eight, gen-<seed> or FILE.json")
    seeds: int = option(5, "episodes per method >= 1")
    T: int = 17
    sigma_max: float = 1.8
    beta0: float = 1e-4
    beta1: float = 1e-2
    num_samples: int = 100
    horizon: int = 50
    temperature: float = option(vehicle.TEMPERATURE, "the sampler's softmax weighting temperature > 0, every method")
    deterministic: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        track_files.resolve_track(self.track)  # a registered name, gen-<seed> or a .json file
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_int_at_least("T", self.T, 2)
        validation.check_positive("temperature", self.temperature)


COMMAND = "table2"
"""The ``alpmbd`` subcommand this module registers."""
Config = Table2Config


def check_policy(policy_dir: str | Path, track: str) -> tuple[Any, Any, dict]:
    """Load the policy folder and check that it can drive ``track``; writes nothing.

    Returns ``(policy, params, policy.json payload)``, as :func:`load_policy`.

    Raises:
      InputError: a missing or corrupt policy, an unknown observation kind in its file, or
        an observation length on ``track`` other than the one the policy was built for.
    """
    policy, params, meta = load_policy(policy_dir, expect_task="vehicle")
    kind = observation_kind(meta)
    if kind not in vehicle.OBSERVATIONS:
        raise validation.InputError(
            f"{Path(policy_dir) / 'policy.json'} names the observation {kind!r}; it must be one of "
            f"{', '.join(vehicle.OBSERVATIONS)}."
        )
    task = vehicle.make_task(track, observation=kind)
    obs = jax.eval_shape(lambda: task.observation(task.reset()))
    if tuple(obs.shape) != (policy.config.obs_dim,):
        raise validation.InputError(
            f"the policy in {policy_dir} reads {policy.config.obs_dim} observation components, but the "
            f"'{kind}' observation of track {track!r} has shape {tuple(obs.shape)}."
        )
    return policy, params, meta


def run_adaptive(config: Table2Config, track: str, progress: bool = True) -> tuple[dict, list[dict]]:
    """ALP-MBD (the policy of ``config.policy``) on ``track``; returns the row and the raw episodes."""
    from tqdm import tqdm

    policy, params, meta = load_policy(config.policy, expect_task="vehicle")
    task = vehicle.make_task(track, observation=observation_kind(meta))
    mpc_config = mpc.MPCConfig(
        horizon=config.horizon,
        sampler=policy.space.sampler_config(config.num_samples, config.temperature),
    )
    controller = AdaptiveController(task, mpc_config, policy, params, deterministic=config.deterministic)
    episodes = []
    with tqdm(total=config.seeds * task.max_steps, desc=f"alp on {track}", disable=not progress, unit="step") as bar:
        for i in range(config.seeds):
            episodes.append(adaptive_run.drive_adaptive(task, controller, jax.random.key(config.seed + i), bar))
    per_seed = [vehicle_tracking.summarize(e) for e in episodes]
    T_all = np.concatenate([e["T"] for e in episodes])
    sig_all = np.concatenate([e["sigma_max"] for e in episodes])
    lat = np.concatenate([e["latency_ms"][1:] for e in episodes])
    row = {
        "method": SPACE_LABELS[policy.space.kind],
        # as the paper gives them: the mean over seeds of each seed's mean, +- across seeds
        "T": common.mean_std([float(np.mean(e["T"])) for e in episodes]),
        "sigma_max": common.mean_std([float(np.mean(e["sigma_max"])) for e in episodes]),
        # the spread over every control step of every seed
        "T_per_step": common.mean_std(T_all),
        "sigma_max_per_step": common.mean_std(sig_all),
        "episode_reward": common.mean_std([r["episode_reward"] for r in per_seed]),
        "collisions": int(sum(r["collisions"] for r in per_seed)),
        "reached_goal": int(sum(r["reached_goal"] for r in per_seed)),
        "nonfinite_episodes": int(sum(r["nonfinite"] for r in per_seed)),
        "clipped_actions": int(sum(int(e["num_clipped"].sum()) for e in episodes)),
        "runtime_ms": float(np.median(lat)),
        "runtime_p95_ms": float(np.percentile(lat, 95)),
        "per_seed": per_seed,
        "policy": {
            "path": provenance.portable_path(config.policy),
            "iteration": meta.get("iteration"),
            "seed": meta.get("seed"),
        },
        "compiles": controller.trace_count,
    }
    return row, episodes


def _fixed_row(config: Table2Config, method: str, progress: bool) -> dict:
    run_config = vehicle_tracking.VehicleRunConfig(
        method=method,
        track=config.track,
        T=config.T,
        sigma_max=config.sigma_max,
        beta0=config.beta0,
        beta1=config.beta1,
        seeds=config.seeds,
        num_samples=config.num_samples,
        horizon=config.horizon,
        temperature=config.temperature,
        seed=config.seed,
    )
    payload, _ = vehicle_tracking.compute(run_config, progress)
    s = payload["summary"]
    return {
        "method": methods.get_spec(method).label,
        "T": {"mean": float(config.T), "std": 0.0, "n": config.seeds},
        "sigma_max": {"mean": config.sigma_max, "std": 0.0, "n": config.seeds} if method == "lp" else None,
        "episode_reward": s["episode_reward"],
        "collisions": int(sum(r["collisions"] for r in payload["per_seed"])),
        "reached_goal": s["reached_goal"],
        "nonfinite_episodes": s["nonfinite_episodes"],
        "clipped_actions": 0,
        "runtime_ms": s["latency_median_ms"],
        "runtime_p95_ms": s["latency_p95_ms"],
        "per_seed": payload["per_seed"],
        "compiles": payload["compiles"],
    }


def _fmt(stat: dict | None, digits: int, with_std: bool) -> str:
    if stat is None or stat["mean"] is None:
        return "-"
    if with_std:
        return f"{stat['mean']:.{digits}f} ± {stat['std']:.{digits}f}"
    return f"{stat['mean']:.{digits}f}"


def to_markdown(payload: dict) -> str:
    """``table2.md``: our table, then the paper's in a separate labelled block."""
    rows = payload["rows"]
    best = max(rows, key=lambda r: -np.inf if r["episode_reward"]["mean"] is None else r["episode_reward"]["mean"])
    fastest = min(rows, key=lambda r: r["runtime_ms"])
    lines = [
        f"# Table II: average single-episode reward on track '{payload['config']['track']}' "
        f"({payload['config']['seeds']} seeds, N={payload['config']['num_samples']}, H={payload['config']['horizon']})",
        "",
        "| Methods | Steps T | sigma_max | Reward | Runtime [ms] | Collisions | T, sigma_max per step |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        adaptive = r["method"] not in ("VP-MBD", "LP-MBD")
        reward = _fmt(r["episode_reward"], 2, True)
        runtime = f"{r['runtime_ms']:.2f}"
        if r is best:
            reward = f"**{reward}**"
        if r is fastest:
            runtime = f"**{runtime}**"
        per_step = "-"
        if adaptive and "T_per_step" in r:  # tables written before the field gave the per-step spread as "T"
            per_step = f"{_fmt(r['T_per_step'], 2, True)}, {_fmt(r['sigma_max_per_step'], 2, True)}"
        lines.append(
            f"| {r['method']} | {_fmt(r['T'], 2 if adaptive else 0, adaptive)} | "
            f"{_fmt(r['sigma_max'], 2, adaptive)} | {reward} | {runtime} | {r['collisions']} | {per_step} |"
        )
    lines += [
        "",
        "Reward: the task's episode reward (no compute penalty), mean ± std over seeds. T and sigma_max of the",
        "adaptive row, as the paper gives them: the mean over seeds of each seed's mean ± the std across seeds;",
        "their spread over all control steps of all seeds is the last column. Runtime: median per control step",
        "after compile on this machine (the adaptive row includes the policy forward pass).",
    ]
    differences = [(other, d) for other, d in payload.get("adaptive_minus_fixed", {}).items() if d["mean"] is not None]
    if differences:
        lines.append("")  # a list of its own, not lines run into the paragraph above
    for other, d in differences:  # tables written before the risk report
        interval = "" if d["low"] is None else f" [{d['low']:.2f}, {d['high']:.2f}]"
        lines.append(
            f"- {rows[-1]['method']} minus {other}, seed by seed: {d['mean']:.2f} "
            f"(95% CI over {d['n']} seeds{interval})."
        )
    against = payload.get("adaptive_against_fixed", {})
    if against:
        lines += [
            "",
            f"{rows[-1]['method']} against each fixed row, seed by seed (paired by seed; 95% Student-t interval "
            "over seeds):",
            "",
            risk.TABLE_HEADER.replace("only ALP", f"only {rows[-1]['method']}"),
        ]
        lines += [risk.format_comparison(other, c) for other, c in against.items()]
    lines += [
        "",
        "## The paper's Table II (as printed; its own reward weights and track, PyTorch on an RTX 4090)",
        "",
        "| Methods | Steps T | sigma_max | Reward | Runtime [ms] |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in PAPER_TABLE2:
        lines.append(f"| {r['method']} | {r['T']} | {r['sigma_max']} | {r['reward']} | {r['runtime_ms']} |")
    return "\n".join(lines) + "\n"


def _episode_records(row: dict) -> list[dict]:
    """A row's seeds as :mod:`~alpmbd.evaluation.risk` episode records (one track, seed ``i``)."""
    return [
        {"track_index": 0, "seed": i, "reward": r["episode_reward"], "collision_steps": r["collisions"]}
        for i, r in enumerate(row["per_seed"])
    ]


def _paired_risk(adaptive_row: dict, fixed_row: dict) -> dict:
    """The adaptive row against the fixed row, seed by seed (:func:`alpmbd.evaluation.risk.compare`):
    the paired difference with its 95% Student-t interval over seeds, the worst seed, the mean of
    the worst 10% and the seeds where only one of them collides."""
    return risk.compare(_episode_records(adaptive_row), _episode_records(fixed_row), by_track=False)


def run(config: Table2Config, out: Path, progress: bool = True) -> dict:
    """Evaluate the three methods and write the table files into ``out``."""
    check_policy(config.policy, config.track)  # fail early on a bad policy folder, before any work
    out = common.check_out_dir(out)
    common.write_config(out, dataclasses.asdict(config))
    rows = [_fixed_row(config, "vp", progress), _fixed_row(config, "lp", progress)]
    alp_row, episodes = run_adaptive(config, config.track, progress)
    rows.append(alp_row)
    rewards = {r["method"]: r["episode_reward"]["mean"] for r in rows}
    for row in rows:
        row["risk"] = risk.episode_risk(_episode_records(row))
    adaptive = alp_row["method"]
    payload = {
        "config": provenance.portable_paths(dataclasses.asdict(config)),
        "rows": rows,
        "adaptive_beats_fixed": {
            other: (rewards[adaptive] is not None and rewards[other] is not None and rewards[adaptive] > rewards[other])
            for other in ("VP-MBD", "LP-MBD")
        },
        "adaptive_against_fixed": {row["method"]: _paired_risk(alp_row, row) for row in rows[:2]},
        "paper": PAPER_TABLE2,
    }
    io.write_json(out / "table2.json", payload)
    io.write_text(out / "table2.md", to_markdown(payload))
    adaptive_run.plot_choices(
        track_files.resolve_track(config.track),
        episodes[0],
        out / "table2.png",
        f"{adaptive} on '{config.track}', seed 0",
    )
    return payload


def format_summary(payload: dict) -> str:
    """The text the command prints: :func:`to_markdown` of the payload."""
    return to_markdown(payload)


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd table2`` (``--policy``, ``--track``, ``--seeds``, ``--temperature``, ``--quiet``,
    ``--out``) through :func:`alpmbd.experiments.command.add_command`."""
    command.add_command(
        subparsers,
        __name__,
        help="the paper's Table II: VP-MBD, LP-MBD and ALP-MBD on the S track",
        description="Run the paper's Table II: VP-MBD, LP-MBD and ALP-MBD (the shipped policy by default) on one "
        "track; writes the table, its JSON and config.json to --out.",
        outputs=(("results", ("table2.json", "table2.md")), ("figure", ("table2.png",))),
    )

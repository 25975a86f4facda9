"""Paper Fig. 2-D: ALP-MBD vs AVP-MBD, schedules learned by REINFORCE (``alpmbd numerics2d``).

The problem is :mod:`alpmbd.tasks.numeric2d` (2-D Gaussian mixture, constraint
``3 x0 - x1 >= 2``, start ``(0, 0)``). For each method, REINFORCE
(:mod:`alpmbd.adaptive.reinforce`) learns a state-free scheduler from the method's default
schedule (ALP: ``sigma_max = 1.8``; AVP: ``beta0 = 1e-4, beta1 = 1e-2``; ``T`` uniform
over ``T_min .. T_max``) with the *same* :class:`~alpmbd.adaptive.reinforce.ReinforceConfig`
(30 updates, ``w_T = 1.0``), for several training seeds. Each learned policy's mode
(argmax ``T``, Gaussian mean) is then evaluated on ``eval_seeds`` fresh solves; the
paper's own learned parameters are evaluated on this problem too, labelled as the paper's.

Writes into the output folder:

* ``numerics_2d.json``  -- problem, learned parameters (ours and the paper's, apart),
  evaluation of every policy, the claim checks;
* ``numerics_2d.png``   -- sample clouds per level of the evaluated solve (top row AVP-MBD,
  bottom row ALP-MBD), objective as background, constraint line in white;
* ``learning_curve.csv``/``.png`` -- one row per (method, training seed, update);
* ``policy_alp.npz``/``policy_avp.npz`` -- the primary seed's learned distribution
  (``logits``, ``mean``, ``log_std``; no pickle);
* ``config.json``       -- the :class:`Numerics2DConfig`.

The figures are drawn by :mod:`alpmbd.experiments.numerics_2d_plots`.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import functools
import io as _stdlib_io
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import io, sampler, schedules, validation
from alpmbd.adaptive import reinforce
from alpmbd.adaptive.distributions import ScheduleDist
from alpmbd.adaptive.spaces import SPACE_LABELS, Space, make_space
from alpmbd.experiments import common
from alpmbd.experiments.numerics_2d_plots import plot_clouds, plot_curve
from alpmbd.tasks import numeric2d

METHODS = ("avp", "alp")
"""The study's scheduler spaces (kinds of :data:`alpmbd.adaptive.spaces.SPACES`), in the
order they are trained (their keys are derived from the position) and shown: AVP-MBD on
top, ALP-MBD below (as the paper)."""

PAPER = {
    "source": "paper Fig. 2-D caption (its own objective and budget, not this problem)",
    "alp": {"sigma_max": 2.11, "T": 3},
    "avp": {"beta0": 0.000028, "beta1": 0.361, "T": 3},
}
"""The paper's reported learned parameters (after 30 REINFORCE updates)."""

SUCCESS_RADIUS = 0.1
"""A final solution within this distance of the constrained optimum counts as a success."""
NEAR_RADIUS = 0.2
"""Radius of the "concentration" metric: fraction of last-level samples this close to the optimum."""


@dataclasses.dataclass(frozen=True)
class Numerics2DConfig:
    """Budget of the 2-D study.

    Attributes:
      reinforce: REINFORCE hyperparameters, shared by ALP-MBD and AVP-MBD.
      T_min, T_max: range of ``T`` of both action spaces (the penalty is ``w_T T / T_max``).
      train_seeds: independent REINFORCE runs per method, >= 1 (the first is the primary run).
      eval_seeds: solves per evaluated policy, >= 1.
      num_samples: ``N`` per level of every solve (training and evaluation).
      temperature: ``lambda`` of the raw weighting.
      seed: base PRNG seed.
    """

    reinforce: reinforce.ReinforceConfig = reinforce.ReinforceConfig()
    T_min: int = 2
    T_max: int = 20
    train_seeds: int = 10
    eval_seeds: int = 200
    num_samples: int = numeric2d.NUM_SAMPLES
    temperature: float = numeric2d.TEMPERATURE
    seed: int = 0

    def __post_init__(self) -> None:
        validation.check_int_at_least("T_min", self.T_min, 2)
        validation.check_int_at_least("T_max", self.T_max, self.T_min)
        validation.check_int_at_least("train_seeds", self.train_seeds, 1)
        validation.check_int_at_least("eval_seeds", self.eval_seeds, 1)
        validation.check_int_at_least("num_samples", self.num_samples, 1)
        validation.check_positive("temperature", self.temperature)
        validation.check_int_at_least("seed", self.seed, 0)

    def space(self, kind: str) -> Space:
        """The action space of ``kind`` (``alp``/``avp``) with this config's ``T`` range.

        ALP keeps the paper's clipped Gaussian over ``sigma_max`` (``sigma_param="clip"``) in
        this small REINFORCE study, so its ``mean``/``log_std`` are in ``sigma_max`` units.
        """
        validation.check_choice("method", kind, METHODS)
        extra = {"sigma_param": "clip"} if kind == "alp" else {}
        return make_space(kind, T_min=self.T_min, T_max=self.T_max, **extra)

    @property
    def history_rows(self) -> int:
        """Levels recorded by evaluation solves: enough for ``T_max`` and the paper's ``T = 3``."""
        return max(self.T_max, PAPER["alp"]["T"], PAPER["avp"]["T"]) - 1

    def sampler_config(self, history: int = 0) -> sampler.SamplerConfig:
        """The sampler settings of every solve (raw weighting)."""
        return sampler.SamplerConfig(
            num_samples=self.num_samples, temperature=self.temperature, weighting="raw", history=history
        )


Config = Numerics2DConfig

QUICK = Numerics2DConfig(train_seeds=2, eval_seeds=50)
"""The ``--quick`` budget: 2 training seeds, 50 evaluation solves."""


def quality_fn(config: Numerics2DConfig) -> reinforce.QualityFn:
    """One solve of the 2-D problem from the start, scored by :func:`numeric2d.quality`.

    The same function object for equal sampler settings (so compiled updates are reused).
    """
    return _quality_fn(config.num_samples, config.temperature)


@functools.lru_cache(maxsize=8)
def _quality_fn(num_samples: int, temperature: float) -> reinforce.QualityFn:
    cfg = sampler.SamplerConfig(num_samples=num_samples, temperature=temperature, weighting="raw")
    return reinforce.sampler_quality(
        numeric2d.reward,
        jnp.asarray([numeric2d.START], jnp.float32),
        cfg,
        lambda mean: numeric2d.quality(mean[0]),
        numeric2d.constraint,
        lambda mean: numeric2d.feasible(mean[0]),
    )


@functools.lru_cache(maxsize=8)
def _solver(config: Numerics2DConfig, kind: str):
    cfg = config.sampler_config(history=config.history_rows)
    init = jnp.asarray([numeric2d.START], jnp.float32)

    def one(key, T, schedule):
        return sampler.sample(numeric2d.reward, key, init, T, schedule, cfg, numeric2d.constraint)

    return jax.jit(jax.vmap(one, in_axes=(0, None, None)))


def solve_seeds(config: Numerics2DConfig, T: int, schedule: schedules.Schedule, keys: jax.Array):
    """Solve from the start once per key with per-level history; leading axis = seeds.

    ``T`` (at most ``config.history_rows + 1``) and the schedule parameters are traced, so
    every policy of one schedule kind shares one compiled solve.
    """
    if not 2 <= T <= config.history_rows + 1:
        raise validation.InputError(f"T must lie in 2 .. {config.history_rows + 1} here, got {T}.")
    schedule = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), schedule)
    return _solver(config, schedule.name)(keys, jnp.int32(T), schedule)


@jax.jit
def _scores(final: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``(J, feasible, quality)`` of final solutions ``(S, 2)``, each ``(S,)``."""
    return numeric2d.objective(final), numeric2d.feasible(final), numeric2d.quality(final)


def evaluate(config: Numerics2DConfig, T: int, schedule: schedules.Schedule, key: jax.Array) -> tuple[dict, dict]:
    """Evaluate a fixed ``(T, schedule)`` on ``eval_seeds`` solves; returns (metrics, plot data)."""
    sampler.check_inputs(np.zeros((1, 2)), T, schedule)
    result = solve_seeds(config, T, schedule, jax.random.split(key, config.eval_seeds))
    final = np.asarray(result.mean[:, 0, :], dtype=float)
    opt = np.asarray(numeric2d.optimum())
    J, ok, q = (np.asarray(a) for a in _scores(result.mean[:, 0, :]))
    dist = np.linalg.norm(final - opt, axis=1)
    hist = result.info.history
    last = np.asarray(hist.samples[:, T - 2, :, 0, :], dtype=float)  # (seeds, N, 2): level 1
    last_dist = np.linalg.norm(last - opt, axis=-1)
    last_spread = np.sqrt(np.mean(np.sum((last - last.mean(axis=1, keepdims=True)) ** 2, axis=-1), axis=1))
    J_star = float(_scores(jnp.asarray([opt], jnp.float32))[0][0])
    metrics = {
        "T": int(T),
        "stds": [float(s) for s in schedule.stds(T)],
        "objective_mean": float(J.mean()),
        "objective_std": float(J.std()),
        "regret_mean": float(J.mean() - J_star),
        "quality_mean": float(q.mean()),
        "augmented_reward": float(q.mean() - config.reinforce.w_T * T / config.T_max),
        "feasible_rate": float(ok.mean()),
        "distance_mean": float(dist.mean()),
        "distance_median": float(np.median(dist)),
        "success_rate": float(np.mean(dist < SUCCESS_RADIUS)),
        "last_level_near_optimum": float(np.mean(last_dist < NEAR_RADIUS)),
        "last_level_spread": float(last_spread.mean()),
        "fallback_levels_mean": float(np.asarray(result.info.num_fallback).mean()),
        "eval_seeds": config.eval_seeds,
    }
    shown = int(np.argmin(np.abs(dist - np.median(dist))))  # a representative seed
    plot_data = {
        "samples": np.asarray(hist.samples[shown, :, :, 0, :]),
        "weights": np.asarray(hist.weights[shown]),
        "mean": np.asarray(hist.mean[shown, :, 0, :]),
        "level": np.asarray(hist.level[shown]),
        "std": np.asarray(hist.std[shown]),
        "final": final,
    }
    return metrics, plot_data


def _paper_schedule(kind: str) -> tuple[int, schedules.Schedule]:
    p = PAPER[kind]
    if kind == "alp":
        return p["T"], schedules.LPSchedule(sigma_max=p["sigma_max"])
    return p["T"], schedules.VPSchedule(beta0=p["beta0"], beta1=p["beta1"])


def _progress(desc: str, enabled: bool):
    from tqdm import tqdm

    def wrap(steps):
        return tqdm(steps, desc=desc, unit="update", leave=False, disable=not enabled)

    return wrap


def run(config: Numerics2DConfig, out: str | Path, progress: bool = True) -> dict:
    """Train, evaluate, and write every output file (module docstring) to ``out``; returns the JSON payload.

    ``progress`` shows a progress bar over the updates of each (method, training seed).
    """
    out = Path(out)
    common.write_config(out, dataclasses.asdict(config))
    qfn = quality_fn(config)
    opt = numeric2d.optimum()
    payload: dict = {
        "problem": problem_summary(),
        "paper": PAPER,
        "methods": {},
        "reinforce": dataclasses.asdict(config.reinforce),
    }
    curve_rows, plot_data = [], {}
    for m_index, kind in enumerate(METHODS):
        space = config.space(kind)
        runs = []
        for s in range(config.train_seeds):
            seed = config.seed + s
            key = jax.random.fold_in(jax.random.key(seed), 17 + m_index)
            start = time.perf_counter()
            res = reinforce.train(
                space, config.reinforce, qfn, key, progress=_progress(f"{SPACE_LABELS[kind]} seed {seed}", progress)
            )
            wall = time.perf_counter() - start
            T, schedule, learned = reinforce.mode_schedule(space, res.params)
            eval_key = jax.random.fold_in(jax.random.key(seed), 1000 + m_index)
            metrics, data = evaluate(config, T, schedule, eval_key)
            runs.append(
                {
                    "train_seed": seed,
                    "learned": learned,
                    "T_expected": res.curve[-1]["T_expected"],
                    "T_mode_prob": res.curve[-1]["T_mode_prob"],
                    "z_std": [res.curve[-1][f"z_std_{i}"] for i in range(space.continuous_dim)],
                    "final_batch_reward": res.curve[-1]["reward_mean"],
                    "train_wall_s": wall,
                    "evaluation": metrics,
                }
            )
            for row in res.curve:
                curve_rows.append({"method": kind, "train_seed": seed, **row})
            if s == 0:
                plot_data[kind] = data
                _write_policy(out / f"policy_{kind}.npz", res.params)
        T_p, sched_p = _paper_schedule(kind)
        paper_eval, _ = evaluate(config, T_p, sched_p, jax.random.fold_in(jax.random.key(config.seed), 2000 + m_index))
        primary = runs[0]
        payload["methods"][kind] = {
            "label": SPACE_LABELS[kind],
            "space": {"kind": space.kind, **dataclasses.asdict(space)},
            "learned": primary["learned"],
            "paper_learned": {k: v for k, v in PAPER[kind].items()},
            "evaluation": primary["evaluation"],
            "across_train_seeds": _across(runs),
            "runs": runs,
            "paper_params_on_this_problem": paper_eval,
        }
    payload["optimum"] = list(opt)
    payload["claims"] = claims(payload)
    io.write_json(out / "numerics_2d.json", payload)
    write_curve_csv(curve_rows, out / "learning_curve.csv")
    plot_curve(curve_rows, out / "learning_curve.png")
    plot_clouds(payload, plot_data, out / "numerics_2d.png")
    return payload


def _write_policy(path: Path, params: ScheduleDist) -> None:
    """The learned distribution's ``logits``, ``mean``, ``log_std`` as an ``.npz`` (no pickle)."""
    arrays = {name: np.asarray(getattr(params, name)) for name in ("logits", "mean", "log_std")}
    io.atomic_write(path, lambda f: np.savez(f, **arrays))


def write_curve_csv(rows: list[dict], path: str | Path) -> None:
    """The learning curve as CSV: one row per (method, training seed, update), columns in first-seen order."""
    fields: list[str] = []
    for row in rows:
        for k in row:
            if k not in fields:
                fields.append(k)
    buffer = _stdlib_io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=fields)
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k, "") for k in fields})
    io.write_text(path, buffer.getvalue())


def _across(runs: list[dict]) -> dict:
    keys = [k for k in runs[0]["learned"]]
    out = {}
    for k in keys:
        vals = np.asarray([r["learned"][k] for r in runs], dtype=float)
        out[k] = {"median": float(np.median(vals)), "min": float(vals.min()), "max": float(vals.max())}
    for k in ("augmented_reward", "quality_mean", "objective_mean", "feasible_rate", "success_rate", "distance_mean"):
        vals = np.asarray([r["evaluation"][k] for r in runs], dtype=float)
        out[k] = {"median": float(np.median(vals)), "min": float(vals.min()), "max": float(vals.max())}
    out["train_seeds"] = len(runs)
    return out


def problem_summary() -> dict:
    """The problem's parameters and reference points (for the JSON)."""
    opt = numeric2d.optimum()
    loc = numeric2d.local_optimum()
    return {
        "objective": "J(x) = -sum_m depth_m exp(-|x - c_m|^2 / (2 width_m^2))",
        "modes": [{"depth": d, "centre": [c0, c1], "width": w} for d, c0, c1, w in numeric2d.MODES],
        "constraint": "3 x0 - x1 >= 2",
        "box": list(numeric2d.DOMAIN),
        "start": list(numeric2d.START),
        "optimum": list(opt),
        "J_optimum": float(numeric2d.objective(jnp.asarray(opt, jnp.float32))),
        "local_optimum": list(loc),
        "J_local_optimum": float(numeric2d.objective(jnp.asarray(loc, jnp.float32))),
        "quality": "-J if feasible else -1 - max(0, 2 - (3 x0 - x1))",
        "success_radius": SUCCESS_RADIUS,
        "near_radius": NEAR_RADIUS,
    }


def claims(payload: dict) -> dict[str, bool]:
    """The paper's claims checked on the primary run's evaluation (ALP vs AVP)."""
    alp, avp = payload["methods"]["alp"], payload["methods"]["avp"]
    ea, ev = alp["evaluation"], avp["evaluation"]
    acr_a, acr_v = alp["across_train_seeds"], avp["across_train_seeds"]
    return {
        "ALP's evaluated reward q - w_T T / T_max is at least AVP's": ea["augmented_reward"] >= ev["augmented_reward"],
        "ALP's final solution is at least as good as AVP's (mean J)": ea["objective_mean"] <= ev["objective_mean"],
        "ALP uses no more levels than AVP (learned T)": ea["T"] <= ev["T"],
        "ALP's last level is more concentrated near the optimum": ea["last_level_near_optimum"]
        > ev["last_level_near_optimum"],
        "across training seeds, ALP's median learned T <= AVP's": acr_a["T"]["median"] <= acr_v["T"]["median"],
        "across training seeds, ALP's median quality >= AVP's": acr_a["quality_mean"]["median"]
        >= acr_v["quality_mean"]["median"],
        "across training seeds, ALP's median evaluated reward >= AVP's": acr_a["augmented_reward"]["median"]
        >= acr_v["augmented_reward"]["median"],
    }


def format_summary(payload: dict) -> str:
    """A short table: learned parameters (ours, the paper's) and final quality per method."""
    lines = [
        f"{'method':<8} {'learned (ours)':<34} {'paper reported':<34} {'mean J':>7} {'feasible':>8} "
        f"{'success':>7} {'dist':>6} {'q-w_T*T/T_max':>13}"
    ]
    for kind in ("alp", "avp"):
        rec = payload["methods"][kind]
        ours = ", ".join(f"{k}={v:.3g}" for k, v in rec["learned"].items())
        paper = ", ".join(f"{k}={v:.3g}" for k, v in rec["paper_learned"].items())
        ev = rec["evaluation"]
        lines.append(
            f"{rec['label']:<8} {ours:<34} {paper:<34} {ev['objective_mean']:>7.3f} {ev['feasible_rate']:>8.0%} "
            f"{ev['success_rate']:>7.0%} {ev['distance_mean']:>6.3f} {ev['augmented_reward']:>13.3f}"
        )
    x0, x1 = payload["optimum"]
    lines.append(
        f"(mean over {payload['methods']['alp']['evaluation']['eval_seeds']} solves of each learned policy's mode; "
        f"constrained optimum ({x0:.4f}, {x1:.4f}), J* = {payload['problem']['J_optimum']:.4f}; "
        f"success = within {SUCCESS_RADIUS} of it)"
    )
    for claim, holds in payload["claims"].items():
        lines.append(f"  {'holds' if holds else 'FAILS'}: {claim}")
    return "\n".join(lines)


def _cmd(args: argparse.Namespace) -> int:
    base = QUICK if args.quick else Numerics2DConfig()
    validation.check_int_at_least("--seed", args.seed, 0)
    config = dataclasses.replace(base, seed=args.seed)
    out = common.out_dir(args, "numerics2d")
    payload = run(config, out, progress=not args.quiet)
    print(format_summary(payload))
    print(f"results: {out / 'numerics_2d.json'}\nfigure:  {out / 'numerics_2d.png'}")
    print(f"curve:   {out / 'learning_curve.csv'}")
    return 0


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd numerics2d`` (``--out DIR``, ``--quick``, ``--seed``, ``--quiet``)."""
    p = subparsers.add_parser(
        "numerics2d",
        help="the paper's 2-D REINFORCE study (Fig. 2-D): ALP-MBD vs AVP-MBD",
        description="Run the paper's 2-D study (Fig. 2-D): train ALP-MBD and AVP-MBD schedulers with REINFORCE, "
        "then evaluate them; writes the results and figures to --out.",
    )
    p.add_argument("--quick", action="store_true", help="2 training seeds, 50 evaluation seeds (default: 10 and 200)")
    p.add_argument("--seed", type=int, default=0, help="base seed, >= 0 [0]")
    common.add_run_args(p, "numerics2d")
    p.set_defaults(func=_cmd)

"""Paper Fig. 2-D: ALP-MBD vs AVP-MBD, schedules learned by REINFORCE (DESIGN section 3 (d)).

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
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import functools
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import sampler, schedules, validation
from alpmbd.adaptive import reinforce
from alpmbd.adaptive.spaces import ALPSpace, AVPSpace, Space
from alpmbd.tasks import numeric2d

METHODS = ("avp", "alp")
"""Row order of the figure: AVP-MBD on top, ALP-MBD below (as the paper)."""
LABELS = {"alp": "ALP-MBD", "avp": "AVP-MBD"}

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
        """The action space of ``kind`` (``alp``/``avp``) with this config's ``T`` range."""
        validation.check_choice("method", kind, METHODS)
        cls = ALPSpace if kind == "alp" else AVPSpace
        return cls(T_min=self.T_min, T_max=self.T_max)

    @property
    def history_rows(self) -> int:
        """Levels recorded by evaluation solves: enough for ``T_max`` and the paper's ``T = 3``."""
        return max(self.T_max, PAPER["alp"]["T"], PAPER["avp"]["T"]) - 1

    def sampler_config(self, history: int = 0) -> sampler.SamplerConfig:
        """The sampler settings of every solve (raw weighting)."""
        return sampler.SamplerConfig(
            num_samples=self.num_samples, temperature=self.temperature, weighting="raw", history=history
        )


QUICK = Numerics2DConfig(train_seeds=2, eval_seeds=50)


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


def run(config: Numerics2DConfig, out_dir: str | Path, progress: bool = True) -> dict:
    """Train, evaluate, and write every output file (module docstring) to ``out_dir``; returns the JSON payload."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(dataclasses.asdict(config), indent=2))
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
                space, config.reinforce, qfn, key, progress=_progress(f"{LABELS[kind]} seed {seed}", progress)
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
                np.savez(
                    out / f"policy_{kind}.npz",
                    logits=np.asarray(res.params.logits),
                    mean=np.asarray(res.params.mean),
                    log_std=np.asarray(res.params.log_std),
                )
        T_p, sched_p = _paper_schedule(kind)
        paper_eval, _ = evaluate(config, T_p, sched_p, jax.random.fold_in(jax.random.key(config.seed), 2000 + m_index))
        primary = runs[0]
        payload["methods"][kind] = {
            "label": LABELS[kind],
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
    (out / "numerics_2d.json").write_text(json.dumps(payload, indent=2, allow_nan=False))
    _write_curve_csv(curve_rows, out / "learning_curve.csv")
    plot_curve(curve_rows, out / "learning_curve.png")
    plot_clouds(payload, plot_data, out / "numerics_2d.png")
    return payload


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


def _write_curve_csv(rows: list[dict], path: Path) -> None:
    fields: list[str] = []
    for row in rows:
        for k in row:
            if k not in fields:
                fields.append(k)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k, "") for k in fields})


def plot_curve(rows: list[dict], path: Path) -> None:
    """Learning curves: batch reward, expected ``T``, and the continuous parameters' modes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(17, 3.6))
    colors = {"alp": "tab:orange", "avp": "tab:blue"}
    for kind in METHODS:
        seeds = sorted({r["train_seed"] for r in rows if r["method"] == kind})
        for j, seed in enumerate(seeds):
            rs = [r for r in rows if r["method"] == kind and r["train_seed"] == seed]
            u = [r["update"] for r in rs]
            kw = dict(color=colors[kind], lw=2.0 if j == 0 else 0.7, alpha=1.0 if j == 0 else 0.4)
            label = LABELS[kind] if j == 0 else None
            axes[0].plot(u[1:], [r["reward_mean"] for r in rs[1:]], label=label, **kw)
            axes[1].plot(u, [r["T_expected"] for r in rs], label=label, **kw)
            if kind == "alp":
                axes[2].plot(u, [r["mode_sigma_max"] for r in rs], label=label, **kw)
            else:
                axes[3].plot(u, [r["mode_beta1"] for r in rs], label="beta1" if j == 0 else None, **kw)
                kw0 = dict(kw, ls="--")
                axes[3].plot(u, [r["mode_beta0"] for r in rs], label="beta0" if j == 0 else None, **kw0)
    axes[0].set_title("batch mean of r - w_T T / T_max")
    axes[1].set_title("E[T] under the policy")
    axes[2].set_title("ALP-MBD: sigma_max (policy mean)")
    axes[3].set_title("AVP-MBD: beta0, beta1 (policy mean)")
    axes[3].set_yscale("log")
    for ax in axes:
        ax.set_xlabel("policy-gradient update")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_clouds(payload: dict, plot_data: dict, path: Path) -> None:
    """Sample clouds per level (top row AVP-MBD, bottom row ALP-MBD), objective as background."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    X0, X1, J = numeric2d.objective_grid(201)
    opt = payload["optimum"]
    cols = max(payload["methods"][k]["evaluation"]["T"] - 1 for k in METHODS) + 1
    fig, axes = plt.subplots(2, cols, figsize=(3.3 * cols, 6.8), squeeze=False)
    line_x = np.linspace(-1, 1, 2)
    for row, kind in enumerate(METHODS):
        rec = payload["methods"][kind]
        data = plot_data[kind]
        T = rec["evaluation"]["T"]
        params = ", ".join(f"{k}={v:.3g}" for k, v in rec["learned"].items() if k != "T")
        for col in range(cols):
            ax = axes[row, col]
            ax.contourf(X0, X1, J, levels=30, cmap="viridis_r")
            ax.plot(line_x, 3 * line_x - 2, color="white", lw=1.5)
            ax.set_xlim(-1.06, 1.06)
            ax.set_ylim(-1.06, 1.06)
            ax.set_aspect("equal")
            ax.plot(*opt, marker="*", color="red", ms=10, mec="k", ls="none", zorder=4)
            ax.plot(*numeric2d.START, marker="o", color="white", ms=5, mec="k", ls="none")
            if col < T - 1:
                pts = data["samples"][col]
                color = "tab:orange" if kind == "alp" else "tab:cyan"
                ax.scatter(pts[:, 0], pts[:, 1], s=7, color=color, alpha=0.7, clip_on=False, zorder=3)
                ax.plot(*data["mean"][col], marker="x", color="k", ms=9, mew=2, ls="none", zorder=5)
                ax.set_title(f"{LABELS[kind]}: level {int(data['level'][col])}, std {data['std'][col]:.2f}", fontsize=9)
            elif col == cols - 1:
                fin = data["final"]
                ax.scatter(fin[:, 0], fin[:, 1], s=8, color="red", alpha=0.5, clip_on=False, zorder=3)
                ev = rec["evaluation"]
                ax.set_title(
                    f"final means ({ev['eval_seeds']} seeds): success {ev['success_rate']:.0%}, "
                    f"feasible {ev['feasible_rate']:.0%}",
                    fontsize=8,
                )
            else:
                ax.cla()
                ax.axis("off")
                ax.text(
                    0.5,
                    0.5,
                    f"{LABELS[kind]}: T = {T}\n(no level here)",
                    ha="center",
                    va="center",
                    fontsize=9,
                    transform=ax.transAxes,
                )
                continue
            if col == 0:
                ax.set_ylabel(f"{LABELS[kind]}\nT={T}, {params}\nx1", fontsize=9)
            if row == 1:
                ax.set_xlabel("x0")
    fig.suptitle(
        "Sample clouds per level of one evaluated solve of each learned policy (x: weighted mean after the level, "
        "*: constrained optimum, o: start, white line: 3 x0 - x1 = 2, feasible below-right; samples on the box "
        "edge were clipped)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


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
    out = Path(args.out) if args.out else Path("runs") / f"numerics2d-{time.strftime('%Y%m%d-%H%M%S')}"
    payload = run(config, out, progress=not args.quiet)
    print(format_summary(payload))
    print(f"results: {out / 'numerics_2d.json'}\nfigure:  {out / 'numerics_2d.png'}")
    print(f"curve:   {out / 'learning_curve.csv'}")
    return 0


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd numerics2d`` (``--out DIR``, ``--quick``, ``--seed``, ``--quiet``)."""
    p = subparsers.add_parser("numerics2d", help="the paper's 2-D REINFORCE study (Fig. 2-D): ALP-MBD vs AVP-MBD")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder [runs/numerics2d-<time>]")
    p.add_argument("--quick", action="store_true", help="2 training seeds, 50 evaluation seeds (default: 10 and 200)")
    p.add_argument("--seed", type=int, default=0, help="base seed, >= 0 [0]")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd)

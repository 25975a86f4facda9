"""Paper Fig. 1-D: VP-MBD vs LP-MBD on three 1-D objectives (``alpmbd numerics``).

The objectives are :data:`alpmbd.tasks.numeric.EXAMPLES`: (a) ``mbd`` at ``T = 20``,
(b) ``gaussian`` at ``T = 2``, (c) ``mixture`` at ``T = 5``. Both methods use the paper's
parameters for every example (``beta0 = 1e-4``, ``beta1 = 1e-2``, ``sigma_max = 1.8``,
raw weighting); only ``T`` changes. Each (example, method) pair is solved from ``x = 0``
for many seeds at once (``vmap`` over keys).

:func:`run` writes ``numerics_1d.json`` (one record per example and method, the payload),
``numerics_1d.png`` and ``config.json`` into the output folder.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import io, methods, sampler, validation
from alpmbd.experiments import command, common
from alpmbd.tasks import numeric

ENVELOPE_OPTIMA = (-(0.5**0.25), 0.5**0.25)
"""Optima of example (a)'s envelope ``(x^4 - 0.5)^2``: its ripple (amplitude 0.04, period
0.1) is below the weighting temperature 0.05, so the weighted mean cannot resolve it and
(a) counts as solved at either envelope optimum."""


@dataclasses.dataclass(frozen=True)
class Numerics1DConfig:
    """Budget of the 1-D study.

    Attributes:
      seeds: independent solves per (example, method), >= 1.
      num_samples: samples per level.
      beta0, beta1: VP-MBD's schedule (the paper's values).
      sigma_max: LP-MBD's schedule (the paper's value).
      seed: base PRNG seed.
    """

    seeds: int = 100
    num_samples: int = 1024
    beta0: float = 1e-4
    beta1: float = 1e-2
    sigma_max: float = 1.8
    seed: int = 0

    def __post_init__(self) -> None:
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_int_at_least("num_samples", self.num_samples, 1)


COMMAND = "numerics"
"""The ``alpmbd`` subcommand this module registers."""
Config = Numerics1DConfig

QUICK = Numerics1DConfig(seeds=20, num_samples=512)
"""The ``--quick`` budget: 20 seeds, 512 samples."""


def _optima(example: numeric.Example1D) -> list[float]:
    return list(ENVELOPE_OPTIMA) if example.name == "mbd" else [example.optimum()]


def _method(name: str, example: numeric.Example1D, config: Numerics1DConfig, history: int) -> methods.Method:
    common = dict(num_samples=config.num_samples, temperature=example.temperature, weighting="raw", history=history)
    if name == "vp":
        return methods.vp_mbd(config.beta0, config.beta1, **common)
    return methods.lp_mbd(config.sigma_max, **common)


def solve_seeds(example: numeric.Example1D, method: methods.Method, keys: jax.Array) -> sampler.SampleResult:
    """Solve ``example`` from ``x = 0`` once per key; leading axis of the result = seeds."""
    init = jnp.zeros((1, 1))

    def one(key):
        return sampler.sample(example.reward, key, init, example.T, method.schedule, method.config)

    return jax.jit(jax.vmap(one))(keys)


def compute(config: Numerics1DConfig) -> tuple[list[dict], dict]:
    """Solve every example with both methods; returns the JSON records and the plot data (nothing written)."""
    records, plot_data = [], {}
    for ex_index, (name, example) in enumerate(numeric.EXAMPLES.items()):
        optima = np.asarray(_optima(example))
        j_star = float(np.min(example.objective(jnp.asarray(optima, jnp.float32))))
        j_star = min(j_star, float(example.objective(jnp.float32(example.optimum()))))
        for m_index, method_name in enumerate(("vp", "lp")):
            method = _method(method_name, example, config, history=example.T - 1)
            keys = jax.random.split(jax.random.key(config.seed + 1000 * ex_index + m_index), config.seeds)
            result = solve_seeds(example, method, keys)
            final_x = np.asarray(result.mean[:, 0, 0], dtype=float)
            errors = np.min(np.abs(final_x[:, None] - optima[None, :]), axis=1)
            regret = np.asarray(example.objective(jnp.asarray(final_x, jnp.float32))) - j_star
            records.append(
                {
                    "example": name,
                    "method": method_name,
                    "T": example.T,
                    "optimum_x": [round(float(x), 6) for x in optima],
                    "final_x_mean": float(final_x.mean()),
                    "final_x_std": float(final_x.std()),
                    "abs_error_mean": float(errors.mean()),
                    "abs_error_max": float(errors.max()),
                    "regret_mean": float(regret.mean()),
                    "seeds": config.seeds,
                    "num_samples": config.num_samples,
                    "max_std": float(method.schedule.stds(example.T).max()),
                    "final_x": [round(float(x), 6) for x in final_x],
                }
            )
            hist = result.info.history
            shown = int(np.argmin(np.abs(errors - np.median(errors))))  # a representative seed
            plot_data[(name, method_name)] = {
                "samples": np.asarray(hist.samples[shown, :, :, 0, 0]),
                "weights": np.asarray(hist.weights[shown]),
                "mean": np.asarray(hist.mean[shown, :, 0, 0]),
                "level": np.asarray(hist.level[shown]),
                "final_x": final_x,
            }
    return records, plot_data


def plot(records: list[dict], plot_data: dict, path: str | Path) -> Path:
    """One row per example: the objective, then VP-MBD's and LP-MBD's iterates per level; returns ``path``."""
    plt = common.pyplot()
    names = list(numeric.EXAMPLES)
    fig, axes = plt.subplots(len(names), 3, figsize=(13, 3.2 * len(names)), squeeze=False)
    xs = np.linspace(*numeric.DOMAIN, 2001)
    for row, name in enumerate(names):
        example = numeric.EXAMPLES[name]
        J = np.asarray(example.objective(jnp.asarray(xs, jnp.float32)))
        ax = axes[row, 0]
        ax.plot(xs, J, color="k")
        for rec in records:
            if rec["example"] == name:
                for x in rec["optimum_x"]:
                    ax.axvline(x, color="tab:green", ls=":", lw=1)
        ax.set_title(f"({'abc'[row]}) {name}: J(x), T = {example.T}")
        ax.set_xlabel("x")
        for col, method_name in enumerate(("vp", "lp"), start=1):
            data = plot_data[(name, method_name)]
            rec = next(r for r in records if r["example"] == name and r["method"] == method_name)
            ax = axes[row, col]
            ax.plot(xs, J, color="0.8", lw=1)
            levels = data["level"]
            scale = (J.max() - J.min()) or 1.0
            for j, level in enumerate(levels):
                if level < 0:
                    continue
                offset = J.max() + scale * 0.15 * (j + 1)
                show = slice(0, min(200, data["samples"].shape[1]))
                ax.scatter(
                    data["samples"][j, show],
                    np.full(data["samples"][j, show].shape, offset),
                    s=4,
                    alpha=0.3,
                    color="tab:blue" if method_name == "vp" else "tab:orange",
                )
                ax.plot([data["mean"][j]], [offset], "kx")
            ax.scatter(
                data["final_x"],
                np.asarray(example.objective(jnp.asarray(data["final_x"]))),
                color="tab:red",
                s=12,
                zorder=3,
                label="final mean (all seeds)",
            )
            label = "VP-MBD" if method_name == "vp" else "LP-MBD"
            ax.set_title(
                f"{label}: mean |err| = {rec['abs_error_mean']:.3f}, max std = {rec['max_std']:.2f}", fontsize=10
            )
            ax.set_xlabel("x    dots: samples per level (top row: level T-1), x: mean")
            ax.set_xlim(*numeric.DOMAIN)
            ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    return common.save_figure(fig, path)


def run(config: Numerics1DConfig, out: str | Path, progress: bool = True) -> list[dict]:
    """Run the study and write ``config.json``, ``numerics_1d.json``, ``numerics_1d.png`` to ``out``.

    Returns the records written to ``numerics_1d.json`` (one per example and method, in
    the order of :data:`~alpmbd.tasks.numeric.EXAMPLES`, VP-MBD first). ``progress`` is
    unused (the study has no progress bar).
    """
    out = Path(out)
    common.write_config(out, dataclasses.asdict(config))
    records, plot_data = compute(config)
    io.write_json(out / "numerics_1d.json", records)
    plot(records, plot_data, out / "numerics_1d.png")
    return records


def claims(records: list[dict], tolerance: float = 0.05) -> dict[str, bool]:
    """The paper's three claims, checked on the records (``tolerance`` on the mean |error|)."""
    err = {(r["example"], r["method"]): r["abs_error_mean"] for r in records}
    return {
        "(a) both reach the optimum at T=20": err[("mbd", "vp")] < tolerance and err[("mbd", "lp")] < tolerance,
        "(b) at T=2 LP reaches it, VP does not": err[("gaussian", "lp")] < tolerance
        and err[("gaussian", "vp")] > 10 * tolerance,
        "(c) at T=5 LP finds the better mode, VP does not": err[("mixture", "lp")] < tolerance
        and err[("mixture", "vp")] > 10 * tolerance,
    }


def format_summary(payload: list[dict]) -> str:
    """One table row per example and method, then each claim of :func:`claims` (holds/FAILS)."""
    lines = [
        f"{'example':<10} {'method':<6} {'T':>3} {'max std':>8} {'optimum':>16} {'final x (mean+-std)':>22} "
        f"{'|err| mean':>10} {'regret':>8}",
    ]
    for r in payload:
        opt = "/".join(f"{x:+.3f}" for x in r["optimum_x"])
        final = f"{r['final_x_mean']:+.3f} +- {r['final_x_std']:.3f}"
        lines.append(
            f"{r['example']:<10} {r['method'].upper() + '-MBD':<6} {r['T']:>3} {r['max_std']:>8.3f} {opt:>16} "
            f"{final:>22} {r['abs_error_mean']:>10.4f} {r['regret_mean']:>8.4f}"
        )
    for claim, holds in claims(payload).items():
        lines.append(f"  {'holds' if holds else 'FAILS'}: {claim}")
    return "\n".join(lines)


def config_from_args(quick: bool, seeds: int | None) -> Numerics1DConfig:
    """The command's config: :data:`QUICK` or the full budget, ``seeds`` overriding its seed count (>= 1)."""
    config = QUICK if quick else Numerics1DConfig()
    if seeds is not None:
        validation.check_int_at_least("--seeds", seeds, 1)
        config = dataclasses.replace(config, seeds=seeds)
    return config


def _config(args: argparse.Namespace) -> Numerics1DConfig:
    return config_from_args(args.quick, args.seeds)


def _arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="20 seeds, 512 samples (default: 100 seeds, 1024)")
    p.add_argument("--seeds", type=int, default=None, help="override the number of seeds (>= 1)")


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd numerics`` (``--quick``, ``--seeds``, ``--quiet``, ``--out``) through
    :func:`alpmbd.experiments.command.add_command`."""
    command.add_command(
        subparsers,
        __name__,
        help="the paper's 1-D numerical study (Fig. 1-D)",
        description="Run the paper's 1-D numerical study (Fig. 1-D) over many seeds; writes numerics_1d.json, "
        "numerics_1d.png and config.json to --out.",
        outputs=(("results", ("numerics_1d.json",)), ("figure", ("numerics_1d.png",))),
        arguments=_arguments,
        make_config=_config,
    )

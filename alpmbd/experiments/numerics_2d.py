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

This module runs the study and registers its command. The settings are in
:mod:`~alpmbd.experiments.numerics_2d_config`, the solves and their evaluation in
:mod:`~alpmbd.experiments.numerics_2d_solve`, the CSV, policy files, summary and claims in
:mod:`~alpmbd.experiments.numerics_2d_report`, the figures in
:mod:`~alpmbd.experiments.numerics_2d_plots`; their public names are re-exported here.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import jax

from alpmbd import io, validation
from alpmbd.adaptive import reinforce
from alpmbd.adaptive.spaces import SPACE_LABELS
from alpmbd.experiments import command, common
from alpmbd.experiments.config_args import config_kwargs
from alpmbd.experiments.numerics_2d_config import (
    METHODS,
    NEAR_RADIUS,
    PAPER,
    QUICK,
    SUCCESS_RADIUS,
    Config,
    Numerics2DConfig,
    paper_schedule,
)
from alpmbd.experiments.numerics_2d_plots import plot_clouds, plot_curve
from alpmbd.experiments.numerics_2d_report import across, claims, format_summary, write_curve_csv, write_policy
from alpmbd.experiments.numerics_2d_solve import evaluate, problem_summary, quality_fn, solve_seeds
from alpmbd.tasks import numeric2d

__all__ = [
    "COMMAND",
    "METHODS",
    "NEAR_RADIUS",
    "PAPER",
    "QUICK",
    "SUCCESS_RADIUS",
    "Config",
    "Numerics2DConfig",
    "add_subcommand",
    "claims",
    "evaluate",
    "format_summary",
    "paper_schedule",
    "problem_summary",
    "quality_fn",
    "run",
    "solve_seeds",
    "write_curve_csv",
]

COMMAND = "numerics2d"
"""The ``alpmbd`` subcommand this module registers."""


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
                write_policy(out / f"policy_{kind}.npz", res.params)
        T_p, sched_p = paper_schedule(kind)
        paper_eval, _ = evaluate(config, T_p, sched_p, jax.random.fold_in(jax.random.key(config.seed), 2000 + m_index))
        primary = runs[0]
        payload["methods"][kind] = {
            "label": SPACE_LABELS[kind],
            "space": {"kind": space.kind, **dataclasses.asdict(space)},
            "learned": primary["learned"],
            "paper_learned": {k: v for k, v in PAPER[kind].items()},
            "evaluation": primary["evaluation"],
            "across_train_seeds": across(runs),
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


def _config(args: argparse.Namespace) -> Numerics2DConfig:
    """:data:`QUICK` or the full budget, with the options (``--seed``) in place of its fields."""
    validation.check_int_at_least("--seed", args.seed, 0)
    base = QUICK if args.quick else Numerics2DConfig()
    return dataclasses.replace(base, **config_kwargs(Numerics2DConfig, args))


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd numerics2d`` (``--seed``, ``--quick``, ``--quiet``, ``--out``) through
    :func:`alpmbd.experiments.command.add_command`."""
    command.add_command(
        subparsers,
        __name__,
        help="the paper's 2-D REINFORCE study (Fig. 2-D): ALP-MBD vs AVP-MBD",
        description="Run the paper's 2-D study (Fig. 2-D): train ALP-MBD and AVP-MBD schedulers with REINFORCE, "
        "then evaluate them; writes the results and figures to --out.",
        outputs=(
            ("results", ("numerics_2d.json",)),
            ("figure", ("numerics_2d.png",)),
            ("curve", ("learning_curve.csv",)),
        ),
        arguments=lambda p: p.add_argument(
            "--quick", action="store_true", help="2 training seeds, 50 evaluation seeds (default: 10 and 200)"
        ),
        make_config=_config,
    )

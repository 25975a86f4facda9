"""Where the compute goes: a scheduler's ``T`` and ``sigma_max`` beside the oracle's choice at the same states.

:func:`oracle_along` drives one episode of a scheduler policy on the per-step path (the
episode ``alpmbd generalize`` drives for that seed), records the state and warm start of
every step, and asks the oracle (:func:`alpmbd.evaluation.oracle.oracle_choice`, its
default grid) what it would choose there. :func:`plot_compute_map` draws ``T`` and
``sigma_max`` of both against obstacle proximity, against ``|curvature|``, and against
each other (``where_compute_goes.png``); :func:`alpmbd.evaluation.oracle.agreement`
gives their correlation and mean absolute difference.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import jax
import numpy as np

from alpmbd import mpc
from alpmbd.adaptive.controller import AdaptiveController
from alpmbd.adaptive.policy_io import load_policy, observation_kind
from alpmbd.evaluation import oracle
from alpmbd.experiments import adaptive_run, common
from alpmbd.tasks import vehicle


class _Recorder:
    """A controller that remembers the ``(state, plan, key)`` of every call and delegates it."""

    def __init__(self, controller: AdaptiveController) -> None:
        self.controller, self.calls = controller, []

    def initial_plan(self):
        return self.controller.initial_plan()

    def __call__(self, key, state, plan):
        self.calls.append((state, plan, key))
        return self.controller(key, state, plan)


def oracle_along(
    policy_dir: str | Path,
    track: str,
    seed: int = 0,
    num_samples: int = 100,
    horizon: int = 50,
    temperature: float = vehicle.TEMPERATURE,
    grid: oracle.OracleGrid = oracle.OracleGrid(),
    progress: Any = None,
) -> dict:
    """One episode of the policy (its most likely actions; key ``key(seed)``) and the oracle's choice at each state.

    Returns per-step arrays: ``T``, ``sigma_max`` (the policy's), ``oracle_T``,
    ``oracle_sigma_max``, ``obstacle_distance`` (m), ``curvature`` (1/m), plus ``agreement``
    (``{"T": ..., "sigma_max": ...}`` of :func:`alpmbd.evaluation.oracle.agreement`).
    """
    policy, params, meta = load_policy(policy_dir, expect_task="vehicle")
    task = vehicle.make_task(track, observation=observation_kind(meta))
    config = mpc.MPCConfig(horizon=horizon, sampler=policy.space.sampler_config(num_samples, temperature))
    recorder = _Recorder(AdaptiveController(task, config, policy, params))
    episode = adaptive_run.drive_adaptive(task, recorder, jax.random.key(seed), progress)
    choose = jax.jit(lambda s, p, k: oracle.oracle_choice(task, config, grid, s, p, jax.random.split(k)[0]))
    picks = [choose(state, plan, key) for state, plan, key in recorder.calls]
    out = {
        "T": np.asarray(episode["T"], float),
        "sigma_max": np.asarray(episode["sigma_max"], float),
        "oracle_T": np.asarray([float(T) for T, _ in picks]),
        "oracle_sigma_max": np.asarray([float(s) for _, s in picks]),
        "obstacle_distance": np.asarray(episode["obstacle_distance"], float),
        "curvature": np.asarray(episode["curvature"], float),
    }
    out["agreement"] = {
        "T": oracle.agreement(out["T"], out["oracle_T"]),
        "sigma_max": oracle.agreement(out["sigma_max"], out["oracle_sigma_max"]),
        "mean_T": {"policy": float(out["T"].mean()), "oracle": float(out["oracle_T"].mean())},
    }
    return out


def plot_compute_map(along: dict, path: Path, title: str) -> None:
    """2 x 3 panels: ``T`` (top) and ``sigma_max`` (bottom) of the policy and the oracle against obstacle
    proximity, against ``|curvature|``, and the policy's against the oracle's."""
    plt = common.pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5), layout="constrained")
    rng = np.random.default_rng(0)
    dist = np.minimum(along["obstacle_distance"], 30.0)
    curv = np.abs(along["curvature"])
    for row, (key, label) in enumerate((("T", "T (noise levels)"), ("sigma_max", "sigma_max"))):
        mine, theirs = along[key], along[f"oracle_{key}"]
        jitter = 0.3 if key == "T" else 0.01
        for col, (x, xlabel) in enumerate(
            ((dist, "distance to the nearest obstacle (m, capped at 30)"), (curv, "|curvature| of the reference (1/m)"))
        ):
            ax = axes[row, col]
            ax.scatter(
                x, theirs + rng.normal(0, jitter, theirs.shape), s=6, alpha=0.45, color="tab:gray", label="oracle"
            )
            ax.scatter(x, mine, s=6, alpha=0.6, color="tab:green", label="ALP")
            ax.set_xlabel(xlabel)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        ax = axes[row, 2]
        ax.scatter(theirs + rng.normal(0, jitter, theirs.shape), mine, s=6, alpha=0.5, color="tab:green")
        lim = [min(mine.min(), theirs.min()), max(mine.max(), theirs.max())]
        ax.plot(lim, lim, "k--", lw=0.8)
        a = along["agreement"][key]
        corr = "n/a" if a["corr"] is None else f"{a['corr']:+.2f}"
        ax.set_title(
            f"ALP against the oracle at the same states: corr {corr}, mean |diff| {a['mean_abs_diff']:.2f}", fontsize=8
        )
        ax.set_xlabel(f"oracle's {label}")
        ax.set_ylabel(f"ALP's {label}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, markerscale=2)
    fig.suptitle(title, fontsize=10)
    common.save_figure(fig, path)

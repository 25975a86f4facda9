"""Receding-horizon control over any task with any schedule and weighting.

At every control step: plan ``H`` controls with the sampler from a warm start, apply the
first one, and warm start the next plan by shifting the last plan one step (the final
control is repeated). ``T`` and the schedule may change at every step (that is what the
adaptive scheduler does) without recompiling.

A *task* is any :class:`~alpmbd.tasks.base.MPCTask`: an object with

* ``control_dim: int``;
* ``step(state, u) -> (state, metrics)`` where ``metrics.reward`` is the step reward and
  ``state.done`` says the episode is over (a done state stays as it is);
* ``plan_reward(state) -> reward_fn`` with ``reward_fn: (N, H, nu) -> (N,)``;
* ``reset(...) -> state`` (used by the callers, not here).

Two ways to run it:

* :func:`run_episode` -- the whole episode under one ``jit`` (a ``lax.while_loop`` over control
  steps; vmap it over keys for seeds), for experiments; :func:`run_scheduled_episode`
  is the same with ``(T, schedule)`` chosen from the state at every step (a scheduler);
* :class:`Controller` -- one compiled control step for real-time use, returning the
  control and diagnostics.

Modules: :mod:`~alpmbd.mpc.step` (settings, one solve, the warm-start shift),
:mod:`~alpmbd.mpc.guard` (the safety net), :mod:`~alpmbd.mpc.episode` (whole episodes),
:mod:`~alpmbd.mpc.controller` (the per-step controller). Their public names are
re-exported here (``from alpmbd import mpc; mpc.run_episode``).
"""

from alpmbd.mpc.controller import Controller, step_compiler_options
from alpmbd.mpc.episode import EpisodeResult, run_episode, run_planned_episode, run_scheduled_episode
from alpmbd.mpc.guard import GUARD_KEY, Guard, guard_step
from alpmbd.mpc.step import MPCConfig, StepInfo, plan_step, shift_plan, top_std

__all__ = [
    "Controller",
    "EpisodeResult",
    "GUARD_KEY",
    "Guard",
    "MPCConfig",
    "StepInfo",
    "guard_step",
    "plan_step",
    "run_episode",
    "run_planned_episode",
    "run_scheduled_episode",
    "shift_plan",
    "step_compiler_options",
    "top_std",
]

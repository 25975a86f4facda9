"""Pictures of a traffic episode: an offline GIF of the road, the vehicles, the ego's plan, and ``T`` / ``sigma_max``.

:func:`record_episode` drives one scenario step by step with any per-step controller
(``step(key, state, plan) -> (u, next plan, info)``: :class:`alpmbd.mpc.Controller` with a
fixed schedule, or :class:`alpmbd.adaptive.AdaptiveController` with a scheduler policy) and
keeps what a picture needs; :func:`animate` draws it: the road with its lanes, every other
vehicle where it truly is, the ego and its planned trajectory (the plan after the step,
rolled out from the new state), and bars of the step's ``T`` and ``sigma_max``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd.tasks.traffic import vehicles as vehicles_lib
from alpmbd.tasks.traffic.task import TrafficTask
from alpmbd.tasks.vehicle import dynamics


def record_episode(
    task: TrafficTask, step: Callable[[Any, Any, Any], tuple], plan: Any, key: Any, state: Any = None
) -> dict[str, np.ndarray]:
    """Drive ``state`` (default ``task.reset()``) to its end with ``step``; the frames of :func:`animate`.

    Returns host arrays over the steps ``S``: ``pose (S+1, 4)``, ``plan_xy (S, H, 2)``,
    ``others (S+1, 5, K)`` (true rows: centre, half extents, yaw), ``T (S,)``, ``sigma_max (S,)``,
    ``reward (S,)``, ``collision (S,)``, and the scalars ``lanes``, ``lane_width``.
    """
    state = task.reset() if state is None else state
    car = task.params.vehicle
    out: dict[str, list] = {"pose": [np.asarray(state.pose)], "plan_xy": [], "T": [], "sigma_max": [], "reward": []}
    out["collision"], out["others"] = [], []
    scenario = state.scenario
    t = 0
    while not bool(state.done):
        out["others"].append(np.asarray(vehicles_lib.true_rows(scenario.vehicles, scenario.mask, t * car.dt)))
        u, plan, info = step(jax.random.fold_in(key, t), state, plan)
        state, metrics = task.step(state, u)
        x, y, *_ = dynamics.rollout_arrays(car, state.pose, jnp.asarray(plan)[None])
        out["plan_xy"].append(np.stack([np.asarray(x[0]), np.asarray(y[0])], axis=-1))
        out["pose"].append(np.asarray(state.pose))
        out["T"].append(int(info.T))
        out["sigma_max"].append(float(info.sigma_max))
        out["reward"].append(float(metrics.reward))
        out["collision"].append(bool(metrics.collision | metrics.offroad))
        t += 1
    out["others"].append(np.asarray(vehicles_lib.true_rows(scenario.vehicles, scenario.mask, t * car.dt)))
    frames = {k: np.asarray(v) for k, v in out.items()}
    frames["lanes"], frames["lane_width"] = int(scenario.lanes), float(scenario.lane_width)
    frames["ego_size"] = np.asarray([car.length, car.width])
    return frames


def _rect(ax, cx: float, cy: float, hl: float, hw: float, yaw: float, **style):
    from matplotlib.patches import Polygon

    c, s = np.cos(yaw), np.sin(yaw)
    corners = np.asarray([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    xy = corners @ np.asarray([[c, s], [-s, c]]) + [cx, cy]
    return ax.add_patch(Polygon(xy, closed=True, **style))


def animate(frames: dict[str, np.ndarray], path: str | Path, T_max: int = 25, sigma_max: float = 2.0,
            every: int = 2, window: tuple[float, float] = (-6.0, 14.0)) -> Path:  # fmt: skip
    """Write the GIF of :func:`record_episode`'s ``frames`` to ``path`` (every ``every``-th step, 10 fps / every).

    The view follows the ego (``window``: metres behind and ahead of it); ``T_max`` and
    ``sigma_max`` set the bars' scales.
    """
    import tempfile

    from matplotlib.animation import FuncAnimation, PillowWriter

    from alpmbd import io, plotting

    plt = plotting.pyplot()
    path = Path(path)
    lanes, lw = frames["lanes"], frames["lane_width"]
    hl, hw = frames["ego_size"] / 2
    steps = range(0, len(frames["T"]), every)
    fig, (road, bars) = plt.subplots(2, 1, figsize=(8, 3.6), gridspec_kw={"height_ratios": [2.2, 1]})

    def draw(k: int):
        road.clear()
        bars.clear()
        x0 = frames["pose"][k][0]
        road.set_xlim(x0 + window[0], x0 + window[1])
        road.set_ylim(-0.5 * lw - 0.2, (lanes - 0.5) * lw + 0.2)
        road.set_aspect("equal")
        for i in range(lanes + 1):
            road.axhline(
                (i - 0.5) * lw, color="k", lw=1.0 if i in (0, lanes) else 0.6, ls="-" if i in (0, lanes) else "--"
            )
        others = frames["others"][k]
        for j in range(others.shape[1]):
            if others[2, j] > 0:
                _rect(road, *others[:, j], color="tab:gray")
        pose = frames["pose"][k + 1]
        hit = frames["collision"][k]
        _rect(road, pose[0], pose[1], hl, hw, pose[2], color="tab:red" if hit else "tab:blue")
        road.plot(*frames["plan_xy"][k].T, color="tab:blue", lw=1.0, alpha=0.7)
        road.set_title(f"t = {0.1 * (k + 1):.1f} s, reward {np.sum(frames['reward'][: k + 1]):.1f}", fontsize=9)
        road.set_yticks([])
        shown = np.arange(k + 1)
        bars.bar(shown, frames["T"][: k + 1] / T_max, color="tab:purple", width=1.0, label=f"T / {T_max}")
        bars.plot(
            shown, frames["sigma_max"][: k + 1] / sigma_max, color="tab:orange", label=f"sigma_max / {sigma_max:g}"
        )
        bars.set_xlim(0, len(frames["T"]))
        bars.set_ylim(0, 1.05)
        bars.set_xlabel("step")
        bars.legend(loc="upper right", fontsize=7)
        return []

    animation = FuncAnimation(fig, draw, frames=list(steps), blit=False)
    with tempfile.TemporaryDirectory() as tmp:  # rendered aside, then written atomically
        scratch = Path(tmp) / "animation.gif"
        animation.save(scratch, writer=PillowWriter(fps=max(1, 10 // every)))
        io.write_bytes(path, scratch.read_bytes())
    plt.close(fig)
    return path

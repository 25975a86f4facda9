"""Drive the vehicle with an adaptive scheduler on the per-step path, recording its choices.

Shared by ``table2`` (the ALP-MBD row) and the generalization study. The loop is
:func:`alpmbd.experiments.common.drive`; per step it records
the pose, the task reward, the chosen ``T`` and ``sigma_max`` (and AVP's betas), how many
action components were clipped, the distance to the nearest obstacle, the curvature of
the reference piece the vehicle is on, and the latency of the whole step (policy forward
pass + solve, after compile).
"""

from __future__ import annotations

import jax
import numpy as np

from alpmbd.adaptive.controller import AdaptiveController
from alpmbd.experiments import common, vehicle_tracking
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import tracks as tracks_lib


def obstacle_distance(task: vehicle.VehicleTask, pose: np.ndarray) -> float:
    """Distance (m) from the vehicle's centre to the nearest obstacle's boundary (0 inside); inf if none."""
    best = float("inf")
    for o in task.track.obstacles:
        c, s = np.cos(o.yaw), np.sin(o.yaw)
        dx, dy = pose[0] - o.cx, pose[1] - o.cy
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ex, ey = max(abs(lx) - o.half_length, 0.0), max(abs(ly) - o.half_width, 0.0)
        best = min(best, float(np.hypot(ex, ey)))
    return best


def drive_adaptive(task: vehicle.VehicleTask, controller: AdaptiveController, key: jax.Array, progress=None) -> dict:
    """One episode; returns per-step arrays (``poses`` has one more row than the steps)."""
    kappa = np.asarray(task.track.pieces().kappa)

    def record(before, after, metrics, info) -> dict:
        return vehicle_tracking.vehicle_record(before, after, metrics, info) | {
            "T": int(info.T),
            "sigma_max": float(info.sigma_max),
            "params": np.asarray(info.params).tolist(),
            "num_clipped": int(info.num_clipped),
            "obstacle_distance": obstacle_distance(task, np.asarray(before.pose)),
            "curvature": float(kappa[int(before.piece)]),
        }

    arrays, final = common.drive(task, controller, key, task.max_steps, record, progress=progress)
    return vehicle_tracking.finish_episode(task, arrays, final)


def plot_choices(track: tracks_lib.Track, episode: dict, path, title: str) -> None:
    """Two panels: the driven trajectory coloured by the chosen ``T`` and by ``sigma_max``; ``title`` above both."""
    import textwrap

    plt = common.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), layout="constrained")
    xy = episode["poses"][1:, :2]
    for ax, key, label, cmap in (
        (axes[0], "T", "T (noise levels)", "viridis"),
        (axes[1], "sigma_max", "sigma_max", "plasma"),
    ):
        vehicle_tracking.draw_track(ax, track)
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=episode[key], cmap=cmap, s=10, zorder=3)
        fig.colorbar(sc, ax=ax, label=label, shrink=0.8)
        ax.set_title(f"coloured by {label}", fontsize=9)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(textwrap.fill(title, 110), fontsize=10)
    common.save_figure(fig, path)

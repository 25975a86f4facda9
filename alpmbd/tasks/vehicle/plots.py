"""Pictures of tracks: the road band, the reference path, the obstacles, start and goal.

``docs/img/generated_tracks.png`` is made by::

    .venv/bin/python -c "from alpmbd.tasks.vehicle import plots, seed_sets; \\
        plots.plot_tracks([seed_sets.track_from_seed(s) for s in range(12)], 'docs/img/generated_tracks.png')"
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from alpmbd import validation
from alpmbd.tasks.vehicle import generator, tracks


def _obstacle_corners(o: tracks.Obstacle) -> np.ndarray:
    """``(4, 2)`` corners of an obstacle, counter-clockwise."""
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    local = np.asarray([(1, 1), (-1, 1), (-1, -1), (1, -1)]) * (o.half_length, o.half_width)
    return np.stack([o.cx + local[:, 0] * c - local[:, 1] * s, o.cy + local[:, 0] * s + local[:, 1] * c], axis=-1)


def plot_tracks(
    track_list: Sequence[tracks.Track],
    path: str | Path,
    road_half_width: float = generator.TrackGenConfig.road_half_width,
    columns: int = 4,
    dpi: int = 72,
) -> Path:
    """A grid of track maps (one per track, equal axes in metres) written to ``path`` (e.g. ``.png``).

    Each map shows the road band ``|d| <= road_half_width`` (grey), the reference path
    (dashed), the obstacles (red), the start (green triangle) and the goal (black cross).
    """
    from alpmbd import plotting

    if not track_list:
        raise validation.InputError("plot_tracks needs at least one track, got an empty list.")
    validation.check_int_at_least("columns", columns, 1)
    plt = plotting.pyplot()
    rows = math.ceil(len(track_list) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 3.0 * rows), squeeze=False)
    for ax, track in zip(axes.flat, track_list, strict=False):
        poses = generator.sample_poses(track, 0.25)
        x, y, th = poses[:, 1], poses[:, 2], poses[:, 3]
        nx, ny = -np.sin(th), np.cos(th)
        left = np.stack([x + road_half_width * nx, y + road_half_width * ny], axis=-1)
        right = np.stack([x - road_half_width * nx, y - road_half_width * ny], axis=-1)
        ax.fill(*np.concatenate([left, right[::-1]]).T, color="0.88", lw=0)
        ax.plot(x, y, "--", color="0.3", lw=0.8)
        for o in track.obstacles:
            ax.fill(*_obstacle_corners(o).T, color="tab:red", lw=0)
        ax.plot(x[0], y[0], marker=(3, 0, math.degrees(th[0]) - 90), color="tab:green", ms=9)
        ax.plot(x[-1], y[-1], "kx", ms=7)
        count = len(track.obstacles)
        ax.set_title(f"{track.name}: {track.length:.0f} m, {count} obstacle{'' if count == 1 else 's'}", fontsize=9)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(track_list) :]:
        ax.axis("off")
    fig.tight_layout()
    return plotting.save_figure(fig, path, dpi=dpi)

"""The vehicle's footprint against obstacle rectangles: a separating-axis test.

A collision is the vehicle's rectangular footprint (``length x width`` metres, centred on
the pose, aligned with its heading) overlapping an obstacle rectangle. Obstacles are rows
``[cx, cy, half_length, half_width, yaw]`` (m, m, m, m, rad), as in
:attr:`~alpmbd.tasks.vehicle.track_files.TrackData.obstacles`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

Array = jax.Array


def obb_overlap(cx, cy, c1, s1, hl, hw, obstacle: Array, xp=jnp) -> Array:
    """Separating-axis test: vehicle rectangles (centre, cos/sin of yaw, half extents;
    broadcast arrays) against one obstacle ``(5,)`` ``[cx, cy, half_length, half_width, yaw]``.

    ``xp`` is the array module (``jax.numpy``, or ``numpy`` for host-side checks); returns
    bool of the broadcast shape, True where the rectangles overlap.
    """
    ox, oy, ohl, ohw, oyaw = (obstacle[i] for i in range(5))
    dx, dy = ox - cx, oy - cy
    c2, s2 = xp.cos(oyaw), xp.sin(oyaw)
    # relative rotation of the obstacle in the vehicle frame
    cr, sr = c1 * c2 + s1 * s2, s1 * c2 - c1 * s2
    acr, asr = xp.abs(cr), xp.abs(sr)
    # offset in each box's frame
    dv_x, dv_y = dx * c1 + dy * s1, -dx * s1 + dy * c1
    do_x, do_y = dx * c2 + dy * s2, -dx * s2 + dy * c2
    sep = (
        (xp.abs(dv_x) > hl + ohl * acr + ohw * asr)
        | (xp.abs(dv_y) > hw + ohl * asr + ohw * acr)
        | (xp.abs(do_x) > ohl + hl * acr + hw * asr)
        | (xp.abs(do_y) > ohw + hl * asr + hw * acr)
    )
    return ~sep


def footprint_hits(x, y, c, sn, length: float, width: float, obstacles: Array) -> Array:
    """The footprint at poses ``x, y`` with heading cos/sin ``c, sn`` (arrays of one shape) overlaps a row of
    ``obstacles`` ``(M, 5)``: bool of that shape.

    ``length`` and ``width`` are the footprint's full extents (m). Padding obstacles (zero
    size, far away) never overlap, so no mask is needed.
    """
    hit = jnp.zeros(jnp.shape(x), bool)
    for i in range(obstacles.shape[0]):
        hit = hit | obb_overlap(x, y, c, sn, length / 2, width / 2, obstacles[i])
    return hit

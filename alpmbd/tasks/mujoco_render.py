"""Offscreen MuJoCo renders of a trajectory, written as an animated GIF (views offline: no script, no network).

A trajectory is a sequence of MuJoCo positions ``qpos`` ``(frames, nq)`` of one ``MjModel``;
each frame is posed with ``mj_forward`` (velocities zero) and drawn by MuJoCo's own OpenGL
renderer into an offscreen buffer (no shadows or reflections unless asked: they take about
five times as long on a software renderer), then the frames are written as one looping
GIF with Pillow (one shared palette of :data:`GIF_COLOURS` colours, no dithering).

The OpenGL backend (:func:`gl_backend`): ``MUJOCO_GL`` when the user set it (``egl``,
``osmesa`` or ``glfw``; ``disable``/``off``/``0`` turns renders off), else the first of
:data:`GL_BACKENDS` (EGL, then OSMesa) that renders a tiny model in a subprocess. MuJoCo
picks its own GL context from ``MUJOCO_GL`` once, when ``mujoco`` is imported, so the
probe runs in a fresh process and the renders here create the chosen backend's context
themselves (``mujoco.egl.GLContext``, ...), whatever the imported ``mujoco`` picked. With
no backend, :func:`render_gif` writes nothing and returns None; :data:`NO_GL_SENTENCE` says
why in one sentence.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from alpmbd import io, validation

GL_BACKENDS = ("egl", "osmesa")
"""Offscreen OpenGL backends tried in this order when ``MUJOCO_GL`` is not set."""
GL_CONTEXTS = {"egl": "mujoco.egl", "osmesa": "mujoco.osmesa", "glfw": "mujoco.glfw"}
"""The module whose ``GLContext`` each backend uses."""
_GL_ALIASES = {"enable": "glfw", "enabled": "glfw", "on": "glfw", "true": "glfw", "1": "glfw", "glx": "glfw"}
_GL_OFF = ("disable", "disabled", "off", "false", "0")
NO_GL_SENTENCE = (
    "GIF renders skipped: no offscreen OpenGL (EGL or OSMesa) found; set MUJOCO_GL or install libegl1/libosmesa6."
)
"""What a sweep says (once) when no GL backend renders."""
WIDTH, HEIGHT = 240, 180
"""Default frame size in pixels (small: a 51-frame GIF is a few hundred kB)."""
GIF_COLOURS = 128
"""Colours of the GIF's one palette, shared by every frame."""
MIN_FRAME_MS = 20
"""Shortest frame duration written (GIF counts in 10 ms; browsers slow down shorter delays)."""
PROBE_TIMEOUT_S = 60.0
"""Seconds a backend's probe subprocess may take before the backend counts as unavailable."""

_PROBE = """
import importlib, sys
import mujoco
import numpy as np
ctx = importlib.import_module(sys.argv[1]).GLContext(16, 16)
ctx.make_current()
model = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><light pos="0 0 1"/><geom type="sphere" size="0.5" rgba="1 0 0 1"/></worldbody></mujoco>')
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
scene, cam = mujoco.MjvScene(model, maxgeom=10), mujoco.MjvCamera()
mujoco.mjv_defaultFreeCamera(model, cam)
con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
rect = mujoco.MjrRect(0, 0, 16, 16)
mujoco.mjv_updateScene(model, data, mujoco.MjvOption(), None, cam, mujoco.mjtCatBit.mjCAT_ALL, scene)
mujoco.mjr_render(rect, scene, con)
rgb = np.zeros((16, 16, 3), np.uint8)
mujoco.mjr_readPixels(rgb, None, rect, con)
con.free()
ctx.free()
sys.exit(0 if rgb.any() else 1)
"""


@dataclasses.dataclass(frozen=True)
class Camera:
    """A MuJoCo free camera (angles in degrees, lengths in metres).

    Attributes:
      track_body: body the camera follows (its look-at point moves with it, its angles stay),
        e.g. ``1``, a walker's torso; None: a fixed view of ``lookat``.
      distance: from the look-at point (None: ``2 x`` the model's extent, ``model.stat.extent``).
      azimuth: about the world z axis; 90 looks along +y, so +x points right.
      elevation: below 0 looks down; -90 straight down.
      lookat: the fixed view's point ``(x, y, z)`` (None: the model's centre, ``model.stat.center``).
    """

    track_body: int | None = 1
    distance: float | None = None
    azimuth: float = 90.0
    elevation: float = -20.0
    lookat: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.track_body is not None:
            validation.check_int_at_least("camera track body", self.track_body, 0)
        if self.distance is not None:
            validation.check_positive("camera distance", self.distance)
        if self.lookat is not None and len(self.lookat) != 3:
            raise validation.InputError(f"camera lookat must be a point (x, y, z), got {self.lookat!r}.")

    def mjv_camera(self, model: Any) -> Any:
        """The ``mujoco.MjvCamera`` of this camera on ``model`` (a ``mujoco.MjModel``)."""
        import mujoco

        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, cam)
        if self.track_body is not None:
            if self.track_body >= model.nbody:
                raise validation.InputError(
                    f"camera track body must be below the model's {model.nbody} bodies, got {self.track_body}."
                )
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = int(self.track_body)
        else:
            cam.type = mujoco.mjtCamera.mjCAMERA_FREE
            cam.lookat[:] = model.stat.center if self.lookat is None else self.lookat
        cam.distance = 2.0 * float(model.stat.extent) if self.distance is None else float(self.distance)
        cam.azimuth, cam.elevation = float(self.azimuth), float(self.elevation)
        return cam


def _requested_backend() -> str | None:
    """The backend ``MUJOCO_GL`` names (``""``: not set; None: renders turned off or an unknown value)."""
    value = os.environ.get("MUJOCO_GL", "").strip().lower()
    if value in _GL_OFF:
        return None
    value = _GL_ALIASES.get(value, value)
    return value if value in GL_CONTEXTS or value == "" else None


def probe(backend: str, timeout_s: float = PROBE_TIMEOUT_S) -> bool:
    """Whether ``backend`` (a key of :data:`GL_CONTEXTS`) renders a tiny model, tried in a subprocess.

    The subprocess runs with ``MUJOCO_GL`` (and, for EGL and OSMesa, ``PYOPENGL_PLATFORM``
    unless the user set it) naming ``backend``, so a missing library or a crashing driver
    costs the probe, not this process.
    """
    if backend not in GL_CONTEXTS:
        return False
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend != "glfw":
        env.setdefault("PYOPENGL_PLATFORM", backend)
    try:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE, GL_CONTEXTS[backend]],
            env=env,
            capture_output=True,
            timeout=timeout_s,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0


@functools.cache
def gl_backend() -> str | None:
    """The OpenGL backend renders use here: ``"egl"``, ``"osmesa"``, ``"glfw"``, or None when none renders.

    ``MUJOCO_GL`` when set (only that backend is probed; ``disable``, ``off``, ``0`` or an
    unknown value: None), else the first of :data:`GL_BACKENDS` that :func:`probe` accepts.
    Probed once per process (cached; ``gl_backend.cache_clear()`` probes again).
    """
    requested = _requested_backend()
    if requested is None:
        return None
    for backend in (requested,) if requested else GL_BACKENDS:
        if probe(backend):
            return backend
    return None


def _check_inputs(model: Any, qpos: np.ndarray, width: int, height: int) -> np.ndarray:
    qpos = np.asarray(qpos, np.float64)
    if qpos.ndim != 2 or qpos.shape[0] < 1 or qpos.shape[1] != model.nq:
        raise validation.InputError(
            f"qpos must have shape (frames >= 1, {model.nq}) for this model, got {tuple(qpos.shape)}."
        )
    buffer = model.vis.global_
    for name, value, most in (("width", width, buffer.offwidth), ("height", height, buffer.offheight)):
        validation.check_int_at_least(name, value, 1)
        if value > most:
            raise validation.InputError(
                f"{name} must be at most the model's offscreen buffer ({most} pixels), got {value}."
            )
    return qpos


def render_frames(
    model: Any,
    qpos: np.ndarray,
    width: int = WIDTH,
    height: int = HEIGHT,
    camera: Camera | None = None,
    backend: str | None = None,
    shadows: bool = False,
) -> np.ndarray | None:
    """RGB frames ``(frames, height, width, 3)`` uint8 of the positions ``qpos`` ``(frames, nq)``; None without GL.

    Args:
      model: the ``mujoco.MjModel`` the positions belong to.
      qpos: one row of generalized positions per frame (metres, radians, unit quaternions).
      width, height: frame size in pixels (at most the model's offscreen buffer, 640 x 480 by default).
      camera: the view (default: :class:`Camera`, tracking body 1).
      backend: a key of :data:`GL_CONTEXTS` (default: :func:`gl_backend`).
      shadows: draw shadows and reflections (about five times the render time on a
        software renderer such as Mesa's, for the same motion).

    Raises:
      InputError: for a ``qpos`` of another shape or a size beyond the offscreen buffer.
    """
    import mujoco

    qpos = _check_inputs(model, qpos, width, height)
    backend = gl_backend() if backend is None else backend
    if backend is None:
        return None
    cam = (Camera() if camera is None else camera).mjv_camera(model)
    context = importlib.import_module(GL_CONTEXTS[backend]).GLContext(width, height)
    context.make_current()
    con = None
    try:
        con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
        scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * model.ngeom))
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = shadows
        option, rect, data = mujoco.MjvOption(), mujoco.MjrRect(0, 0, width, height), mujoco.MjData(model)
        frames = np.empty((qpos.shape[0], height, width, 3), np.uint8)
        for i, q in enumerate(qpos):
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            mujoco.mjv_updateScene(model, data, option, None, cam, mujoco.mjtCatBit.mjCAT_ALL, scene)
            mujoco.mjr_render(rect, scene, con)
            mujoco.mjr_readPixels(frames[i], None, rect, con)
    finally:
        if con is not None:
            con.free()
        context.free()
    return frames[:, ::-1].copy()  # OpenGL's rows run bottom-up


def write_gif(frames: np.ndarray, path: str | Path, fps: float) -> Path:
    """Write RGB ``frames`` ``(frames, height, width, 3)`` uint8 as a looping GIF at ``fps`` frames per second.

    One palette of :data:`GIF_COLOURS` colours from a sample of the frames, no dithering;
    frames last ``1000 / fps`` ms rounded to 10 ms, at least :data:`MIN_FRAME_MS`. Pillow
    merges a frame identical to the one before into it (its duration is kept). Written atomically.
    """
    from PIL import Image

    validation.check_positive("fps", fps)
    frames = np.asarray(frames, np.uint8)
    if frames.ndim != 4 or frames.shape[0] < 1 or frames.shape[3] != 3:
        raise validation.InputError(f"frames must have shape (frames, height, width, 3), got {frames.shape}.")
    sample = np.concatenate(frames[:: max(1, len(frames) // 8)], axis=0)  # every frame's colours, roughly
    palette = Image.fromarray(sample).quantize(GIF_COLOURS, method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    duration = max(MIN_FRAME_MS, 10 * round(100.0 / float(fps)))

    def write(f) -> None:
        images[0].save(f, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0)

    path = Path(path)
    io.atomic_write(path, write)
    return path


def render_gif(
    model: Any,
    qpos: np.ndarray,
    path: str | Path,
    fps: float = 25.0,
    width: int = WIDTH,
    height: int = HEIGHT,
    camera: Camera | None = None,
    shadows: bool = False,
) -> Path | None:
    """Draw ``qpos`` ``(frames, nq)`` of ``model`` offscreen into the GIF ``path``; None (nothing written) without GL.

    ``fps``: frames per second of simulated time (a trajectory of one frame per action
    of ``dt`` seconds plays in real time at ``1 / dt``). See :func:`render_frames` for the
    other arguments; the backend is :func:`gl_backend`'s.

    Raises:
      InputError: for a ``qpos`` of another shape, a size beyond the offscreen buffer or ``fps <= 0``.
    """
    validation.check_positive("fps", fps)
    frames = render_frames(model, qpos, width, height, camera, shadows=shadows)
    return None if frames is None else write_gif(frames, path, fps)

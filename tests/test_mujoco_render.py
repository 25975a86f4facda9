"""Offscreen MuJoCo renders (``alpmbd.tasks.mujoco_render``) and Table I's GIF renders.

A short hopper trajectory becomes a GIF with one frame per position (read back with
Pillow: count, size, durations, frames that move and are not blank); the OpenGL backend
follows ``MUJOCO_GL`` or tries EGL, then OSMesa; without one nothing is written, the sweep
says so in one sentence and completes, and a failing render never stops it; the render
format is no part of a cell's key. The GIF tests skip (with the reason) on a machine
without an offscreen OpenGL backend; the others run everywhere.
"""

import argparse
import json
import os
import types

import numpy as np
import pytest
from PIL import Image

from alpmbd import InputError
from alpmbd.experiments import table1
from alpmbd.experiments.table1 import figures
from alpmbd.tasks import brax_tasks, mujoco_render


@pytest.fixture(scope="module")
def runner():
    return table1.Runner(brax_tasks.sample_mesh(1), optimize=False)


@pytest.fixture(scope="module")
def hopper():
    return brax_tasks.make_task("hopper", "mujoco", threads=1)


@pytest.fixture
def fresh_probe():
    """An empty :func:`mujoco_render.gl_backend` cache, emptied again after the test."""
    mujoco_render.gl_backend.cache_clear()
    yield
    mujoco_render.gl_backend.cache_clear()


def _needs_gl() -> str:
    backend = mujoco_render.gl_backend()
    if backend is None:
        pytest.skip("no offscreen OpenGL backend (EGL or OSMesa) renders on this machine")
    return backend


def _qpos(task, steps: int) -> np.ndarray:
    """Positions ``(steps + 1, nq)``: the reset state of seed 0, then ``steps`` random actions."""
    s0 = task.reset(brax_tasks.problem_keys(0)[0])
    q0, qd0 = np.asarray(s0.q), np.asarray(s0.qd)
    U = np.random.default_rng(3).uniform(-1, 1, (1, steps, task.nu))
    traj = task.engine.rollout(q0, qd0, U, keep_states=True)
    return np.concatenate([q0[None], traj.qpos[0]])


def _gif_frames(path) -> tuple[list[np.ndarray], list[int], tuple[int, int]]:
    """``(RGB frames, durations in ms, (width, height))`` of the GIF at ``path``."""
    with Image.open(path) as im:
        assert im.format == "GIF" and im.info.get("loop") == 0
        frames, durations = [], []
        for i in range(im.n_frames):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB")))
            durations.append(im.info["duration"])
        return frames, durations, im.size


def _config(task: str = "hopper", **kwargs) -> table1.Table1Config:
    fields = {"seeds": 1, "devices": 1, "backend": "mujoco", "num_samples": 8, "T": 3, "horizon": 5} | kwargs
    return table1.Table1Config(tasks=(task,), methods=("lp",), **fields)


def test_a_short_hopper_trajectory_becomes_a_gif_of_one_frame_per_position(hopper, tmp_path):
    _needs_gl()
    qpos = _qpos(hopper, 6)
    path = tmp_path / "hopper.gif"
    camera = mujoco_render.Camera(distance=2.0, elevation=-10.0)
    assert mujoco_render.render_gif(hopper.engine.model, qpos, path, 25.0, 64, 48, camera=camera) == path
    frames, durations, size = _gif_frames(path)
    assert size == (64, 48) and len(frames) == 7 and durations == [40] * 7  # 25 fps: 40 ms a frame
    assert all(f.shape == (48, 64, 3) for f in frames)
    assert all(len(np.unique(f.reshape(-1, 3), axis=0)) > 8 for f in frames)  # not blank: floor, sky, body
    assert not np.array_equal(frames[0], frames[-1])  # the hopper moves
    assert not list(tmp_path.glob(".*tmp*"))  # written atomically: no temporary file left


def test_brax_backends_render_their_q_with_the_model_brax_built_them_from(tmp_path):
    """On a Brax backend the GIF's model is ``sys.mj_model`` (Brax's ``q`` are its ``qpos``)."""
    task = brax_tasks.make_task("hopper", "positional")
    model = figures.render_model(task)
    assert model.nq == task.env.sys.q_size()
    np.testing.assert_allclose(np.asarray(task.env.sys.init_q), model.qpos0, atol=1e-6)
    q0, qs = np.asarray(model.qpos0), np.asarray(model.qpos0) + np.linspace(0, 0.3, 4)[:, None]
    state0 = types.SimpleNamespace(pipeline_state=types.SimpleNamespace(q=q0))
    qpos = figures.trajectory_qpos(task, state0, types.SimpleNamespace(q=qs))
    assert qpos.shape == (5, model.nq) and qpos.dtype == np.float64
    np.testing.assert_array_equal(qpos[0], q0)
    if mujoco_render.gl_backend() is not None:
        assert mujoco_render.render_gif(model, qpos, tmp_path / "b.gif", 25.0, 32, 24).is_file()


@pytest.mark.parametrize(
    "mujoco_gl, works, probed, expected",
    [
        (None, {"egl"}, ["egl"], "egl"),
        (None, {"osmesa"}, ["egl", "osmesa"], "osmesa"),
        (None, set(), ["egl", "osmesa"], None),
        ("osmesa", {"egl", "osmesa"}, ["osmesa"], "osmesa"),  # the user's choice: only it is tried
        ("EGL", set(), ["egl"], None),
        ("off", {"egl"}, [], None),  # renders turned off
        ("vulkan", {"egl"}, [], None),  # not a MuJoCo GL backend
    ],
)
def test_the_backend_follows_mujoco_gl_else_tries_egl_then_osmesa(
    monkeypatch, fresh_probe, mujoco_gl, works, probed, expected
):
    calls = []
    monkeypatch.setattr(mujoco_render, "probe", lambda backend: calls.append(backend) or backend in works)
    if mujoco_gl is None:
        monkeypatch.delenv("MUJOCO_GL", raising=False)
    else:
        monkeypatch.setenv("MUJOCO_GL", mujoco_gl)
    assert mujoco_render.gl_backend() == expected
    assert mujoco_render.gl_backend() == expected and calls == probed  # probed once, then cached


def test_without_gl_nothing_is_written_and_the_sweep_says_so_in_one_sentence(hopper, monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(mujoco_render, "gl_backend", lambda: None)
    sentence = mujoco_render.NO_GL_SENTENCE
    assert len(sentence.splitlines()) == 1 and sentence.endswith(".") and ". " not in sentence
    path = tmp_path / "none.gif"
    assert mujoco_render.render_gif(hopper.engine.model, _qpos(hopper, 2), path) is None
    assert not path.exists()

    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))  # the CLI sets it for its devices
    parser = argparse.ArgumentParser(prog="alpmbd")
    table1.add_subcommand(parser.add_subparsers(dest="command", required=True))
    out = tmp_path / "t1"
    argv = ["table1", "--backend", "mujoco", "--threads", "1", "--tasks", "hopper", "--methods", "lp", "--seeds"]
    argv += ["1", "--samples", "8", "--T", "3", "--horizon", "5", "--quiet", "--out", str(out)]
    args = parser.parse_args(argv)
    assert args.render == "gif"  # the CLI's default
    assert args.func(args) == 0
    assert capsys.readouterr().out.count(sentence) == 1
    payload = json.loads((out / "table1.json").read_text())
    assert payload["render"] == {"format": "gif", "gl_backend": None, "notes": [sentence]}
    assert payload["files"]["renders"] == [] and not (out / "render").exists()
    assert (out / "convergence.png").is_file() and table1.cell_path(out, "hopper", "lp", 0).is_file()


def test_a_failing_render_is_skipped_in_one_sentence_and_the_sweep_completes(runner, monkeypatch, tmp_path):
    def broken(*args, **kwargs):
        raise RuntimeError("the GL context was lost\nsecond line")

    monkeypatch.setattr(mujoco_render, "gl_backend", lambda: "egl")
    monkeypatch.setattr(mujoco_render, "render_gif", broken)
    payload = table1.run(_config(render_format="gif"), tmp_path, progress=False, runner=runner)
    assert payload["cells_run"] == 1 and payload["files"]["renders"] == []
    assert payload["render"] == {
        "format": "gif",
        "gl_backend": "egl",
        "notes": ["render of hopper/lp skipped: the GL context was lost."],
    }
    assert (tmp_path / "table1.json").is_file()


def test_a_sweep_writes_a_gif_per_cell_and_the_format_is_no_part_of_a_cell_key(runner, tmp_path):
    backend = _needs_gl()
    gif = _config(render_format="gif")
    payload = table1.run(gif, tmp_path, progress=False, runner=runner)
    path = tmp_path / "render" / "hopper-lp.gif"
    assert payload["files"]["renders"] == [str(path)]
    assert payload["render"] == {"format": "gif", "gl_backend": backend, "notes": []}
    frames, durations, size = _gif_frames(path)
    assert size == (mujoco_render.WIDTH, mujoco_render.HEIGHT)
    # H + 1 = 6 positions at 25 fps; Pillow merges a frame identical to the one before, keeping its time
    assert 2 <= len(frames) <= 6 and sum(durations) == 6 * 40
    assert json.loads((tmp_path / "config.json").read_text())["config"]["render_format"] == "gif"
    task = runner.task("hopper", "mujoco")
    html = _config(render_format="html", render=False)
    assert table1.cell_key(gif, task, "lp", 0) == table1.cell_key(html, task, "lp", 0)
    again = table1.run(html, tmp_path, progress=False, runner=runner)  # same sweep: the cell is reused
    assert (again["cells_run"], again["cells_reused"]) == (0, 1) and "render" not in again


def test_bad_render_input_is_one_sentence(hopper, tmp_path):
    model, path = hopper.engine.model, tmp_path / "x.gif"
    cases = [
        (lambda: table1.Table1Config(render_format="mp4"), "render format must be one of gif, html, both; got 'mp4'."),
        (lambda: mujoco_render.render_gif(model, np.zeros((3, 2)), path), r"qpos must have shape \(frames >= 1, "),
        (lambda: mujoco_render.render_gif(model, model.qpos0[None], path, width=4096), "width must be at most"),
        (lambda: mujoco_render.render_gif(model, model.qpos0[None], path, fps=0), "fps must be"),
        (lambda: mujoco_render.Camera(distance=-1.0), "camera distance must be"),
    ]
    for make, message in cases:
        with pytest.raises(InputError, match=message) as err:
            make()
        assert len(str(err.value).splitlines()) == 1 and str(err.value).endswith(".")
    assert not path.exists()


def test_every_task_has_a_view_and_reacher_shows_its_target():
    assert set(figures.RENDER_CAMERAS) == set(brax_tasks.TASK_SPECS)
    for name in ("ant", "hopper", "halfcheetah", "walker2d"):
        assert figures.RENDER_CAMERAS[name].track_body == 1  # the torso
    assert figures.RENDER_CAMERAS["reacher"].track_body is None and figures.RENDER_CAMERAS["pusher"].track_body is None
    reacher = brax_tasks.make_task("reacher", "mujoco", threads=1)
    model = reacher.engine.model
    shown = figures._gif_model("reacher", model)
    geom = [model.geom(i).name for i in range(model.ngeom)].index("target")
    assert tuple(shown.geom_rgba[geom]) == pytest.approx((0.9, 0.1, 0.1, 1.0))
    assert tuple(model.geom_rgba[geom]) != tuple(shown.geom_rgba[geom])  # the engine's model is left alone

"""Every Table I task's reward against a formula written here from the environments' definitions.

Three checks, all cheap enough for CI (no solve):

* **hand-built states, default backends** (ant, halfcheetah, pusher: Brax's own environments): the physics
  step is replaced by a hand-built next state, so ``env.step``'s reward is the formula's number, worked out
  by hand below, and nothing compiles but the reward;
* **one real step of every task on its default backend** (build, reset, step): the reward ``env.step``
  returns equals the formula evaluated on the states before and after the step;
* **the ``mujoco`` backend** (the ``forward``, ``pusher``, ``torso`` and ``reacher`` formulas of
  :mod:`alpmbd.tasks.physics.rewards`): rollouts of the task's engine equal the formula evaluated on body
  positions read from a plain ``MjData`` stepped here with ``mujoco.mj_step``.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd.tasks import brax_tasks
from alpmbd.tasks import mujoco_rollout as mjr


def _rotate(vec: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """``vec`` (3,) rotated by the unit quaternion ``quat`` (w, x, y, z): ``q v q*``."""
    w, u = quat[0], quat[1:]
    return vec + 2.0 * np.cross(u, np.cross(u, vec) + w * vec)


def _com(x, link: int, inertia_pos: np.ndarray) -> np.ndarray:
    """World position of link ``link``'s centre of mass from its frame (Brax ``x``) and the COM offset."""
    return np.asarray(x.pos[link]) + _rotate(np.asarray(inertia_pos[link]), np.asarray(x.rot[link]))


def _expected(name: str, env, before, after, action: np.ndarray) -> float:
    """The reward of ``action`` (in [-1, 1]) taking ``before`` to ``after`` (pipeline states), per task."""
    a = np.asarray(action, np.float64)
    if name == "ant":  # forward velocity + healthy (Brax's ant terminates when unhealthy, so always paid) - ctrl
        return (float(after.x.pos[0, 0]) - float(before.x.pos[0, 0])) / env.dt + 1.0 - 0.5 * np.sum(a**2)
    if name == "halfcheetah":
        return (float(after.x.pos[0, 0]) - float(before.x.pos[0, 0])) / env.dt - 0.1 * np.sum(a**2)
    if name in ("hopper", "walker2d"):  # the torso after the step
        x, z = float(after.x.pos[0, 0]), float(after.x.pos[0, 2])
        return x - 0.5 * min(abs(z - env.z0), 1.0)
    if name == "reacher":  # fingertip 0.11 m along body1's x axis, the target link's origin, after the step
        tip = np.asarray(after.x.pos[1]) + _rotate(np.array([0.11, 0.0, 0.0]), np.asarray(after.x.rot[1]))
        return -np.linalg.norm(tip - np.asarray(after.x.pos[2])) - np.sum(a**2)
    if name == "pusher":  # centres of mass before the step; the control scaled to the actuators' range
        names, inertia = env.sys.link_names, np.asarray(env.sys.link.inertia.transform.pos)
        obj, goal, tip = (_com(before.x, names.index(n), inertia) for n in ("object", "goal", "r_wrist_flex_link"))
        lo, hi = np.asarray(env.sys.actuator.ctrl_range).T
        c = (a + 1.0) * (hi - lo) * 0.5 + lo
        return -np.linalg.norm(obj - goal) - 0.1 * np.sum(c**2) - 0.5 * np.linalg.norm(obj - tip)
    raise AssertionError(name)


_JITTED: dict = {}


def _jit(env, method: str):
    """``jax.jit`` of ``env.<method>``, made once per environment (a new jit would compile again)."""
    key = (id(env), method)
    if key not in _JITTED:
        _JITTED[key] = (env, jax.jit(getattr(env, method)))  # the env is kept alive with its id
    return _JITTED[key][1]


def _pipeline(env, q: np.ndarray, qd: np.ndarray | None = None):
    qd = np.zeros(env.sys.qd_size()) if qd is None else qd
    return _jit(env, "pipeline_init")(jnp.asarray(q, jnp.float32), jnp.asarray(qd, jnp.float32))


def _step_into(env, state, after, action) -> float:
    """``env.step``'s reward with the physics replaced by ``after`` (a hand-built next pipeline state)."""
    env.pipeline_step = lambda pipeline_state, act: after  # instance attribute: this env only
    try:
        return float(jax.jit(env.step)(state, jnp.asarray(action, jnp.float32)).reward)
    finally:
        del env.pipeline_step


def test_ant_halfcheetah_and_pusher_rewards_on_hand_built_states():
    # ant: the torso 0.03 m further along x in one control period of 0.05 s, every action 0.2:
    # 0.03 / 0.05 + 1 - 0.5 * 8 * 0.04 = 0.6 + 1 - 0.16
    ant = brax_tasks.make_task("ant").env
    assert ant.backend == "positional"
    assert (ant.dt, ant._ctrl_cost_weight, ant._healthy_reward) == pytest.approx((0.05, 0.5, 1.0))
    q0 = np.asarray(ant.sys.init_q, np.float64)
    q1 = q0.copy()
    q1[0] += 0.03
    q1[7:] += 0.1  # the legs move too: only the torso's x counts
    state = _jit(ant, "reset")(jax.random.key(0)).replace(pipeline_state=_pipeline(ant, q0))
    assert _step_into(ant, state, _pipeline(ant, q1), np.full(8, 0.2)) == pytest.approx(1.44, abs=1e-5)
    # (it counts the torso's frame: the same move with the torso rotated gives the same reward)

    # halfcheetah: rootx +0.02 m in 0.05 s, every action 0.5: 0.02 / 0.05 - 0.1 * 6 * 0.25 = 0.4 - 0.15
    cheetah = brax_tasks.make_task("halfcheetah").env
    assert (cheetah.dt, cheetah._forward_reward_weight, cheetah._ctrl_cost_weight) == pytest.approx((0.05, 1.0, 0.1))
    q0 = np.asarray(cheetah.sys.init_q, np.float64)
    q1 = q0.copy()
    q1[0] += 0.02
    state = _jit(cheetah, "reset")(jax.random.key(0)).replace(pipeline_state=_pipeline(cheetah, q0))
    assert _step_into(cheetah, state, _pipeline(cheetah, q1), np.full(6, 0.5)) == pytest.approx(0.25, abs=1e-5)

    # pusher: the reward reads the state *before* the step (the next state is ignored); object and goal moved
    # by hand on their slide joints, the arm bent at two joints
    pusher = brax_tasks.make_task("pusher").env
    assert pusher.backend == "generalized"
    q = np.asarray(pusher.sys.init_q, np.float64).copy()
    q[[0, 3]] = [0.3, -0.5]
    q[-4:] = [0.1, -0.2, 0.05, 0.15]  # the slides obj_slidey, obj_slidex, goal_slidey, goal_slidex
    before, after = _pipeline(pusher, q), _pipeline(pusher, np.asarray(pusher.sys.init_q))
    action = np.linspace(-0.9, 0.9, 7)
    state = _jit(pusher, "reset")(jax.random.key(0)).replace(pipeline_state=before)
    expected = _expected("pusher", pusher, before, after, action)
    assert _step_into(pusher, state, after, action) == pytest.approx(expected, abs=1e-5)
    # the object's and the goal's centres moved with their slides: the numbers are not the reset's
    names, inertia = pusher.sys.link_names, np.asarray(pusher.sys.link.inertia.transform.pos)
    home = _pipeline(pusher, np.asarray(pusher.sys.init_q))
    moved = _com(before.x, names.index("object"), inertia) - _com(home.x, names.index("object"), inertia)
    np.testing.assert_allclose(moved, [-0.2, 0.1, 0.0], atol=1e-6)  # (x, y, z): obj_slidex, obj_slidey
    assert 1.0 < -expected < 20.0  # distances of tenths of a metre, controls of up to 2 (range [-2, 2])


@pytest.mark.parametrize("name", brax_tasks.TABLE_TASKS[:6])
def test_every_task_is_built_reset_and_stepped_on_its_default_backend_with_its_reward(name):
    task = brax_tasks.make_task(name)
    assert task.backend == brax_tasks.TASK_SPECS[name].backend
    env = task.env
    state = jax.jit(env.reset)(jax.random.key(3))
    action = np.asarray(jax.random.uniform(jax.random.key(4), (task.nu,), minval=-1, maxval=1))
    nxt = jax.jit(env.step)(state, jnp.asarray(action))
    before, after = state.pipeline_state, nxt.pipeline_state
    assert np.all(np.isfinite(np.asarray(after.q))) and np.isfinite(float(nxt.reward))
    assert np.max(np.abs(np.asarray(after.q) - np.asarray(before.q))) > 1e-4  # the step moved the system
    assert float(nxt.reward) == pytest.approx(_expected(name, env, before, after, action), abs=2e-5)


# --- the mujoco backend, against a plain MjData stepped here --------------------------------------------------

FORWARD = {"ant": (1.0, 1.0, 0.5), "halfcheetah": (1.0, 0.0, 0.1)}
"""``(forward weight, healthy reward, control weight)`` of Brax's ant and halfcheetah (their defaults)."""


def _body_positions(engine, q0: np.ndarray, qd0: np.ndarray, U: np.ndarray, bodies: dict, com: bool) -> dict:
    """``{label: (H + 1, 3)}`` positions of ``bodies`` (``{label: body name}``) from ``mj_step`` on a fresh
    ``MjData``: index 0 the initial state, index ``k + 1`` after action ``k`` (held for ``n_frames`` steps).

    After ``mj_step`` the data's positions are those its last step started from (MuJoCo integrates after
    computing them), the state Brax's ``mjx`` pipeline reads too. ``com``: centres of mass (``xipos``), else
    body frames (``xpos``).
    """
    import mujoco

    model, nf = engine.model, engine.physics.n_frames
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q0, qd0
    mujoco.mj_forward(model, data)
    ids = {k: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, v) for k, v in bodies.items()}
    field = "xipos" if com else "xpos"
    out = {k: [np.array(getattr(data, field)[i])] for k, i in ids.items()}
    lo, hi = np.asarray(model.actuator_ctrlrange).T
    for u in U:
        data.ctrl[:] = (u + 1.0) * (hi - lo) * 0.5 + lo if engine.physics.scale_controls else u
        for _ in range(nf):
            mujoco.mj_step(model, data)
        for k, i in ids.items():
            out[k].append(np.array(getattr(data, field)[i]))
    return {k: np.stack(v) for k, v in out.items()}


@pytest.mark.parametrize("name", ["ant", "halfcheetah", "pusher", "hopper", "reacher"])
def test_mujoco_rewards_equal_the_formula_on_an_independently_stepped_model(name):
    engine = brax_tasks.make_task(name, "mujoco", threads=1).engine
    rng = np.random.default_rng(0)
    q0 = np.asarray(engine.physics.init_q, np.float64) + 0.02 * rng.standard_normal(engine.nq)
    qd0 = 0.1 * rng.standard_normal(engine.nv)
    U = rng.uniform(-1, 1, (3, engine.nu))
    rewards = engine.rollout(q0, qd0, U[None]).rewards[0]
    dt = engine.physics.n_frames * engine.model.opt.timestep
    assert dt == pytest.approx(engine.physics.dt)
    if name in FORWARD:
        w_f, healthy, w_c = FORWARD[name]
        x = _body_positions(engine, q0, qd0, U, {"torso": "torso"}, com=False)["torso"][:, 0]
        expected = w_f * np.diff(x) / dt + healthy - w_c * np.sum(U**2, axis=1)
    elif name == "pusher":
        bodies = {"object": "object", "goal": "goal", "tip": "r_wrist_flex_link"}
        at = _body_positions(engine, q0, qd0, U, bodies, com=True)
        lo, hi = np.asarray(engine.model.actuator_ctrlrange).T
        c = (U + 1.0) * (hi - lo) * 0.5 + lo
        obj, goal, tip = at["object"][:-1], at["goal"][:-1], at["tip"][:-1]  # before each step
        dist, near = np.linalg.norm(obj - goal, axis=1), np.linalg.norm(obj - tip, axis=1)
        expected = -dist - 0.1 * np.sum(c**2, axis=1) - 0.5 * near
    elif name == "hopper":
        at = _body_positions(engine, q0, qd0, U, {"torso": "torso"}, com=False)["torso"][1:]
        expected = at[:, 0] - 0.5 * np.clip(np.abs(at[:, 2] - engine.physics.reward.z0), 0.0, 1.0)
    else:  # reacher: the fingertip 0.11 m along body1's x axis, after each step
        import mujoco

        model, nf = engine.model, engine.physics.n_frames
        data = mujoco.MjData(model)
        data.qpos[:], data.qvel[:] = q0, qd0
        body1 = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "body1")
        target = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "target")
        expected = []
        for u in U:
            data.ctrl[:] = u
            for _ in range(nf):
                mujoco.mj_step(model, data)
            tip = data.xpos[body1] + data.xmat[body1].reshape(3, 3) @ np.array([0.11, 0.0, 0.0])
            expected.append(-np.linalg.norm(tip - data.xpos[target]) - np.sum(u**2))
        expected = np.asarray(expected)
    np.testing.assert_allclose(rewards, expected, rtol=0, atol=1e-9)
    assert np.ptp(expected) > 1e-3 or name == "ant"  # the rewards move (ant's healthy term dominates)
    assert engine.physics.scale_controls == (name == "pusher")
    assert mjr.REWARD_KINDS[engine.physics.reward.kind].name == engine.physics.reward.kind

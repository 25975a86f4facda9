"""Receding-horizon LP-MBD on a MuJoCo model given as MJCF: a cart-pole swing-up, planned on MuJoCo's C engine.

The model is plain MJCF (:data:`CARTPOLE_XML`, or your own file with ``--xml``: one slider
joint, one hinge, one actuator). :class:`MujocoMPCTask` implements
:class:`~alpmbd.tasks.base.MPCTask` (``control_dim``, ``reset``, ``step``, ``plan_reward``)
on top of :mod:`mujoco.rollout`: a solve's ``N`` candidate control sequences run as ``N``
rollouts on a thread pool of MuJoCo's C engine, called from JAX through ``jax.pure_callback``,
so the whole closed loop (the sampler's levels, every MPC step) is one :func:`alpmbd.mpc.run_episode`
under ``jit``. The applied step runs on the same engine. The reward, per control step, of the
state after it::

    r = cos(theta) - 0.1 x^2 - 0.01 theta_dot^2 - 0.01 u^2      (theta = 0: the pole upright)

The episode starts with the pole hanging (``theta = pi``) and the cart at rest. The result:
the pole's angle over time (``swing_up.png``) and, where an offscreen OpenGL renderer exists
(EGL or OSMesa), an animated GIF of the episode drawn by MuJoCo (``swing_up.gif``).

    python examples/own_mujoco_mpc.py [--samples 64] [--horizon 30] [--T 4] [--steps 120] [--out DIR]
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import mpc, sampler, schedules
from alpmbd.tasks.base import MPCTask

CARTPOLE_XML = """
<mujoco model="cartpole">
  <option timestep="0.01"><flag contact="disable"/></option>
  <visual><global offwidth="640" offheight="360"/></visual>
  <worldbody>
    <light pos="0 -2 3" dir="0 0.5 -1"/>
    <geom name="floor" type="plane" pos="0 0 -0.8" size="4 2 0.1" rgba=".85 .85 .85 1"/>
    <geom name="rail" type="capsule" fromto="-2.2 0 0 2.2 0 0" size="0.02" rgba=".4 .4 .4 1"/>
    <body name="cart">
      <joint name="slider" type="slide" axis="1 0 0" range="-2 2" limited="true" damping="0.1"/>
      <geom name="cart" type="box" size="0.2 0.1 0.06" mass="1" rgba=".2 .4 .8 1"/>
      <body name="pole">
        <joint name="hinge" type="hinge" axis="0 1 0" damping="0.02"/>
        <geom name="pole" type="capsule" fromto="0 0 0 0 0 0.6" size="0.03" mass="0.1" rgba=".8 .3 .2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="slider" gear="10" ctrlrange="-1 1" ctrllimited="true"/></actuator>
</mujoco>
"""
"""A cart on a rail (slider ``x``, m) with a pole on a hinge (``theta``, rad; 0 = upright), pushed by a motor
of 10 N per unit control. Contacts are off: nothing touches."""


class State(NamedTuple):
    q: jax.Array  # (2,) x (m), theta (rad)
    qd: jax.Array  # (2,) m/s, rad/s
    t: jax.Array  # control steps taken
    done: jax.Array


class Metrics(NamedTuple):
    reward: jax.Array
    upright: jax.Array  # cos(theta): 1 when the pole stands up


class MujocoMPCTask:
    """An :class:`~alpmbd.tasks.base.MPCTask` whose dynamics are an MJCF model run by MuJoCo's C engine.

    Args:
      xml: the MJCF text (``nq = nv = 2``: the slider, then the hinge; one actuator).
      frame_skip: physics steps per control step (the control period is ``frame_skip`` timesteps).
      max_steps: the episode's length in control steps.
      threads: threads of the rollout pool.
    """

    control_dim = 1

    def __init__(self, xml: str = CARTPOLE_XML, frame_skip: int = 5, max_steps: int = 120, threads: int = 2):
        import mujoco
        from mujoco import rollout

        self.model = mujoco.MjModel.from_xml_string(xml)
        if (self.model.nq, self.model.nv, self.model.nu) != (2, 2, 1):
            raise ValueError(
                f"the model must have nq = nv = 2 and one actuator, got nq={self.model.nq}, "
                f"nv={self.model.nv}, nu={self.model.nu}."
            )
        self.frame_skip, self.max_steps = int(frame_skip), int(max_steps)
        self.dt = float(self.model.opt.timestep) * self.frame_skip
        self._spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        data = mujoco.MjData(self.model)
        self._template = np.empty(mujoco.mj_stateSize(self.model, self._spec))
        mujoco.mj_getState(self.model, data, self._template, self._spec)
        self._pool = rollout.Rollout(nthread=int(threads))
        self._datas = [mujoco.MjData(self.model) for _ in range(int(threads))]

    # -- the C engine, from the host -----------------------------------------------------
    def _host_rollout(self, q0: np.ndarray, qd0: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` after each control of ``U`` ``(N, H, 1)``: ``(N, H, 2)`` each, float32."""
        U = np.clip(np.asarray(U, np.float64), -1.0, 1.0)
        n = U.shape[0]
        state0 = np.tile(self._template, (n, 1))
        state0[:, 0] = 0.0  # time
        state0[:, 1:3], state0[:, 3:5] = q0, qd0  # the state vector: time, qpos, qvel, ...
        states, _ = self._pool.rollout(self.model, self._datas, state0, np.repeat(U, self.frame_skip, axis=1))
        after = states[:, self.frame_skip - 1 :: self.frame_skip]  # the state after each control
        return after[:, :, 1:3].astype(np.float32), after[:, :, 3:5].astype(np.float32)

    def _rollout(self, q0: jax.Array, qd0: jax.Array, U: jax.Array) -> tuple[jax.Array, jax.Array]:
        shape = jax.ShapeDtypeStruct((*U.shape[:2], 2), jnp.float32)
        return jax.pure_callback(self._host_rollout, (shape, shape), q0, qd0, U, vmap_method="sequential")

    @staticmethod
    def _reward(q: jax.Array, qd: jax.Array, u: jax.Array) -> jax.Array:
        return jnp.cos(q[..., 1]) - 0.1 * q[..., 0] ** 2 - 0.01 * qd[..., 1] ** 2 - 0.01 * jnp.sum(u**2, axis=-1)

    # -- the MPCTask protocol --------------------------------------------------------------
    def reset(self, theta: float = float(np.pi)) -> State:
        return State(jnp.asarray([0.0, theta], jnp.float32), jnp.zeros(2), jnp.int32(0), jnp.bool_(False))

    def step(self, state: State, u: jax.Array) -> tuple[State, Metrics]:
        u = jnp.clip(u, -1.0, 1.0)
        q, qd = (x[0, 0] for x in self._rollout(state.q, state.qd, u[None, None]))
        t = state.t + 1
        return State(q, qd, t, t >= self.max_steps), Metrics(self._reward(q, qd, u), jnp.cos(q[1]))

    def plan_reward(self, state: State):
        def reward(U: jax.Array) -> jax.Array:  # (N, H, 1) -> (N,): the mean reward per control step
            U = jnp.clip(U, -1.0, 1.0)
            q, qd = self._rollout(state.q, state.qd, U)
            return jnp.mean(self._reward(q, qd, U), axis=-1)

        return reward


def plot_swing_up(theta: np.ndarray, x: np.ndarray, dt: float, path: Path) -> None:
    """The pole's angle from upright and the cart's position over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(1, len(theta) + 1) * dt
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.plot(t, np.degrees(np.angle(np.exp(1j * theta))), label="pole angle from upright (deg)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("deg")
    twin = ax.twinx()
    twin.plot(t, x, color="tab:orange", label="cart x (m)")
    twin.set_ylabel("m")
    lines = ax.get_lines() + twin.get_lines()
    ax.legend(lines, [line.get_label() for line in lines], loc="lower right", fontsize=8)
    ax.set_title("LP-MBD swing-up on MuJoCo's C engine", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    """Swing the pole up with receding-horizon LP-MBD; returns the numbers it prints."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--xml", default=None, help="an MJCF file of the same layout [the built-in cart-pole]")
    parser.add_argument("--samples", type=int, default=64, help="samples N per solve [64]")
    parser.add_argument("--horizon", type=int, default=30, help="planning horizon H in control steps [30]")
    parser.add_argument("--T", type=int, default=4, help="noise levels T [4]")
    parser.add_argument("--sigma-max", dest="sigma_max", type=float, default=1.0, help="LP's sigma_max [1.0]")
    parser.add_argument("--steps", type=int, default=120, help="control steps of the episode [120]")
    parser.add_argument("--seed", type=int, default=0, help="seed [0]")
    parser.add_argument("--out", default="runs/own-mujoco-mpc", help="where the figure and GIF go")
    parser.add_argument("--no-render", dest="render", action="store_false", help="skip the GIF")
    args = parser.parse_args(argv)

    xml = CARTPOLE_XML if args.xml is None else Path(args.xml).read_text()
    task = MujocoMPCTask(xml, max_steps=args.steps)
    print(f"MujocoMPCTask satisfies MPCTask: {isinstance(task, MPCTask)}")
    config = mpc.MPCConfig(horizon=args.horizon, sampler=sampler.SamplerConfig(num_samples=args.samples))
    episode = jax.jit(
        functools.partial(
            mpc.run_episode, task, config, num_steps=args.steps, T=args.T, schedule=schedules.LPSchedule(args.sigma_max)
        )
    )
    result = jax.block_until_ready(episode(jax.random.key(args.seed), task.reset()))
    valid = np.asarray(result.valid)
    theta = np.asarray(result.states.q[:, 1])[valid]
    x = np.asarray(result.states.q[:, 0])[valid]
    upright = np.asarray(result.metrics.upright)[valid]
    up = np.nonzero(upright > 0.95)[0]
    last = upright[-max(1, len(upright) // 6) :]
    out = Path(args.out)
    plot_swing_up(theta, x, task.dt, out / "swing_up.png")
    gif = None
    if args.render:
        from alpmbd.tasks import mujoco_render

        qpos = np.stack([x, theta], axis=1)
        camera = mujoco_render.Camera(track_body=None, distance=5.0, elevation=-10.0, lookat=(0.0, 0.0, 0.1))
        gif = mujoco_render.render_gif(
            task.model, qpos, out / "swing_up.gif", fps=1.0 / task.dt, width=320, height=180, camera=camera
        )
    numbers = {
        "steps": int(valid.sum()),
        "first_upright_s": None if up.size == 0 else float((up[0] + 1) * task.dt),
        "final_upright": float(np.mean(last)),
        "min_final_upright": float(np.min(last)),
        "return": float(np.sum(np.asarray(result.metrics.reward)[valid])),
        "final_x": float(x[-1]),
        "figure": str(out / "swing_up.png"),
        "gif": None if gif is None else str(gif),
    }
    when = "never" if numbers["first_upright_s"] is None else f"after {numbers['first_upright_s']:.2f} s"
    print(
        f"LP-MBD (N={args.samples}, H={args.horizon}, T={args.T}, sigma_max={args.sigma_max}) on MuJoCo: "
        f"pole first within 18 deg of upright {when}; mean cos(theta) over the last sixth "
        f"{numbers['final_upright']:.3f} (min {numbers['min_final_upright']:.3f}); cart at x={numbers['final_x']:.2f} m"
    )
    print(f"figure: {numbers['figure']}" + ("" if gif is None else f", render: {gif}"))
    return numbers


if __name__ == "__main__":
    main()

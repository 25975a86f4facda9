"""A task's MuJoCo physics as Brax's environment on ``mjx`` has it (:class:`Physics`), and the ``MjModel`` of it.

The model is Brax's MJCF asset with Brax's body fusion (:func:`brax.io.mjcf.load_mjmodel`
does the same), and the solver options, timestep, gears and frame skip of Brax's
environment on ``mjx`` (:func:`physics_of` reads them from it). Two things are added, neither
changes the dynamics: the ``framepos`` sensors (and sites, as reacher's fingertip) that
report the body positions the reward reads (:class:`~alpmbd.tasks.physics.rewards.RewardKind`),
and ``mjDSBL_AUTORESET``, so that MuJoCo never resets a diverging rollout to ``qpos0`` silently.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

import numpy as np

from alpmbd import validation
from alpmbd.tasks.physics import rewards, specs

if TYPE_CHECKING:
    import mujoco


@dataclasses.dataclass(frozen=True)
class Physics:
    """The settings of one task's MuJoCo physics, as Brax's environment on ``mjx`` uses them.

    Attributes:
      task: task name.
      asset: MJCF file under Brax's assets.
      n_frames: physics steps per action.
      timestep: seconds per physics step.
      solver, iterations, ls_iterations, integrator, disableflags: ``mjOption`` fields.
      gear: the actuators' first gear entry, ``(nu,)``.
      init_q: the positions the reset adds its noise to, ``(nq,)`` (Brax's ``init_q``: the
        MJCF's ``init_qpos`` where it has one, as ant, else ``qpos0``).
      reward: the reward's :class:`~alpmbd.tasks.physics.rewards.RewardSpec`.
      scale_controls: actions are mapped from ``[-1, 1]`` to the actuators' control range
        (:attr:`~alpmbd.tasks.physics.specs.MujocoSpec.scale_controls`).
    """

    task: str
    asset: str
    n_frames: int
    timestep: float
    solver: int
    iterations: int
    ls_iterations: int
    integrator: int
    disableflags: int
    gear: tuple[float, ...]
    init_q: tuple[float, ...]
    reward: rewards.RewardSpec
    scale_controls: bool = False

    @property
    def dt(self) -> float:
        """Seconds of simulated time per action."""
        return self.timestep * self.n_frames


def physics_of(name: str, env: Any, mujoco: specs.MujocoSpec | None = None) -> Physics:
    """The :class:`Physics` of task ``name`` read from its Brax environment ``env`` on the ``mjx`` backend.

    ``mujoco`` is the task's :class:`~alpmbd.tasks.physics.specs.MujocoSpec` (default: the registered spec's).

    Raises:
      InputError: for an unknown task or one without a ``mujoco`` backend, or (``healthy``) an
        environment that does not terminate when unhealthy.
    """
    mujoco = specs.get_mujoco_spec(name) if mujoco is None else mujoco
    kind = rewards.REWARD_KINDS[mujoco.reward]
    params = kind.params(env)
    if mujoco.healthy:
        if not env._terminate_when_unhealthy:
            raise validation.InputError(f"the mujoco backend's {name} needs Brax's terminate_when_unhealthy=True.")
        params["healthy"] = float(env._healthy_reward)
    opt = env.sys.opt
    return Physics(
        task=name,
        asset=mujoco.asset,
        n_frames=int(env._n_frames),
        timestep=float(f"{float(opt.timestep):.7g}"),  # the MJCF value, read back from float32
        solver=int(opt.solver),
        iterations=int(opt.iterations),
        ls_iterations=int(opt.ls_iterations),
        integrator=int(opt.integrator),
        disableflags=int(opt.disableflags),
        gear=tuple(float(g) for g in np.asarray(env.sys.actuator_gear)[:, 0]),
        init_q=tuple(float(v) for v in np.asarray(env.sys.init_q)),
        reward=rewards.RewardSpec(kind.name, **params),
        scale_controls=mujoco.scale_controls,
    )


def load_model(physics: Physics) -> mujoco.MjModel:
    """The MuJoCo model of ``physics``: Brax's fused MJCF, the reward's sensors, ``physics``'s options.

    Raises:
      InputError: when MuJoCo cannot load the asset (one sentence naming the task and the file).
    """
    import mujoco
    from brax.io import mjcf
    from etils import epath

    kind = rewards.REWARD_KINDS[physics.reward.kind]
    path = epath.resource_path("brax") / "envs/assets" / physics.asset
    try:
        elem = ElementTree.fromstring(epath.Path(path).read_text())
        mjcf._fuse_bodies(elem)  # Brax's own preprocessing: the bodies Brax's links are
        for body_name, site, pos in kind.sites:
            body = next(b for b in elem.iter("body") if b.get("name") == body_name)
            ElementTree.SubElement(body, "site", name=site, pos=pos, size="0.001")
        sensor = elem.find("sensor")
        if sensor is None:
            sensor = ElementTree.SubElement(elem, "sensor")
        for label, objtype, objname in kind.sensors:
            ElementTree.SubElement(sensor, "framepos", name=f"alpmbd_{label}", objtype=objtype, objname=objname)
        model = mujoco.MjModel.from_xml_string(ElementTree.tostring(elem, encoding="unicode"))
    except (OSError, ValueError, StopIteration, ElementTree.ParseError) as err:
        reason = str(err).splitlines()[0].rstrip(".") if str(err) else type(err).__name__
        raise validation.InputError(
            f"MuJoCo cannot load the model of task {physics.task} from {path} ({reason})."
        ) from None
    model.opt.timestep = physics.timestep
    model.opt.solver = physics.solver
    model.opt.iterations = physics.iterations
    model.opt.ls_iterations = physics.ls_iterations
    model.opt.integrator = physics.integrator
    model.opt.disableflags = physics.disableflags | int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    model.actuator_gear[:, 0] = physics.gear
    return model

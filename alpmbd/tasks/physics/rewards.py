"""The ``mujoco`` backend's per-step rewards, computed from the C engine's trajectories (NumPy, float64).

Each formula is a :class:`RewardKind` of :data:`REWARD_KINDS`: the MuJoCo objects it reads
(``framepos`` sensors, and sites it adds to the model), the parameters it reads from the
task's Brax environment on ``mjx``, and the formula. A task names its kind in its
:class:`~alpmbd.tasks.physics.specs.MujocoSpec`; the parameters become its :class:`RewardSpec`.

They are the Brax tasks' formulas; step ``k`` (0-based) is the reward Brax's ``env.step``
returns for the ``k``-th action ``a_k`` in ``[-1, 1]^nu``; positions are in metres, ``dt`` in seconds:

* ``torso`` (hopper, walker2d): ``x - 0.5 clip(|z - z0|, 0, 1)`` of the torso after the step;
* ``forward`` (ant, halfcheetah): ``w_f (x' - x) / dt + healthy - w_c sum(a_k^2)``, torso
  ``x`` before and after the step (ant: ``healthy = 1``, as Brax's ant that terminates when
  unhealthy; ``done`` is ignored here as everywhere in Table I);
* ``reacher``: ``-|tip - target| - sum(a_k^2)`` after the step;
* ``pusher``: with ``c_k`` the action scaled to the actuators' control range,
  ``-|object - goal| - 0.1 sum(c_k^2) - 0.5 |object - tip|``, the centres of mass *before*
  the step (as Brax's pusher).
"""

from __future__ import annotations

import dataclasses
import types
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from alpmbd import validation

TIP_SITE = "alpmbd_fingertip"
"""The site the ``reacher`` kind adds at the fingertip (Brax fuses the fingertip body into ``body1``)."""

Sensor = tuple[str, str, str]
"""``(label, MuJoCo objtype, object name)`` of one ``framepos`` sensor: ``xbody`` = body frame, ``body`` = centre
of mass, ``site`` = a site."""
Site = tuple[str, str, str]
"""``(body, site name, position "x y z" in the body's frame, m)`` of a site added to the model."""


@dataclasses.dataclass(frozen=True)
class RewardSpec:
    """One task's reward: its formula (a key of :data:`REWARD_KINDS`) and the formula's parameters.

    Attributes:
      kind: ``torso``, ``forward``, ``reacher`` or ``pusher``.
      z0: target torso height of ``torso``, m.
      forward_weight: ``w_f`` of ``forward``.
      ctrl_weight: ``w_c`` of ``forward``.
      healthy: the constant healthy reward of ``forward``.
    """

    kind: str
    z0: float = 0.0
    forward_weight: float = 1.0
    ctrl_weight: float = 0.0
    healthy: float = 0.0

    def __post_init__(self) -> None:
        validation.check_choice("reward kind", self.kind, tuple(REWARD_KINDS))


Positions = Mapping[str, np.ndarray]
"""``{sensor label: (N, H + 1, 3)}``: each sensor before the first action (index 0) and after each action."""
Formula = Callable[[RewardSpec, Positions, np.ndarray, np.ndarray, float], np.ndarray]
"""``formula(spec, at, U, ctrl, dt) -> (N, H)`` per-step rewards, from the sensors ``at``, the actions ``U``
``(N, H, nu)`` in ``[-1, 1]``, the controls ``ctrl`` ``(N, H, nu)`` the actuators got, and seconds per action."""


def _no_params(env: Any) -> dict[str, float]:
    del env
    return {}


@dataclasses.dataclass(frozen=True)
class RewardKind:
    """One reward formula of the ``mujoco`` backend.

    Attributes:
      name: the formula's name (:attr:`RewardSpec.kind`).
      sensors: the ``framepos`` sensors it reads, as :data:`Sensor` tuples.
      formula: the per-step rewards, a :data:`Formula`.
      params: ``params(env) -> {RewardSpec field: value}`` read from the task's Brax environment on ``mjx``.
      sites: sites added to the model for the sensors, as :data:`Site` tuples.
    """

    name: str
    sensors: tuple[Sensor, ...]
    formula: Formula
    params: Callable[[Any], dict[str, float]] = _no_params
    sites: tuple[Site, ...] = ()

    def rewards(self, spec: RewardSpec, at: Positions, U: np.ndarray, ctrl: np.ndarray, dt: float) -> np.ndarray:
        """``(N, H)`` per-step rewards; overflow and NaN pass through silently (they mark a rollout non-finite)."""
        with np.errstate(invalid="ignore", over="ignore"):
            return self.formula(spec, at, U, ctrl, dt)


def _torso(spec: RewardSpec, at: Positions, U: np.ndarray, ctrl: np.ndarray, dt: float) -> np.ndarray:
    x, z = at["torso"][:, 1:, 0], at["torso"][:, 1:, 2]
    return x - 0.5 * np.clip(np.abs(z - spec.z0), 0.0, 1.0)


def _forward(spec: RewardSpec, at: Positions, U: np.ndarray, ctrl: np.ndarray, dt: float) -> np.ndarray:
    x = at["torso"][:, :, 0]
    velocity = (x[:, 1:] - x[:, :-1]) / dt
    return spec.forward_weight * velocity + spec.healthy - spec.ctrl_weight * np.sum(U**2, axis=2)


def _reacher(spec: RewardSpec, at: Positions, U: np.ndarray, ctrl: np.ndarray, dt: float) -> np.ndarray:
    dist = np.linalg.norm(at["tip"][:, 1:] - at["target"][:, 1:], axis=2)
    return -dist - np.sum(U**2, axis=2)


def _pusher(spec: RewardSpec, at: Positions, U: np.ndarray, ctrl: np.ndarray, dt: float) -> np.ndarray:
    obj, goal, tip = at["object"][:, :-1], at["goal"][:, :-1], at["tip"][:, :-1]  # before the step
    near = np.linalg.norm(obj - tip, axis=2)
    dist = np.linalg.norm(obj - goal, axis=2)
    return -dist - 0.1 * np.sum(ctrl**2, axis=2) - 0.5 * near


def _torso_params(env: Any) -> dict[str, float]:
    return {"z0": float(env.z0)}


def _forward_params(env: Any) -> dict[str, float]:
    # Brax's ant has no forward weight (1); the healthy reward is the spec's choice (MujocoSpec.healthy)
    return {
        "forward_weight": float(getattr(env, "_forward_reward_weight", 1.0)),
        "ctrl_weight": float(env._ctrl_cost_weight),
    }


_TORSO_SENSOR = ("torso", "xbody", "torso")

REWARD_KINDS: Mapping[str, RewardKind] = types.MappingProxyType(
    {
        kind.name: kind
        for kind in (
            RewardKind("torso", (_TORSO_SENSOR,), _torso, _torso_params),
            RewardKind("forward", (_TORSO_SENSOR,), _forward, _forward_params),
            RewardKind(
                "reacher",
                (("tip", "site", TIP_SITE), ("target", "xbody", "target")),
                _reacher,
                sites=(("body1", TIP_SITE, "0.11 0 0"),),
            ),
            RewardKind(
                "pusher",
                (("tip", "body", "r_wrist_flex_link"), ("object", "body", "object"), ("goal", "body", "goal")),
                _pusher,
            ),
        )
    }
)
"""The reward formulas, ``name -> RewardKind`` (read-only)."""

SENSORS: Mapping[str, tuple[Sensor, ...]] = types.MappingProxyType(
    {name: kind.sensors for name, kind in REWARD_KINDS.items()}
)
"""``(sensor, MuJoCo objtype, object)`` of each reward kind: ``xbody`` = body frame, ``body`` = centre of mass."""

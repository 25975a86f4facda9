"""The vehicle domain: kinematic-vehicle trajectory tracking with obstacles (paper Table II).

``from alpmbd.tasks import vehicle`` gives the task's public names (:func:`make_task`,
:class:`VehicleTask`, :class:`VehicleParams`, :class:`StartDistribution`, the observation
constants, :data:`TEMPERATURE`, ...). The modules, one concern each, bottom up:

* :mod:`~alpmbd.tasks.vehicle.tracks` -- track geometry: straight and circular pieces,
  nearest-point projection, the built-in ``s``, ``oval`` and ``eight`` tracks;
* :mod:`~alpmbd.tasks.vehicle.generator` -- the random track distribution and its gap rule,
  and the check that obstacles leave the road passable;
* :mod:`~alpmbd.tasks.vehicle.seed_sets` -- ``gen-<seed>`` tracks, the ``dev``, ``val``,
  ``test`` and ``ood`` sets and the training bank;
* :mod:`~alpmbd.tasks.vehicle.track_files` -- track JSON files, name resolution, and
  :class:`~alpmbd.tasks.vehicle.track_files.TrackData` (tracks as padded arrays that batch);
* :mod:`~alpmbd.tasks.vehicle.dynamics` -- :class:`VehicleParams`, the Euler step and the
  closed-form planning rollout;
* :mod:`~alpmbd.tasks.vehicle.collision` -- the footprint's separating-axis test against obstacles;
* :mod:`~alpmbd.tasks.vehicle.observation` -- the scheduler's observation kinds, scales and terms;
* :mod:`~alpmbd.tasks.vehicle.starts` -- :class:`StartDistribution` and training starts;
* :mod:`~alpmbd.tasks.vehicle.task` -- :class:`VehicleTask` composing them, :func:`make_task`;
* :mod:`~alpmbd.tasks.vehicle.plots` -- pictures of tracks (needs matplotlib).
"""

from alpmbd.tasks.vehicle.dynamics import VehicleParams
from alpmbd.tasks.vehicle.observation import (
    AHEAD_MIN_DX,
    NO_OBSTACLE,
    OBSERVATION_SCALE,
    OBSERVATION_SCALES,
    OBSERVATIONS,
    PAPER_SCALE,
    PREVIEW_DISTANCES,
    PREVIEW_SCALE,
    curvature_at,
)
from alpmbd.tasks.vehicle.starts import StartDistribution
from alpmbd.tasks.vehicle.task import TEMPERATURE, StepMetrics, VehicleState, VehicleTask, make_task

__all__ = [
    "AHEAD_MIN_DX",
    "NO_OBSTACLE",
    "OBSERVATIONS",
    "OBSERVATION_SCALE",
    "OBSERVATION_SCALES",
    "PAPER_SCALE",
    "PREVIEW_DISTANCES",
    "PREVIEW_SCALE",
    "TEMPERATURE",
    "StartDistribution",
    "StepMetrics",
    "VehicleParams",
    "VehicleState",
    "VehicleTask",
    "curvature_at",
    "make_task",
]

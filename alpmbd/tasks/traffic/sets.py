"""Which scenarios a traffic task drives: a seed set, or scenario files; the registry's options.

``alpmbd train --task traffic [--task-option scenarios=train] [--task-option count=256]`` trains on
a bank of ``count`` generated ``train`` scenarios (each episode draws one); ``scenarios`` may also
name ``val`` (where choices are made) or comma-separated scenario JSON files. The sealed
``test`` and ``ood`` sets are refused by ``train``; ``evaluate`` and ``sweep`` drive them (each
scenario once, in order) and their results say that they opened a sealed set.
"""

from __future__ import annotations

import dataclasses

from alpmbd import validation
from alpmbd.tasks.traffic.generator import SEALED, SET_SEEDS, scenario_set
from alpmbd.tasks.traffic.scenarios import Scenario, load_scenario
from alpmbd.tasks.traffic.task import TrafficParams, TrafficTask


def resolve_scenarios(spec: str, count: int) -> tuple[Scenario, ...]:
    """The scenarios of ``spec``: a seed set's first ``count`` (a key of
    :data:`~alpmbd.tasks.traffic.generator.SET_SEEDS`), or ``a.json,b.json``."""
    if spec in SET_SEEDS:
        return scenario_set(spec, count)
    files = [p for p in spec.split(",") if p]
    bad = [p for p in files if not p.endswith(".json")]
    if not files or bad:
        raise validation.InputError(
            f"scenarios must be {', '.join(SET_SEEDS)} or comma-separated .json scenario files, got {spec!r}."
        )
    return tuple(load_scenario(p) for p in files)


@dataclasses.dataclass(frozen=True)
class TrafficOptions:
    """The traffic task's options (``--task-option KEY=VALUE``).

    Attributes:
      scenarios: ``train`` (default), ``val``, the sealed ``test``, ``ood``, ``test2``, ``ood2``, ``test3`` or ``ood3``
        (evaluation only), or comma-separated scenario files.
      count: scenarios drawn from a seed set, >= 1.
      max_vehicles: other vehicles a state has room for, >= the most any scenario has.
    """

    scenarios: str = "train"
    count: int = 256
    max_vehicles: int = TrafficParams().max_vehicles

    @property
    def sealed_set(self) -> str | None:
        """The sealed set these options name (``test``, ``ood``, ``test2``, ``ood2``, ``test3``, ``ood3``), or
        None: ``train`` refuses one."""
        return self.scenarios if self.scenarios in SEALED else None


def traffic_training_task(*, scenarios: str, count: int, max_vehicles: int) -> TrafficTask:
    """The traffic task on the scenarios of :class:`TrafficOptions` (a training episode draws one; an
    evaluation drives each in order)."""
    validation.check_int_at_least("count", count, 1)
    bank = resolve_scenarios(scenarios, count)
    sealed = TrafficOptions(scenarios, count, max_vehicles).sealed_set
    return TrafficTask(bank[0], TrafficParams(max_vehicles=max_vehicles), train_scenarios=bank, sealed_set=sealed)

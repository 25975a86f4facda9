"""Moving traffic on a straight multi-lane road (the paper's overtaking scenario): a schedulable task.

* :mod:`~alpmbd.tasks.traffic.vehicles`: the other vehicles' true motion and the planner's prediction;
* :mod:`~alpmbd.tasks.traffic.scenarios`: scenarios as data, as arrays (batched) and as JSON;
* :mod:`~alpmbd.tasks.traffic.generator`: generated scenarios, their seed sets, the feasibility check;
* :mod:`~alpmbd.tasks.traffic.observation`: the scheduler's observation (nearest vehicles per lane, TTC);
* :mod:`~alpmbd.tasks.traffic.task`: :class:`TrafficTask`, reset / step / planning reward;
* :mod:`~alpmbd.tasks.traffic.plots`: an episode recorded and drawn as a GIF.
"""

from alpmbd.tasks.traffic.generator import check_feasible, generate, scenario_set, wait_behind
from alpmbd.tasks.traffic.observation import OBS_DIM
from alpmbd.tasks.traffic.scenarios import (
    KINDS,
    OtherVehicle,
    Scenario,
    ScenarioData,
    load_scenario,
    save_scenario,
    stack_scenarios,
)
from alpmbd.tasks.traffic.task import TEMPERATURE, TrafficParams, TrafficState, TrafficTask

__all__ = [
    "KINDS",
    "OBS_DIM",
    "TEMPERATURE",
    "OtherVehicle",
    "Scenario",
    "ScenarioData",
    "TrafficParams",
    "TrafficState",
    "TrafficTask",
    "check_feasible",
    "generate",
    "load_scenario",
    "save_scenario",
    "scenario_set",
    "stack_scenarios",
    "wait_behind",
]

"""The adaptive scheduler (ALP-MBD, AVP-MBD): policies, PPO, REINFORCE, checkpoints."""

from alpmbd.adaptive.controller import AdaptiveController, AdaptiveStepInfo
from alpmbd.adaptive.distributions import ScheduleAction, ScheduleDist
from alpmbd.adaptive.env import SchedulerEnv
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.policy_io import load_policy, observation_kind, save_policy
from alpmbd.adaptive.spaces import ALPSpace, AVPSpace

__all__ = [
    "ALPSpace",
    "AVPSpace",
    "AdaptiveController",
    "AdaptiveStepInfo",
    "PolicyConfig",
    "ScheduleAction",
    "ScheduleDist",
    "SchedulerEnv",
    "SchedulerPolicy",
    "load_policy",
    "observation_kind",
    "save_policy",
]

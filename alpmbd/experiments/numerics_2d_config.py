"""Settings of the 2-D study (:mod:`alpmbd.experiments.numerics_2d`): its budget, the paper's numbers."""

from __future__ import annotations

import dataclasses

from alpmbd import sampler, schedules, validation
from alpmbd.adaptive import reinforce
from alpmbd.adaptive.spaces import Space, make_space
from alpmbd.experiments.config_args import option
from alpmbd.tasks import numeric2d

METHODS = ("avp", "alp")
"""The study's scheduler spaces (kinds of :data:`alpmbd.adaptive.spaces.SPACES`), in the
order they are trained (their keys are derived from the position) and shown: AVP-MBD on
top, ALP-MBD below (as the paper)."""

PAPER = {
    "source": "paper Fig. 2-D caption (its own objective and budget, not this problem)",
    "alp": {"sigma_max": 2.11, "T": 3},
    "avp": {"beta0": 0.000028, "beta1": 0.361, "T": 3},
}
"""The paper's reported learned parameters (after 30 REINFORCE updates)."""

SUCCESS_RADIUS = 0.1
"""A final solution within this distance of the constrained optimum counts as a success."""
NEAR_RADIUS = 0.2
"""Radius of the "concentration" metric: fraction of last-level samples this close to the optimum."""


@dataclasses.dataclass(frozen=True)
class Numerics2DConfig:
    """Budget of the 2-D study (``seed``, declared with :func:`~alpmbd.experiments.config_args.option`, is
    ``alpmbd numerics2d``'s ``--seed``).

    Attributes:
      reinforce: REINFORCE hyperparameters, shared by ALP-MBD and AVP-MBD.
      T_min, T_max: range of ``T`` of both action spaces (the penalty is ``w_T T / T_max``).
      train_seeds: independent REINFORCE runs per method, >= 1 (the first is the primary run).
      eval_seeds: solves per evaluated policy, >= 1.
      num_samples: ``N`` per level of every solve (training and evaluation).
      temperature: ``lambda`` of the raw weighting.
      seed: base PRNG seed.
    """

    reinforce: reinforce.ReinforceConfig = reinforce.ReinforceConfig()
    T_min: int = 2
    T_max: int = 20
    train_seeds: int = 10
    eval_seeds: int = 200
    num_samples: int = numeric2d.NUM_SAMPLES
    temperature: float = numeric2d.TEMPERATURE
    seed: int = option(0, "base seed, >= 0")

    def __post_init__(self) -> None:
        validation.check_int_at_least("T_min", self.T_min, 2)
        validation.check_int_at_least("T_max", self.T_max, self.T_min)
        validation.check_int_at_least("train_seeds", self.train_seeds, 1)
        validation.check_int_at_least("eval_seeds", self.eval_seeds, 1)
        validation.check_int_at_least("num_samples", self.num_samples, 1)
        validation.check_positive("temperature", self.temperature)
        validation.check_int_at_least("seed", self.seed, 0)

    def space(self, kind: str) -> Space:
        """The action space of ``kind`` (``alp``/``avp``) with this config's ``T`` range.

        ALP keeps the paper's clipped Gaussian over ``sigma_max`` (``sigma_param="clip"``) in
        this small REINFORCE study, so its ``mean``/``log_std`` are in ``sigma_max`` units.
        """
        validation.check_choice("method", kind, METHODS)
        extra = {"sigma_param": "clip"} if kind == "alp" else {}
        return make_space(kind, T_min=self.T_min, T_max=self.T_max, **extra)

    @property
    def history_rows(self) -> int:
        """Levels recorded by evaluation solves: enough for ``T_max`` and the paper's ``T = 3``."""
        return max(self.T_max, PAPER["alp"]["T"], PAPER["avp"]["T"]) - 1

    def sampler_config(self, history: int = 0) -> sampler.SamplerConfig:
        """The sampler settings of every solve (raw weighting)."""
        return sampler.SamplerConfig(
            num_samples=self.num_samples, temperature=self.temperature, weighting="raw", history=history
        )


Config = Numerics2DConfig

QUICK = Numerics2DConfig(train_seeds=2, eval_seeds=50)
"""The ``--quick`` budget: 2 training seeds, 50 evaluation solves."""


def paper_schedule(kind: str) -> tuple[int, schedules.Schedule]:
    """The paper's learned ``(T, schedule)`` of ``kind`` (``alp``/``avp``): :data:`PAPER` as a schedule."""
    p = PAPER[kind]
    if kind == "alp":
        return p["T"], schedules.LPSchedule(sigma_max=p["sigma_max"])
    return p["T"], schedules.VPSchedule(beta0=p["beta0"], beta1=p["beta1"])

"""Named methods: a schedule plus sampler settings (VP-MBD, LP-MBD, MPPI, CEM).

All four run through :func:`alpmbd.sampler.sample`; they differ only in the schedule
(VP, LP, constant) and the weighting (softmax for MBD and MPPI, elites for CEM, whose
std also adapts to its elites).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from alpmbd import schedules, validation
from alpmbd.sampler import SamplerConfig

METHODS = ("vp", "lp", "mppi", "cem")
DEFAULT_BASELINE_SIGMA = 0.3
"""Constant proposal std of the MPPI and CEM baselines (normalized units)."""


@dataclasses.dataclass(frozen=True)
class Method:
    """A sampler method: ``schedule`` (traced parameters) and ``config`` (static settings)."""

    name: str
    schedule: schedules.Schedule
    config: SamplerConfig


def vp_mbd(beta0: float = schedules.DEFAULT_BETA0, beta1: float = schedules.DEFAULT_BETA1, **config: Any) -> Method:
    """VP-MBD: variance-preserving schedule, normalized-softmax weighting by default."""
    return Method("vp", schedules.make_schedule("vp", beta0=beta0, beta1=beta1), SamplerConfig(**config))


def lp_mbd(sigma_max: float = schedules.DEFAULT_SIGMA_MAX, **config: Any) -> Method:
    """LP-MBD: linear-probability-path schedule capped at ``sigma_max``."""
    return Method("lp", schedules.make_schedule("lp", sigma_max=sigma_max), SamplerConfig(**config))


def mppi(sigma: float = DEFAULT_BASELINE_SIGMA, **config: Any) -> Method:
    """MPPI: constant std ``sigma``, softmax weights, same loop and budget as MBD."""
    return Method("mppi", schedules.make_schedule("constant", sigma=sigma), SamplerConfig(**config))


def cem(sigma: float = DEFAULT_BASELINE_SIGMA, elite_fraction: float = 0.1, **config: Any) -> Method:
    """CEM: initial std ``sigma``, mean of the top ``elite_fraction`` samples, std from the elites."""
    config = {"weighting": "elite", "adapt_std": True, "elite_fraction": elite_fraction, **config}
    return Method("cem", schedules.make_schedule("constant", sigma=sigma), SamplerConfig(**config))


def make_method(name: str, **params: Any) -> Method:
    """Build a method by name (``vp``, ``lp``, ``mppi``, ``cem``) with its parameters."""
    validation.check_choice("method", name, METHODS)
    return {"vp": vp_mbd, "lp": lp_mbd, "mppi": mppi, "cem": cem}[name](**params)

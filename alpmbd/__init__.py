"""alpmbd: Adaptive Linear Path Model-Based Diffusion in JAX.

The public API in a few names::

    import alpmbd
    method = alpmbd.lp_mbd(sigma_max=1.8, num_samples=256)
    solver = alpmbd.Solver(reward_fn, method.config)      # reward_fn: (N, H, nu) -> (N,)
    result = solver(key, init_mean, T=20, schedule=method.schedule)
    result.mean, result.info
"""

from alpmbd.methods import (
    METHOD_SPECS,
    METHODS,
    Method,
    MethodParam,
    MethodSpec,
    cem,
    lp_mbd,
    make_method,
    mppi,
    register_method,
    vp_mbd,
)
from alpmbd.sampler import History, SampleInfo, SamplerConfig, SampleResult, Solver, sample
from alpmbd.schedules import ConstantSchedule, LPSchedule, VPSchedule, make_schedule
from alpmbd.validation import InputError

__all__ = [
    "METHODS",
    "METHOD_SPECS",
    "ConstantSchedule",
    "History",
    "InputError",
    "LPSchedule",
    "Method",
    "MethodParam",
    "MethodSpec",
    "SampleInfo",
    "SampleResult",
    "SamplerConfig",
    "Solver",
    "VPSchedule",
    "cem",
    "lp_mbd",
    "make_method",
    "make_schedule",
    "mppi",
    "register_method",
    "sample",
    "vp_mbd",
]

__version__ = "0.1.0"

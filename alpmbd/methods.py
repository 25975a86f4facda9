"""Named methods: a schedule plus sampler settings (VP-MBD, LP-MBD, MPPI, CEM), and their registry.

All four run through :func:`alpmbd.sampler.sample`; they differ only in the schedule
(VP, LP, constant) and the weighting (softmax for MBD and MPPI, elites for CEM, whose
std also adapts to its elites).

:data:`METHOD_SPECS` is the one registry every table, plot, help text and CLI choice
reads (in its order: Table I's column order). A new method is one factory function plus
one :func:`register_method` call::

    def my_method(sigma=0.5, **config):
        return Method("mine", schedules.make_schedule("constant", sigma=sigma), SamplerConfig(**config))

    register_method(MethodSpec("mine", "Mine", my_method, "tab:green",
                               (MethodParam("sigma", 0.5, "constant std > 0"),)))

Each parameter is then a ``--<param>`` flag of every command that takes a method
(:mod:`alpmbd.experiments.method_args`); outside the package, ``--import FILE`` registers it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from alpmbd import schedules, validation
from alpmbd.sampler import SamplerConfig

DEFAULT_BASELINE_SIGMA = 0.3
"""Constant proposal std of the MPPI and CEM baselines (normalized units)."""
DEFAULT_ELITE_FRACTION = 0.1
"""CEM's elite fraction."""


@dataclasses.dataclass(frozen=True)
class Method:
    """A sampler method: ``schedule`` (traced parameters) and ``config`` (static settings)."""

    name: str
    schedule: schedules.Schedule
    config: SamplerConfig


def vp_mbd(
    beta0: float = schedules.DEFAULT_BETA0, beta1: float = schedules.DEFAULT_BETA1, std: str = "paper", **config: Any
) -> Method:
    """VP-MBD: variance-preserving schedule, normalized-softmax weighting by default; ``std`` is the proposal
    std's form (:attr:`~alpmbd.schedules.VPSchedule.std`: ``"paper"`` or the MBD code's ``"reference"``)."""
    return Method("vp", schedules.make_schedule("vp", beta0=beta0, beta1=beta1, std=std), SamplerConfig(**config))


def lp_mbd(sigma_max: float = schedules.DEFAULT_SIGMA_MAX, **config: Any) -> Method:
    """LP-MBD: linear-probability-path schedule capped at ``sigma_max``."""
    return Method("lp", schedules.make_schedule("lp", sigma_max=sigma_max), SamplerConfig(**config))


def mppi(sigma: float = DEFAULT_BASELINE_SIGMA, **config: Any) -> Method:
    """MPPI: constant std ``sigma``, softmax weights, same loop and budget as MBD."""
    return Method("mppi", schedules.make_schedule("constant", sigma=sigma), SamplerConfig(**config))


def cem(sigma: float = DEFAULT_BASELINE_SIGMA, elite_fraction: float = DEFAULT_ELITE_FRACTION, **config: Any) -> Method:
    """CEM: initial std ``sigma``, mean of the top ``elite_fraction`` samples, std from the elites."""
    config = {"weighting": "elite", "adapt_std": True, "elite_fraction": elite_fraction, **config}
    return Method("cem", schedules.make_schedule("constant", sigma=sigma), SamplerConfig(**config))


REFERENCE_SIGMA = 1.0
"""The fixed proposal std of the MBD reference code's MPPI and CEM (``mbd/planners/path_integral.py``)."""
REFERENCE_ELITES = 10
"""How many samples the MBD reference code's CEM averages, whatever ``N``."""


def mppi_ref(sigma: float = REFERENCE_SIGMA, **config: Any) -> Method:
    """MPPI as the MBD reference code runs it: a fixed std ``sigma`` (1.0) at every level and the softmax of the
    standardized rewards (the normalized weighting), the same loop and budget as MBD."""
    return Method("mppi-ref", schedules.make_schedule("constant", sigma=sigma), SamplerConfig(**config))


def cem_ref(sigma: float = REFERENCE_SIGMA, **config: Any) -> Method:
    """CEM as the MBD reference code runs it: a fixed std ``sigma`` (1.0), never updated, and the plain mean of
    the top :data:`REFERENCE_ELITES` samples (not a fraction of ``N``)."""
    config = {"weighting": "elite", "adapt_std": False, "elite_count": REFERENCE_ELITES, **config}
    return Method("cem-ref", schedules.make_schedule("constant", sigma=sigma), SamplerConfig(**config))


def vp_ref(beta0: float = schedules.DEFAULT_BETA0, beta1: float = schedules.DEFAULT_BETA1, **config: Any) -> Method:
    """VP-MBD as the MBD reference code runs it: the VP schedule with proposals of std ``sqrt(1 - abar)`` (the
    code's form, :attr:`~alpmbd.schedules.VPSchedule.std` ``"reference"``) instead of the paper's Eq. 7; the
    normalized-softmax weighting, as ``vp``."""
    return Method(
        "vp-ref", schedules.make_schedule("vp", beta0=beta0, beta1=beta1, std="reference"), SamplerConfig(**config)
    )


@dataclasses.dataclass(frozen=True)
class MethodParam:
    """A schedule/weighting parameter of a method: the factory's keyword, its default and a help text."""

    name: str
    default: float
    help: str


@dataclasses.dataclass(frozen=True)
class MethodSpec:
    """One registered method.

    Attributes:
      name: identifier (CLI choice, result keys), e.g. ``"lp"``.
      label: display name in tables and plots, e.g. ``"LP-MBD"``.
      factory: ``factory(**params, **sampler_config) -> Method``.
      colour: matplotlib colour of the method in every figure.
      params: the method's own parameters (keywords of ``factory``) with their defaults.
      default_column: a column of Table I when ``--methods`` names none (the MBD reference baselines
        are not: they are run when named).
    """

    name: str
    label: str
    factory: Callable[..., Method]
    colour: str
    params: tuple[MethodParam, ...] = ()
    default_column: bool = True

    def defaults(self) -> dict[str, float]:
        """``{parameter: default}`` of the method's own parameters."""
        return {p.name: p.default for p in self.params}

    def pick_params(self, values: dict[str, Any]) -> dict[str, float]:
        """The method's own parameters from ``values`` (a superset, e.g. all CLI options), defaults where None."""
        return {p.name: p.default if values.get(p.name) is None else values[p.name] for p in self.params}

    def build(self, params: dict[str, Any] | None = None, **config: Any) -> Method:
        """The method with ``params`` (defaults where missing) and sampler settings ``config``."""
        params = dict(params or {})
        unknown = sorted(set(params) - {p.name for p in self.params})
        if unknown:
            allowed = ", ".join(p.name for p in self.params) or "none"
            raise validation.InputError(f"method {self.name} has no parameter {unknown[0]!r} (allowed: {allowed}).")
        return self.factory(**(self.defaults() | params), **config)


METHOD_SPECS: dict[str, MethodSpec] = {}
"""The registry, in display order (Table I's columns): ``name -> MethodSpec``."""


def register_method(spec: MethodSpec) -> MethodSpec:
    """Add ``spec`` to :data:`METHOD_SPECS` (replacing a spec of the same name); returns it."""
    if not spec.name or not spec.name.replace("_", "").replace("-", "").isalnum():
        raise validation.InputError(f"method name must be letters, digits, '_' or '-', got {spec.name!r}.")
    METHOD_SPECS[spec.name] = spec
    return spec


def unregister_method(name: str) -> None:
    """Remove a registered method (for tests and notebooks); unknown names are ignored."""
    METHOD_SPECS.pop(name, None)


def method_names() -> tuple[str, ...]:
    """Registered method names, in display order."""
    return tuple(METHOD_SPECS)


def default_methods() -> tuple[str, ...]:
    """The registered methods that are Table I's columns by default (:attr:`MethodSpec.default_column`)."""
    return tuple(name for name, spec in METHOD_SPECS.items() if spec.default_column)


def get_spec(name: str) -> MethodSpec:
    """The spec of ``name``; one sentence listing the registered names if unknown."""
    validation.check_choice("method", name, method_names())
    return METHOD_SPECS[name]


def make_method(name: str, **params: Any) -> Method:
    """Build a registered method by name with its parameters and sampler settings.

    Keywords that are the method's own parameters (see :attr:`MethodSpec.params`) go to
    its schedule/weighting; the rest are :class:`~alpmbd.sampler.SamplerConfig` fields.
    """
    spec = get_spec(name)
    own = {p.name for p in spec.params}
    return spec.factory(
        **{k: v for k, v in params.items() if k in own}, **{k: v for k, v in params.items() if k not in own}
    )


# Registry order is Table I's column order: each MBD reference baseline beside ours (run when named).
_SIGMA = MethodParam("sigma", DEFAULT_BASELINE_SIGMA, "constant proposal std > 0")
_REFERENCE_SIGMA = MethodParam("sigma", REFERENCE_SIGMA, "constant proposal std > 0")
_VP_PARAMS = (
    MethodParam("beta0", schedules.DEFAULT_BETA0, "VP first beta in (0, 1)"),
    MethodParam("beta1", schedules.DEFAULT_BETA1, "VP last beta in (0, 1)"),
)
register_method(
    MethodSpec(
        "cem",
        "CEM",
        cem,
        "tab:gray",
        (_SIGMA, MethodParam("elite_fraction", DEFAULT_ELITE_FRACTION, "elite fraction in (0, 1]")),
    )
)
register_method(
    MethodSpec("cem-ref", "CEM (MBD reference)", cem_ref, "tab:olive", (_REFERENCE_SIGMA,), default_column=False)
)
register_method(MethodSpec("mppi", "MPPI", mppi, "tab:orange", (_SIGMA,)))
register_method(
    MethodSpec("mppi-ref", "MPPI (MBD reference)", mppi_ref, "tab:brown", (_REFERENCE_SIGMA,), default_column=False)
)
register_method(MethodSpec("vp", "VP-MBD", vp_mbd, "tab:blue", _VP_PARAMS))
register_method(
    MethodSpec("vp-ref", "VP-MBD (MBD reference std)", vp_ref, "tab:cyan", _VP_PARAMS, default_column=False)
)
register_method(
    MethodSpec(
        "lp", "LP-MBD", lp_mbd, "tab:red", (MethodParam("sigma_max", schedules.DEFAULT_SIGMA_MAX, "LP top std > 0"),)
    )
)

METHODS = method_names()
"""The built-in method names (a snapshot; :func:`method_names` sees later registrations)."""

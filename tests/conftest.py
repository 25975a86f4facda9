"""Fixtures shared by several test files."""

import pytest

from alpmbd import methods as methods_lib
from alpmbd import schedules


def _flat(sigma: float = 0.5, **config) -> methods_lib.Method:
    """A dummy method: a constant std, softmax weights (MPPI under another name)."""
    schedule = schedules.make_schedule("constant", sigma=sigma)
    return methods_lib.Method("flat", schedule, methods_lib.SamplerConfig(**config))


@pytest.fixture
def flat_method():
    """A dummy registered method (constant std 0.5 under its own name, label and colour); unregistered after."""
    spec = methods_lib.MethodSpec(
        "flat", "Flat-Test", _flat, "tab:green", (methods_lib.MethodParam("sigma", 0.5, "constant std > 0"),)
    )
    methods_lib.register_method(spec)
    try:
        yield spec
    finally:
        methods_lib.unregister_method("flat")

"""Fixtures shared by several test files, and the session's JAX compilation cache."""

import os
import shutil
import tempfile

import jax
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


FAST_COMPILE = "--xla_cpu_use_fusion_emitters=false"
"""XLA's older CPU emitters: about a third less compile time (what ``table1`` compiles with); the tests are
mostly compiles of tiny programs."""


SLOW_FILES_FIRST = (
    "test_brax_tasks.py",
    "test_adaptive.py",
    "test_evaluate.py",
    "test_executor.py",
    "test_lookahead_oracle.py",
    "test_task_rewards.py",
    "test_random_tracks.py",
    "test_behaviour_pins.py",
    "test_traffic.py",
    "test_oracle.py",
)
"""The test files that take longest (60 to 260 s each on a 2-core CPU, 2026-12-25, ``--durations``), run first:
``make test`` hands each worker whole files (``--dist loadfile``), and the short ones left for the end let both
workers finish together."""


def pytest_collection_modifyitems(config, items):
    """The files of :data:`SLOW_FILES_FIRST` first, in its order; every file's tests keep their own order."""
    rank = {name: i for i, name in enumerate(SLOW_FILES_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


def pytest_addoption(parser):
    parser.addoption(
        "--record-machine-pins",
        action="store_true",
        help="write what the behaviour pins give on this CPU's vector instruction set into "
        "tests/machine_pins/<vector isa>/ "
        "(and skip their comparisons); only on code that reproduces the committed records on their own CPU",
    )


def pytest_configure(config):
    """XLA's faster-compiling CPU emitters, and one JAX compilation cache for the whole test session, shared by
    the xdist workers.

    Many tests compile the same programs (the same tiny training run, episode or Brax solve under
    another test's name); with the cache each is compiled once per session. The folder is new for each
    session (the workers inherit its path from the controller) and removed at the end, so a run never
    reads what an earlier run compiled.
    """
    flags = os.environ.get("XLA_FLAGS", "")
    if FAST_COMPILE not in flags:  # before any backend starts; the xdist workers inherit it
        os.environ["XLA_FLAGS"] = f"{flags} {FAST_COMPILE}".strip()
    if "ALPMBD_TEST_JAX_CACHE" not in os.environ:
        os.environ["ALPMBD_TEST_JAX_CACHE"] = tempfile.mkdtemp(prefix="alpmbd-jax-cache-")
        config._alpmbd_owns_jax_cache = True
    # as JAX's environment variables too, so that the processes the tests start (the CLI in a subprocess,
    # Ray's workers) use the same cache
    cache = {
        "jax_compilation_cache_dir": os.environ["ALPMBD_TEST_JAX_CACHE"],
        "jax_persistent_cache_min_compile_time_secs": 0.2,
        "jax_persistent_cache_min_entry_size_bytes": 0,
    }
    for name, value in cache.items():
        os.environ[name.upper()] = str(value)
        jax.config.update(name, value)


def pytest_unconfigure(config):
    if getattr(config, "_alpmbd_owns_jax_cache", False):
        shutil.rmtree(os.environ.pop("ALPMBD_TEST_JAX_CACHE"), ignore_errors=True)

"""Where a long command's independent units run: one after another in this process, or on a Ray cluster.

A *unit* is one piece of work whose result does not depend on any other: a Table I cell, a sweep
point, a training seed. :func:`run_units` runs a list of them and hands each finished result to the
caller's ``on_done`` **in this process**, which writes it through the same atomic writes as a serial
run, into the same folder. So a command interrupted on a cluster resumes locally, and the other way
round: the folder holds the same records whichever executor wrote them.

* ``local`` (the default): the units in order, in this process; a unit's exception propagates at once.
* ``ray``: every unit is a Ray task. ``address`` (else ``RAY_ADDRESS``) names an existing cluster;
  without one a local cluster of ``num_cpus`` CPUs is started (all cores by default) and shut down at
  the end. Each unit declares ``cores_per_unit`` CPUs, and its worker process is started with the
  matching thread settings (:func:`unit_environment`), so units do not oversubscribe a node.

  - A lost worker (killed, out of memory, a node gone) is a system failure: Ray runs the unit again,
    up to ``max_retries`` times.
  - A unit that raises fails once (exceptions are never retried). The other units still finish and
    are written, then the first failure is raised as the unit raised it (an
    :class:`~alpmbd.validation.InputError` stays one sentence).
  - Ctrl-C cancels what has not finished; everything finished is already written.

Ray is an optional extra (``pip install 'alpmbd[cluster]'``). The worker processes import
``alpmbd`` themselves: on a local cluster they use this environment; on a multi-node cluster
every node needs the same install (see the README's cluster section).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from typing import Any

from alpmbd import validation

EXECUTORS = ("local", "ray")
"""Accepted values of ``--executor``."""

INSTALL_HINT = "pip install 'alpmbd[cluster]'"
"""How to install Ray, as the refusal of ``--executor ray`` without it says."""


@dataclasses.dataclass(frozen=True)
class ExecutorConfig:
    """Where the units run (never part of a result: the same units give the same records either way).

    Attributes:
      kind: ``"local"`` or ``"ray"``.
      address: a Ray cluster's address (``ray`` only; default ``RAY_ADDRESS``, else a local cluster).
      cores_per_unit: CPUs each unit declares and its worker's JAX / MuJoCo threads, >= 1.
      max_retries: times a unit whose worker was lost is run again, >= 0.
      num_cpus: CPUs of a local cluster started here (None: every core), >= ``cores_per_unit``.
    """

    kind: str = "local"
    address: str | None = None
    cores_per_unit: int = 1
    max_retries: int = 3
    num_cpus: int | None = None

    def __post_init__(self) -> None:
        validation.check_choice("executor", self.kind, EXECUTORS)
        validation.check_int_at_least("cores_per_unit", self.cores_per_unit, 1)
        validation.check_int_at_least("max_retries", self.max_retries, 0)
        if self.num_cpus is not None:
            validation.check_int_at_least("num_cpus", self.num_cpus, self.cores_per_unit)
        if self.kind == "local" and self.address is not None:
            raise validation.InputError(f"--address {self.address} needs --executor ray (the units run locally).")

    def describe(self) -> dict:
        """What a run records of its executor (JSON): kind, address, cores per unit."""
        return {"kind": self.kind, "address": self.address, "cores_per_unit": self.cores_per_unit}


LOCAL = ExecutorConfig()
"""Every unit in this process, in order."""


@dataclasses.dataclass(frozen=True)
class Unit:
    """One independent piece of work.

    Attributes:
      name: what progress and errors call it (e.g. ``hopper/lp-seed0``).
      fn: a module-level function (a Ray worker imports it by name); its arguments are plain data
        and frozen configs.
      args: the positional arguments of ``fn``.
    """

    name: str
    fn: Callable[..., Any]
    args: tuple = ()


def unit_environment(cores: int) -> dict[str, str]:
    """Environment variables of a Ray worker that runs units of ``cores`` CPUs.

    JAX sees ``cores`` host devices (a command that shards samples over devices uses one per
    core; the driver's own device count is replaced); a unit of 1 core turns Eigen's
    multi-threading off; OpenMP / BLAS pools get ``cores``; ``ALPMBD_UNIT_CORES`` tells the unit
    (e.g. the MuJoCo rollout pool) how many threads to start.
    """
    from alpmbd import devices

    env = {"ALPMBD_UNIT_CORES": str(cores), "OMP_NUM_THREADS": str(cores), "OPENBLAS_NUM_THREADS": str(cores)}
    flags = devices.host_device_flags(cores, os.environ.get("XLA_FLAGS", ""))  # one host device per core
    if cores == 1 and "xla_cpu_multi_thread_eigen" not in flags:
        flags = f"{flags} --xla_cpu_multi_thread_eigen=false"
    env["XLA_FLAGS"] = flags
    return env


def unit_cores() -> int | None:
    """The cores this process's unit declared (``ALPMBD_UNIT_CORES``), or None outside a Ray unit."""
    value = os.environ.get("ALPMBD_UNIT_CORES")
    return int(value) if value and value.isdigit() and int(value) >= 1 else None


def import_ray():
    """The ``ray`` module, or one sentence saying how to install it."""
    try:
        import ray
    except ImportError:
        raise validation.InputError(f"--executor ray needs Ray, which is not installed: {INSTALL_HINT}.") from None
    return ray


def check_available(config: ExecutorConfig) -> None:
    """Refuse, before anything is written, an executor that cannot run here (Ray not installed)."""
    if config.kind == "ray":
        import_ray()


def run_units(units: Sequence[Unit], config: ExecutorConfig, on_done: Callable[[Unit, Any], None]) -> None:
    """Run ``units`` where ``config`` says; ``on_done(unit, result)`` is called here as each one finishes.

    Local units run in order and finish in order. Ray units finish in any order. Whatever the
    executor, ``on_done`` runs in this process, one call at a time.

    Raises:
      InputError: ``--executor ray`` without Ray installed (before any unit runs), or what a unit raised.
      Exception: the first exception a unit raised, once every other unit has finished.
    """
    if config.kind == "local":
        for unit in units:
            on_done(unit, unit.fn(*unit.args))
        return
    _run_on_ray(list(units), config, on_done)


def _call(fn: Callable[..., Any], args: tuple) -> Any:
    return fn(*args)


def _run_on_ray(units: list[Unit], config: ExecutorConfig, on_done: Callable[[Unit, Any], None]) -> None:
    ray = import_ray()
    if not units:
        return
    started = _connect(ray, config)
    try:
        remote = ray.remote(_call).options(
            num_cpus=config.cores_per_unit,
            max_retries=config.max_retries,
            retry_exceptions=False,
            runtime_env={"env_vars": unit_environment(config.cores_per_unit)},
        )
        pending = {remote.remote(unit.fn, unit.args): unit for unit in units}
        failures: list[tuple[Unit, BaseException]] = []
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    unit = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayTaskError as error:  # the unit raised: not retried
                        failures.append((unit, _cause(error)))
                        continue
                    except ray.exceptions.RayError as error:  # lost more often than max_retries allows
                        failures.append((unit, RuntimeError(f"unit {unit.name} was lost: {error}")))
                        continue
                    on_done(unit, result)
        except KeyboardInterrupt:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        if failures:
            unit, error = failures[0]
            if isinstance(error, validation.InputError | RuntimeError):
                raise error
            raise RuntimeError(f"unit {unit.name} failed: {type(error).__name__}: {error}") from error
    finally:
        if started:
            ray.shutdown()


def _cause(error: BaseException) -> BaseException:
    """The exception a unit raised, out of Ray's wrapper."""
    cause = getattr(error, "cause", None)
    return cause if isinstance(cause, BaseException) else error


def _connect(ray, config: ExecutorConfig) -> bool:
    """Join ``config.address`` (else ``RAY_ADDRESS``, else a new local cluster); True if this call started Ray."""
    if ray.is_initialized():
        return False
    address = config.address or os.environ.get("RAY_ADDRESS")
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=config.num_cpus or os.cpu_count(), include_dashboard=False, log_to_driver=False)
    return True


def add_executor_args(parser) -> None:
    """``--executor``, ``--address`` and ``--cores-per-unit`` on a command's parser."""
    parser.add_argument(
        "--executor",
        default="local",
        choices=EXECUTORS,
        help=f"where the units run: local (in this process, in order) or ray (a Ray cluster; {INSTALL_HINT}) [local]",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="the Ray cluster to join (--executor ray) [RAY_ADDRESS, else a local cluster of every core]",
    )
    parser.add_argument(
        "--cores-per-unit",
        dest="cores_per_unit",
        type=int,
        default=1,
        help="CPUs each unit declares, and its JAX / MuJoCo threads (--executor ray), >= 1 [1]",
    )


def executor_from_args(args) -> ExecutorConfig:
    """The :class:`ExecutorConfig` of parsed :func:`add_executor_args` options (checked, one sentence if bad)."""
    config = ExecutorConfig(kind=args.executor, address=args.address, cores_per_unit=args.cores_per_unit)
    check_available(config)
    return config

"""Devices: how many host devices XLA exposes, the mesh the samples are sharded over, their memory.

On a CPU, JAX sees one device unless ``XLA_FLAGS`` holds
``--xla_force_host_platform_device_count=K``; that flag is read once, when JAX initializes
its backends (the first ``jax.devices()``, array or compile), so it has to be set before.
``alpmbd table1 --devices K`` calls :func:`prepare_devices` in its entry function; a
benchmark that compares device counts starts one subprocess per count with
:func:`host_device_flags` in its environment. On machines whose default backend is a
GPU/TPU the flag is harmless (it only affects the CPU backend).

:func:`sample_mesh` is the 1-D mesh (axis :data:`SAMPLE_AXIS`) a batched reward shards its
sample axis over; :func:`available_bytes` is the memory a solve on that mesh may use.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from alpmbd import validation

if TYPE_CHECKING:
    from jax.sharding import Mesh

HOST_DEVICE_FLAG = "--xla_force_host_platform_device_count"
"""The XLA flag that sets the number of host (CPU) devices."""
SAMPLE_AXIS = "samples"
"""Name of the mesh axis the sample dimension is sharded over."""


def host_device_flags(num_devices: int, flags: str | None = None) -> str:
    """``XLA_FLAGS`` value that makes the CPU backend expose ``num_devices`` host devices.

    Put it in ``os.environ["XLA_FLAGS"]`` before JAX initializes its backends; an earlier
    ``--xla_force_host_platform_device_count`` in ``flags`` is replaced, other flags are kept.

    Raises:
      InputError: when ``num_devices`` is not an integer >= 1.
    """
    validation.check_int_at_least("devices", num_devices, 1)
    kept = [f for f in (flags or "").split() if not f.startswith(HOST_DEVICE_FLAG)]
    return " ".join([*kept, f"{HOST_DEVICE_FLAG}={int(num_devices)}"])


def prepare_devices(devices: int | None) -> None:
    """Before JAX starts its backends: expose ``devices`` host devices (default: one per CPU core).

    Sets ``XLA_FLAGS=--xla_force_host_platform_device_count=K`` (CPU only; harmless on
    machines whose default backend is a GPU/TPU). Does nothing once a backend is up, and
    nothing for ``devices=None`` when ``XLA_FLAGS`` already sets a count (the user chose).
    """
    try:  # private, but the only way to ask; pinned jax has it
        from jax._src import xla_bridge

        if xla_bridge.backends_are_initialized():
            return
    except (ImportError, AttributeError):
        pass  # then set the flag anyway: it is harmless once the backend is up
    flags = os.environ.get("XLA_FLAGS", "")
    if devices is None and HOST_DEVICE_FLAG in flags:
        return  # the user chose already
    count = devices if devices is not None else (os.cpu_count() or 1)
    os.environ["XLA_FLAGS"] = host_device_flags(count, flags)


def sample_mesh(num_devices: int | None = None) -> Mesh:
    """A 1-D mesh (axis :data:`SAMPLE_AXIS`) over the first ``num_devices`` of ``jax.devices()`` (all by default).

    Raises:
      InputError: when fewer devices are available than asked for.
    """
    import jax
    import numpy as np
    from jax.sharding import Mesh

    devices = jax.devices()
    if num_devices is None:
        num_devices = len(devices)
    validation.check_int_at_least("devices", num_devices, 1)
    if num_devices > len(devices):
        hint = (
            f" (on a CPU, set XLA_FLAGS={HOST_DEVICE_FLAG}=K before JAX starts)" if devices[0].platform == "cpu" else ""
        )
        raise validation.InputError(
            f"devices must be at most {len(devices)}, the {devices[0].platform} devices JAX sees, "
            f"got {num_devices}{hint}."
        )
    return Mesh(np.asarray(devices[: int(num_devices)]), (SAMPLE_AXIS,))


def available_bytes(mesh: Mesh) -> int | None:
    """Memory a solve on ``mesh`` may use, in bytes: host ``MemAvailable`` on CPU, summed device limits otherwise.

    None when unknown.
    """
    devices = list(mesh.devices.flat)
    if devices[0].platform == "cpu":
        try:
            with open("/proc/meminfo") as f:
                for line in f:
                    if line.startswith("MemAvailable:"):
                        return int(line.split()[1]) * 1024
        except OSError:
            pass
        try:
            return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError):
            return None
    limits = [(d.memory_stats() or {}).get("bytes_limit") for d in devices]
    return None if any(v is None for v in limits) else int(sum(limits))

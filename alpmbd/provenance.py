"""Where a result came from: the code revision, the library versions and the machine (recorded beside results)."""

from __future__ import annotations

import importlib.metadata
import os
import platform
import subprocess
from pathlib import Path

PACKAGES = ("alpmbd", "jax", "jaxlib", "flax", "optax", "numpy", "brax", "mujoco")
"""Distributions whose versions :func:`library_versions` records (those installed)."""


def code_revision() -> dict:
    """``{"commit": sha or None, "dirty": bool or None}`` of the git checkout holding this package.

    ``None`` when the package is not inside a git work tree (an installed wheel) or git is missing;
    ``dirty`` is True when tracked files differ from the commit.
    """
    root = Path(__file__).resolve().parent.parent
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        status = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": sha or None, "dirty": bool(status.strip())}


def portable_path(path: str | Path) -> str:
    """``path`` as a result records it: relative to the folder holding the ``alpmbd`` package (a
    checkout's root, so ``alpmbd/policies/alp-tracks``) or else to the working directory when it
    lies under one of them, else as given. A committed result then names no machine's folders."""
    p = Path(path)
    if not p.is_absolute():
        return p.as_posix()
    resolved = p.resolve()
    for root in (Path(__file__).resolve().parent.parent, Path.cwd().resolve()):
        try:
            return resolved.relative_to(root).as_posix()
        except ValueError:
            continue
    return p.as_posix()


def portable_ref(source: str | Path) -> str:
    """:func:`portable_path` of a folder, or of a book reference ``BOOK.jsonl#NAME`` (its book part)."""
    from alpmbd import records

    book, name = records.split_ref(source)
    return portable_path(book) + ("" if name is None else f"{records.REF_SEPARATOR}{name}")


def portable_paths(payload):
    """``payload`` (JSON-like) with every string naming an existing absolute path made :func:`portable_path`."""
    if isinstance(payload, dict):
        return {k: portable_paths(v) for k, v in payload.items()}
    if isinstance(payload, list | tuple):
        return [portable_paths(v) for v in payload]
    if isinstance(payload, str) and payload.startswith("/") and Path(payload).exists():
        return portable_path(payload)
    return payload


def library_versions() -> dict:
    """``{package: version}`` of the installed :data:`PACKAGES` plus ``python``."""
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return versions


X86_VECTOR_ISAS = (("avx512f", "avx512"), ("avx2", "avx2"), ("avx", "avx"))
"""``(/proc/cpuinfo flag, name)`` of the x86 vector instruction sets :func:`vector_isa` tells apart, widest first."""


def _cpuinfo() -> list[str]:
    try:
        return Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return []


def vector_isa(cpuinfo: list[str] | None = None) -> str:
    """The widest vector instruction set of this CPU, as ``ARCH-ISA`` (``x86_64-avx512``, ``x86_64-avx2``).

    XLA compiles for the CPU it runs on, and a wider vector unit sums in another order: the same program rounds
    differently in the last digits on ``x86_64-avx2`` and ``x86_64-avx512``, and a closed-loop episode drifts
    with it. ``cpuinfo`` is the lines of ``/proc/cpuinfo`` (read when None); on x86 without AVX the name ends in
    ``-sse``, and elsewhere (or without ``/proc/cpuinfo``) it is the architecture alone (``aarch64``, ``arm64``).
    """
    arch = platform.machine() or "unknown"
    lines = _cpuinfo() if cpuinfo is None else cpuinfo
    flags = next((set(line.split(":", 1)[1].split()) for line in lines if line.startswith("flags")), None)
    if flags is None:
        return arch
    name = next((name for flag, name in X86_VECTOR_ISAS if flag in flags), "sse")
    return f"{arch}-{name}"


def machine() -> dict:
    """The machine a result was made or assembled on.

    Returns ``{"os", "cpu", "logical_cores", "vector_isa"}``; the CPU model comes from ``/proc/cpuinfo`` where it
    names one, ``vector_isa`` is :func:`vector_isa`'s (what the last digits of a float result depend on).
    """
    lines = _cpuinfo()
    cpu = next(
        (line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")),
        platform.processor() or platform.machine(),
    )
    return {"os": platform.platform(), "cpu": cpu, "logical_cores": os.cpu_count(), "vector_isa": vector_isa(lines)}

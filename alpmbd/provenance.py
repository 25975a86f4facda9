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


def library_versions() -> dict:
    """``{package: version}`` of the installed :data:`PACKAGES` plus ``python``."""
    versions = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return versions


def machine() -> dict:
    """The machine a result was made or assembled on.

    Returns ``{"os", "cpu", "logical_cores"}``; the CPU model comes from ``/proc/cpuinfo`` where it names one.
    """
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"os": platform.platform(), "cpu": cpu, "logical_cores": os.cpu_count()}

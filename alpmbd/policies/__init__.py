"""Trained scheduler policies shipped with the package, and how to find them.

Each policy is a folder (``policy.npz`` + ``policy.json``, the training config and
learning curve beside them) that :func:`alpmbd.adaptive.load_policy` reads.
"""

from __future__ import annotations

from pathlib import Path

from alpmbd import validation

POLICY_ROOT = Path(__file__).resolve().parent
"""The folder holding the shipped policies."""

DEFAULT_POLICY = "alp-tracks"
"""The policy ``alpmbd table2``, ``generalize`` and ``demo`` load when none is given."""


def shipped_policies() -> tuple[str, ...]:
    """Names of the shipped policies (folders holding a ``policy.json``)."""
    return tuple(sorted(p.parent.name for p in POLICY_ROOT.glob("*/policy.json")))


def shipped_policy(name: str = DEFAULT_POLICY) -> Path:
    """The folder of the shipped policy ``name``; one sentence listing the names if unknown."""
    validation.check_choice("shipped policy", name, shipped_policies())
    return POLICY_ROOT / name


SHIPPED_POLICY = shipped_policy()
"""The folder of the default shipped policy."""

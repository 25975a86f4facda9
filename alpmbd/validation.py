"""Early, one-sentence input checks shared by the public API and the CLI.

Every check raises :class:`InputError` (a ``ValueError``) whose message names the bad
value and the allowed range. Checks are skipped for traced JAX values, so the same
functions can be called on the public entry points and inside ``jit`` without effect.
"""

from __future__ import annotations

import math
from typing import Any

import jax
import numpy as np


class InputError(ValueError):
    """Bad user input: the message is one sentence naming the value and the allowed range."""


def is_concrete(value: Any) -> bool:
    """True when ``value`` can be inspected now (not a tracer inside ``jit``/``vmap``)."""
    return not isinstance(value, jax.core.Tracer)


def _as_float_array(value: Any) -> np.ndarray | None:
    if not is_concrete(value):
        return None
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"expected a number, got {value!r}.") from None


def _show(arr: np.ndarray) -> str:
    return f"{arr.item():g}" if arr.size == 1 else np.array2string(arr, precision=4)


def check_int_at_least(name: str, value: Any, minimum: int) -> None:
    """Require an integer ``value >= minimum`` (skipped for traced values)."""
    arr = _as_float_array(value)
    if arr is None:
        return
    if arr.size != 1 or not math.isfinite(arr.item()) or arr.item() != int(arr.item()):
        raise InputError(f"{name} must be an integer >= {minimum}, got {_show(arr)}.")
    if arr.item() < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {int(arr.item())}.")


def check_positive(name: str, value: Any) -> None:
    """Require every element of ``value`` to be finite and > 0."""
    arr = _as_float_array(value)
    if arr is None:
        return
    if not (np.all(np.isfinite(arr)) and np.all(arr > 0)):
        raise InputError(f"{name} must be finite and > 0, got {_show(arr)}.")


def check_open_interval(name: str, value: Any, low: float, high: float) -> None:
    """Require every element of ``value`` to lie in the open interval ``(low, high)``."""
    arr = _as_float_array(value)
    if arr is None:
        return
    if not (np.all(np.isfinite(arr)) and np.all(arr > low) and np.all(arr < high)):
        raise InputError(f"{name} must lie in ({low:g}, {high:g}), got {_show(arr)}.")


def check_half_open_interval(name: str, value: Any, low: float, high: float) -> None:
    """Require every element of ``value`` to lie in ``(low, high]``."""
    arr = _as_float_array(value)
    if arr is None:
        return
    if not (np.all(np.isfinite(arr)) and np.all(arr > low) and np.all(arr <= high)):
        raise InputError(f"{name} must lie in ({low:g}, {high:g}], got {_show(arr)}.")


def check_choice(name: str, value: str, allowed: tuple[str, ...] | list[str]) -> None:
    """Require ``value`` to be one of ``allowed``."""
    if value not in allowed:
        raise InputError(f"{name} must be one of {', '.join(allowed)}; got {value!r}.")


def check_shape(name: str, shape: tuple[int, ...], expected: tuple[int | None, ...]) -> None:
    """Require ``shape`` to match ``expected`` (``None`` matches any length)."""
    ok = len(shape) == len(expected) and all(e is None or s == e for s, e in zip(shape, expected, strict=True))
    if not ok:
        want = "(" + ", ".join("any" if e is None else str(e) for e in expected) + ")"
        raise InputError(f"{name} must have shape {want}, got {tuple(shape)}.")


def check_bounds(name: str, low: Any, high: Any) -> None:
    """Require ``low < high`` element-wise (both finite)."""
    lo, hi = _as_float_array(low), _as_float_array(high)
    if lo is None or hi is None:
        return
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
        raise InputError(f"{name} need low < high element-wise (both finite), got low={_show(lo)}, high={_show(hi)}.")

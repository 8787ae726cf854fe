"""The playground's constructor arguments checked: each helper returns the value in its type or
raises ValueError naming the argument and what it must be."""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

__all__ = ["integer", "nonnegative", "number", "pair", "positive"]


def pair(name: str, value: Sequence[float]) -> tuple[float, float]:
    """``value`` as a finite (x, y) position (a start place or a spot centre)."""
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be an (x, y) pair of numbers, got {value!r}") from err
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return (x, y)


def integer(name: str, value: int, low: float = 1) -> int:
    """``value`` as an integer of at least ``low`` (bools refused)."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if not ok or value < low:
        bound = f" >= {low}" if math.isfinite(low) else ""
        raise ValueError(f"{name} must be an integer{bound}, got {value!r}")
    return int(value)


def number(name: str, value: float, low: float, strict: bool) -> float:
    """``value`` as a finite real above ``low`` (``strict``) or at least ``low``."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value < low or (strict and value == low):
        sign = ">" if strict else ">="
        raise ValueError(f"{name} must be a finite number {sign} {low}, got {value!r}")
    return float(value)


def positive(name: str, value: float) -> float:
    """``value`` as a finite real above 0 (a mass, a duration)."""
    return number(name, value, 0.0, strict=True)


def nonnegative(name: str, value: float) -> float:
    """``value`` as a finite real of at least 0 (a noise, a friction)."""
    return number(name, value, 0.0, strict=False)

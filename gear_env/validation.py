"""Argument checks shared by the public functions: clear errors naming the argument."""

from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["positive_number"]


def positive_number(name: str, value: Any) -> float:
    """``value`` as a float if it is a finite real number > 0, else ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if value <= 0:
        raise ValueError(f"{name} must be positive, got {value!r}")
    return float(value)

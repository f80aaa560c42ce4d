"""Argument checks shared by the public functions: clear errors naming the argument.

Every check raises :class:`InputError` (a :class:`ValueError`), so that callers and the
``spurgear`` command can tell a user's mistake from a programming error. Strings are
never taken for numbers: ``contact_ratio="1.9"`` is refused like ``duration="1"``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

__all__ = [
    "InputError",
    "integer",
    "mapping",
    "positive_number",
    "real_array",
    "real_number",
]


class InputError(ValueError):
    """A value a user gave is invalid; the message names the argument, file or key."""


def real_number(
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``value`` as a float if it is a finite real number within the bounds.

    Parameters
    ----------
    name : str
        The argument's name, used in the message.
    value : object
        What the caller gave. ``bool`` and strings are refused.
    low, high : float, optional
        Bounds; inclusive unless ``low_open`` / ``high_open``.

    Raises
    ------
    InputError
        If ``value`` is not a finite real number or lies outside the bounds.
    """
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high:g}")
    wanted = f"{name} must be a finite number" + (" " + " and ".join(parts) if parts else "")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{wanted}, got {value!r}")
    try:
        x = float(value)
    except OverflowError:
        raise InputError(f"{wanted}, got {value!r}") from None
    if (
        not math.isfinite(x)
        or (low is not None and (x <= low if low_open else x < low))
        or (high is not None and (x >= high if high_open else x > high))
    ):
        raise InputError(f"{wanted}, got {value!r}")
    return x


def positive_number(name: str, value: Any, high: float | None = None) -> float:
    """``value`` as a float if it is a finite real number > 0 (and <= ``high``)."""
    x = real_number(name, value, high=high)
    if x <= 0.0:
        raise InputError(f"{name} must be positive, got {value!r}")
    return x


def integer(
    name: str,
    value: Any,
    *,
    low: int | None = None,
    high: int | None = None,
    below: int | None = None,
) -> int:
    """``value`` as an int if it is an integer (not a bool, not a float) within the bounds.

    ``low`` and ``high`` are inclusive, ``below`` exclusive (an index into ``below``
    items). The message says which: "a positive integer", "an integer >= 2", "an integer
    in [0, 32)".
    """
    if below is not None:
        wanted = f"an integer in [{0 if low is None else low}, {below})"
    elif low is not None and high is not None:
        wanted = f"an integer in [{low}, {high}]"
    elif low == 1:
        wanted = "a positive integer"
    elif low is not None:
        wanted = f"an integer >= {low}"
    else:
        wanted = "an integer"
    ok = not isinstance(value, bool) and isinstance(value, numbers.Integral)
    if ok:
        n = int(value)
        ok = (
            (low is None or n >= low)
            and (high is None or n <= high)
            and (below is None or n < below)
        )
    if not ok:
        raise InputError(f"{name} must be {wanted}, got {value!r}")
    return int(value)


def real_array(name: str, value: Any) -> Any:
    """``value`` as a float64 numpy array if it holds real numbers (ints or floats), else
    :class:`InputError` naming its type (objects, strings, booleans)."""
    import numpy as np

    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise InputError(f"{name} must be an array of numbers: {exc}") from None
    if array.dtype.kind not in "iuf":
        raise InputError(f"{name} must be numbers, got an array of dtype {array.dtype}")
    return array.astype(np.float64, copy=False)


def mapping(name: str, value: Any) -> Mapping[str, Any]:
    """``value`` if it is a mapping with string keys (a dict), else :class:`InputError`."""
    if not isinstance(value, Mapping):
        raise InputError(f"{name} must be a mapping (dict), got {type(value).__name__}")
    bad = [k for k in value if not isinstance(k, str)]
    if bad:
        raise InputError(f"{name} keys must be strings, got {bad[0]!r}")
    return value

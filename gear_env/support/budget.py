"""Time budget: a request whose estimated run time is beyond reason is refused up front.

:func:`check_time` compares an estimate of a request's wall time (a measured cost per
unit of work times the units asked for) with the budget: ``GEAR_ENV_MAX_HOURS`` hours if
set, else 24 h. The estimates are deliberately low (the fastest case measured), so a
request that is refused would take at least that long; one that passes may take longer.
"""

from __future__ import annotations

import os

from gear_env.support.validation import InputError

__all__ = ["DEFAULT_HOURS", "WorkLimitError", "check_time", "describe_seconds", "time_budget"]

#: Hours one request may take unless ``GEAR_ENV_MAX_HOURS`` says otherwise.
DEFAULT_HOURS = 24.0


class WorkLimitError(InputError):
    """A request would run longer than the time budget (refused before any work)."""


def time_budget() -> float:
    """Seconds one request may take (``GEAR_ENV_MAX_HOURS``, default 24 h)."""
    raw = os.environ.get("GEAR_ENV_MAX_HOURS", "").strip()
    if not raw:
        return DEFAULT_HOURS * 3600.0
    try:
        hours = float(raw)
    except ValueError:
        raise InputError(f"GEAR_ENV_MAX_HOURS must be a number of hours, got {raw!r}") from None
    if not hours > 0:
        raise InputError(f"GEAR_ENV_MAX_HOURS must be positive, got {raw!r}")
    return hours * 3600.0


def describe_seconds(seconds: float) -> str:
    """A duration in the largest unit that keeps it readable (``3.2 h``, ``41 s``)."""
    units = (("years", 3.156e7, 3.156e7), ("days", 86400.0, 172800.0), ("h", 3600.0, 3600.0))
    for unit, scale, start in (*units, ("min", 60.0, 60.0)):
        if seconds >= start:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds:.2g} s"


def check_time(seconds: float, what: str, hint: str = "") -> float:
    """Raise :class:`WorkLimitError` if ``seconds`` exceeds :func:`time_budget`.

    Parameters
    ----------
    seconds : float
        Estimated wall time of the request, s (a lower bound).
    what : str
        The request in the user's words (for example ``"--episodes 1e12 of 6 policies"``).
    hint : str
        What to change, appended to the message.

    Returns
    -------
    float
        ``seconds``, for the caller to print when it is long.
    """
    budget = time_budget()
    if seconds > budget:
        message = (
            f"{what} would take at least {describe_seconds(seconds)}, more than the "
            f"{describe_seconds(budget)} one request may take (GEAR_ENV_MAX_HOURS)"
        )
        raise WorkLimitError(message + (f"; {hint}" if hint else ""))
    return seconds

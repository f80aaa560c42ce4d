"""Memory budget: a request that cannot fit is refused before it allocates.

:func:`check_memory` compares an estimate of the bytes a request needs with the budget:
the environment variable ``GEAR_ENV_MAX_MEMORY`` (bytes, or with a suffix K, M, G) if set,
else 80 % of the memory the kernel reports available now (``MemAvailable`` of
``/proc/meminfo``; ``sysconf`` elsewhere). The estimates are upper bounds written beside
the code that allocates (tests check them against ``tracemalloc``).
"""

from __future__ import annotations

import os
import re

from gear_env.support.validation import InputError

__all__ = ["MemoryLimitError", "check_memory", "memory_budget"]

#: Share of the available memory one request may take.
AVAILABLE_FRACTION = 0.8
_SUFFIX = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


class MemoryLimitError(InputError):
    """A request would need more memory than the budget (raised before allocating)."""


def _available() -> int:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - exotic platforms
        return 2**34


def memory_budget() -> int:
    """Bytes one request may allocate (``GEAR_ENV_MAX_MEMORY`` or 80 % of available)."""
    raw = os.environ.get("GEAR_ENV_MAX_MEMORY", "").strip()
    if raw:
        m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*([KMGT]?)i?B?", raw, flags=re.IGNORECASE)
        if m is None:
            raise InputError(
                f"GEAR_ENV_MAX_MEMORY must be bytes with an optional K/M/G/T suffix, got {raw!r}"
            )
        return int(float(m.group(1)) * _SUFFIX[m.group(2).upper()])
    return int(AVAILABLE_FRACTION * _available())


def _size(n: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def check_memory(nbytes: float, what: str, hint: str = "") -> None:
    """Raise :class:`MemoryLimitError` if ``nbytes`` exceeds :func:`memory_budget`.

    Parameters
    ----------
    nbytes : float
        Estimated peak bytes of the request.
    what : str
        The request in the user's words (for example ``"duration 2500 s at 570 Hz x 64"``).
    hint : str
        What to change, appended to the message.
    """
    budget = memory_budget()
    if nbytes > budget:
        message = (
            f"{what} needs about {_size(nbytes)} of memory, more than the "
            f"{_size(budget)} allowed (80% of available memory, or GEAR_ENV_MAX_MEMORY)"
        )
        raise MemoryLimitError(message + (f"; {hint}" if hint else ""))

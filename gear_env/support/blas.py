"""One BLAS thread for the small matrices of this package.

The model's matrices are 12 x 12 to 14 x 25: BLAS threads only add start-up cost there
(a cold 1 s simulation: 6 ms with two threads, 2 ms with one), and beside one process per
core they oversubscribe the machine. :func:`single_thread` limits BLAS for a block; the
controller is built once, so entering the block costs microseconds.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from functools import lru_cache
from typing import Any

__all__ = ["single_thread"]


@lru_cache(maxsize=1)
def _controller() -> Any:
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def single_thread() -> AbstractContextManager[Any]:
    """Context manager: BLAS (and OpenMP) limited to one thread inside the block."""
    return _controller().limit(limits=1)

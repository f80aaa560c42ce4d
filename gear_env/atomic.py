"""Atomic output directories: written whole, or not at all."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_directory"]


@contextmanager
def atomic_directory(target: Path, replace: bool = False) -> Iterator[Path]:
    """Yield a temporary sibling of ``target`` to write into; rename it into place at the end.

    An existing ``target`` is refused (``FileExistsError``, before any work) unless
    ``replace``; then the old directory is moved aside and removed only once the new one
    is in place. If the block raises, the temporary directory is removed and ``target``
    is left as it was.
    """
    target = Path(target)
    if target.exists() and not replace:
        raise FileExistsError(f"{target} exists; refusing to mix a new run into it")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    try:
        yield tmp
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            target.rename(old / target.name)
            tmp.rename(target)
            shutil.rmtree(old)
        else:
            tmp.rename(target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise

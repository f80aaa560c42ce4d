"""Figures: matplotlib on the headless Agg backend, saved reproducibly.

Every figure of the package goes through :func:`pyplot` (imported lazily, so that no
layer pays for matplotlib until it draws) and, where bytes must repeat run to run,
:func:`save_figure`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["pyplot", "save_figure"]


def pyplot() -> Any:
    """matplotlib.pyplot on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, dpi: int = 110) -> None:
    """Save a figure reproducibly (no software stamp) and close it."""
    fig.savefig(path, dpi=dpi, metadata={"Software": None})
    pyplot().close(fig)

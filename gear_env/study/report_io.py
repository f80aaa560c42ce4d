"""Shared pieces of the ``spurgear reproduce`` report: metric labels, CSV, Markdown, figures."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["METRICS", "md_table", "write_csv"]

#: Dynamic figures of the study, with labels and units for tables and plots.
METRICS: dict[str, tuple[str, str, float]] = {
    "y1_rms": ("RMS of dynamic y1", "um", 1e6),
    "y1_ptp": ("peak-to-peak of y1", "um", 1e6),
    "dte_ptp": ("peak-to-peak of DTE", "um", 1e6),
    "dynamic_factor": ("dynamic factor", "-", 1.0),
    **{f"y1_h{i}": (f"y1 at mesh harmonic {i}", "nm", 1e9) for i in range(1, 6)},
}


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """Write dict rows as CSV (floats as ``repr``, so every digit survives)."""
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})


def md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)

"""Heat maps of a sweep: any metric over any two swept axes.

On a grid, a cell is one pair of the two axes' values; on a random design, the points
are binned (``bins`` x ``bins`` equal cells over the axes' ranges). The other axes are
reduced in each cell by ``reduce`` (the worst case ``max`` by default, or ``min``,
``mean``); points the model refused (NaN) are left out, and a cell with none is blank.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gear_env.study.report_io import METRICS as METRIC_LABELS
from gear_env.study.sweep_design import CATEGORICAL, SweepSpec
from gear_env.study.sweep_run import sweep_schema
from gear_env.support.plotting import pyplot, save_figure
from gear_env.support.validation import InputError

__all__ = ["REDUCTIONS", "heatmap_grid", "plot_heatmap"]

REDUCTIONS = ("max", "min", "mean")
#: Units of the axes in the figures' labels.
AXIS_UNITS = {
    "contact_ratio": "-",
    "mesh_frequency": "Hz",
    "load_torque": "N m",
    "fault_size": "m",
    "backlash": "m",
    "tip_relief": "m",
}


def check_heatmap(
    spec: SweepSpec,
    x: str,
    y: str,
    metric: str,
    reduce: str = "max",
    columns: Sequence[str] | None = None,
) -> None:
    """Refuse a heat map the sweep cannot draw (checked before the sweep runs).

    ``columns``: the table's (default the columns the spec's results will have).
    """
    if columns is None:
        columns = sweep_schema(spec).names
    for name in (x, y):
        if name not in spec.names:
            raise InputError(f"{name!r} is not an axis of the sweep ({', '.join(spec.names)})")
        if name in CATEGORICAL:
            raise InputError(f"{name!r} names categories; a heat map needs numeric axes")
    if x == y:
        raise InputError("a heat map needs two different axes")
    if metric not in columns or metric in ("point", "error", *CATEGORICAL):
        raise InputError(f"{metric!r} is not a metric of the sweep")
    if reduce not in REDUCTIONS:
        raise InputError(f"reduce must be one of {', '.join(REDUCTIONS)}, got {reduce!r}")


def heatmap_grid(
    spec: SweepSpec,
    table: Any,
    x: str,
    y: str,
    metric: str,
    reduce: str = "max",
    bins: int = 40,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Cell edges along x and y and the reduced metric per cell (shape ny x nx).

    Parameters
    ----------
    spec : SweepSpec
    table : pyarrow.Table
        :func:`gear_env.study.sweep_run.read_sweep` of the sweep.
    x, y : str
        Two different numeric axes of the spec.
    metric : str
        A float column of the table (``y1_rms``, ``dynamic_factor``, ...).
    reduce : {"max", "min", "mean"}
    bins : int
        Cells per axis of a random design (>= 2).
    """
    check_heatmap(spec, x, y, metric, reduce, table.column_names)
    xs = np.asarray(table.column(x).to_numpy(), dtype=float)
    ys = np.asarray(table.column(y).to_numpy(), dtype=float)
    vs = np.asarray(table.column(metric).to_numpy(zero_copy_only=False), dtype=float)
    axes = {a.name: a for a in spec.axes}
    if spec.design == "grid":
        gx, gy = np.asarray(axes[x].grid(), float), np.asarray(axes[y].grid(), float)
        ix, iy = _index_in(gx, xs), _index_in(gy, ys)
        ex, ey = _edges(gx), _edges(gy)
    else:
        if bins < 2:
            raise InputError(f"bins must be at least 2, got {bins}")
        ex = _range_edges(axes[x], bins)
        ey = _range_edges(axes[y], bins)
        ix = np.clip(np.searchsorted(ex, xs, side="right") - 1, 0, len(ex) - 2)
        iy = np.clip(np.searchsorted(ey, ys, side="right") - 1, 0, len(ey) - 2)
    cells = np.full((len(ey) - 1, len(ex) - 1), np.nan)
    keep = np.isfinite(vs)
    flat = iy[keep] * (len(ex) - 1) + ix[keep]
    values = vs[keep]
    order = np.argsort(flat, kind="stable")
    flat, values = flat[order], values[order]
    starts = np.flatnonzero(np.r_[True, np.diff(flat) != 0]) if flat.size else np.array([], int)
    if flat.size:
        func = {"max": np.maximum, "min": np.minimum}.get(reduce)
        if func is not None:
            reduced = func.reduceat(values, starts)
        else:
            reduced = np.add.reduceat(values, starts) / np.diff(np.r_[starts, flat.size])
        cells.flat[flat[starts]] = reduced
    return ex, ey, cells


def _index_in(grid: NDArray[np.float64], values: NDArray[np.float64]) -> NDArray[np.intp]:
    order = np.argsort(grid)
    pos = np.searchsorted(grid[order], values)
    pos = np.clip(pos, 0, len(grid) - 1)
    return order[pos]


def _edges(values: NDArray[np.float64]) -> NDArray[np.float64]:
    v = np.sort(values)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.r_[v[0] - (mid[0] - v[0]), mid, v[-1] + (v[-1] - mid[-1])]


def _range_edges(axis: Any, bins: int) -> NDArray[np.float64]:
    if axis.values:
        return _edges(np.asarray(axis.values, float))
    low, high = float(axis.low), float(axis.high)
    if low == high:
        return np.array([low - 0.5, high + 0.5])
    return np.linspace(low, high, bins + 1)


def plot_heatmap(
    spec: SweepSpec,
    table: Any,
    x: str,
    y: str,
    metric: str,
    path: str | os.PathLike[str],
    reduce: str = "max",
    bins: int = 40,
) -> Path:
    """Draw :func:`heatmap_grid` to ``path`` (PNG; written to a temporary, then renamed)."""
    ex, ey, cells = heatmap_grid(spec, table, x, y, metric, reduce, bins)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    label, unit, scale = METRIC_LABELS.get(metric, (metric, "", 1.0))
    mesh = ax.pcolormesh(ex, ey, cells * scale, shading="flat", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=f"{label} [{unit}]" if unit else label)
    ax.set_xlabel(f"{x} [{AXIS_UNITS.get(x, 'SI')}]")
    ax.set_ylabel(f"{y} [{AXIS_UNITS.get(y, 'SI')}]")
    others = [n for n in spec.names if n not in (x, y)]
    title = f"{metric}, {spec.mode}, {spec.size} points"
    if others:
        title += f" ({reduce} over {', '.join(others)})"
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.png")
    save_figure(fig, tmp)
    os.replace(tmp, path)
    return path

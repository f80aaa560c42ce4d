"""The paper's contact-ratio study as data: stiffness tables, dynamic sweeps, resonances.

Everything here returns plain rows (lists of dicts) so the report can write them as CSV
and plot them; :func:`run_parallel` spreads a sweep over an executor (processes by
default, or Ray: :mod:`gear_env.study.executors`) with a progress bar.
Results do not depend on the number of processes: each task is a pure function of its
arguments and results are gathered in task order.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from gear_env.dynamics.simulation import simulate
from gear_env.model.gearbox import GearboxModel
from gear_env.model.params import GearboxParams
from gear_env.stiffness.registry import DEFAULT_N_HARMONICS, mesh_stiffness_model
from gear_env.study.executors import Executor, ProcessExecutor, progress_bar
from gear_env.study.paper import published_table
from gear_env.support.validation import InputError

__all__ = [
    "PRESETS",
    "SteadyTask",
    "TransientTask",
    "natural_frequencies",
    "preset",
    "run_parallel",
    "steady_metrics",
    "stiffness_table",
    "transient_metrics",
]

#: The two gearboxes of the study: the literal Table 1 and its balanced-load twin.
PRESETS = ("paper", "balanced")

T = TypeVar("T")
R = TypeVar("R")


def preset(name: str) -> GearboxParams:
    """``"paper"``: :meth:`GearboxParams.paper`; ``"balanced"``: its balanced load."""
    if name == "paper":
        return GearboxParams.paper()
    if name == "balanced":
        return GearboxParams.paper().balanced()
    raise InputError(f"preset must be one of {', '.join(PRESETS)}, got {name!r}")


def run_parallel(
    func: Callable[[T], R],
    tasks: Sequence[T],
    jobs: int | Executor,
    desc: str,
    quiet: bool = False,
) -> list[R]:
    """``[func(t) for t in tasks]`` on an executor, in task order, with a progress bar.

    ``jobs`` is an :class:`~gear_env.study.executors.Executor` (kept open), or a number
    of processes (a :class:`~gear_env.study.executors.ProcessExecutor` for this call).
    The bar (tqdm, on stderr) is shown only on a terminal and not when quiet.
    """
    with progress_bar(len(tasks), desc, "run", quiet) as bar:
        if isinstance(jobs, Executor):
            return jobs.map(func, tasks, bar.update)
        with ProcessExecutor(jobs) as pool:
            return pool.map(func, tasks, bar.update)


@dataclass(frozen=True)
class TransientTask:
    """One run of the paper's protocol: static start, ``duration`` s, last half measured."""

    preset: str
    contact_ratio: float
    mesh_frequency: float
    duration: float
    samples_per_mesh: int = 64


def transient_metrics(task: TransientTask) -> dict[str, Any]:
    """Metrics of one run of the paper's protocol (see :meth:`Simulation.metrics`), with
    its labels."""
    sim = simulate(
        preset(task.preset),
        contact_ratio=task.contact_ratio,
        mesh_frequency=task.mesh_frequency,
        duration=task.duration,
        samples_per_mesh=task.samples_per_mesh,
    )
    return {"preset": task.preset, **sim.metrics()}


@dataclass(frozen=True)
class SteadyTask:
    """One point of a steady-state sweep: the periodic orbit, two mesh periods."""

    preset: str
    contact_ratio: float
    mesh_frequency: float
    samples_per_mesh: int = 64


def steady_metrics(task: SteadyTask) -> dict[str, Any]:
    """Metrics on the periodic steady-state orbit (no transient, no settle time)."""
    sim = simulate(
        preset(task.preset),
        contact_ratio=task.contact_ratio,
        mesh_frequency=task.mesh_frequency,
        duration=2.0 / task.mesh_frequency,
        samples_per_mesh=task.samples_per_mesh,
        initial_state="periodic",
    )
    m = sim.metrics()
    keys = ("contact_ratio", "mesh_frequency", "y1_rms", "y1_ptp", "dte_ptp", "dynamic_factor")
    return {"preset": task.preset, **{k: m[k] for k in keys}}


def stiffness_table(
    params: GearboxParams,
    contact_ratios: Iterable[float],
    mesh_frequency: float,
    n_harmonics: int = DEFAULT_N_HARMONICS,
) -> list[dict[str, float]]:
    """The paper's Tables 2-3 beside the project's stiffness extremes.

    For each contact ratio: the extremes of k(t) of the rectangular wave (eq. 17
    generalised) and of its ``n_harmonics``-term Fourier series (eq. 18, continuous
    extremes over a period), the mean k_m, the paper's published min and max, and the
    relative differences (paper - Fourier) / Fourier. The model's extremes do not depend
    on the mesh frequency: k is a function of the phase t f_mesh only.
    """
    table = published_table(mesh_frequency)
    rows = []
    for eps in contact_ratios:
        rect = mesh_stiffness_model(params, eps, "rectangular")
        four = mesh_stiffness_model(params, eps, "fourier", n_harmonics)
        (r_min, r_max), (f_min, f_max) = rect.extremes(), four.extremes()
        p_min, p_max = table[round(eps, 4)]
        rows.append(
            {
                "contact_ratio": eps,
                "mesh_frequency": mesh_frequency,
                "mean": rect.mean,
                "rect_min": r_min,
                "rect_max": r_max,
                "fourier_min": f_min,
                "fourier_max": f_max,
                "paper_min": p_min,
                "paper_max": p_max,
                "rel_diff_min": (p_min - f_min) / f_min,
                "rel_diff_max": (p_max - f_max) / f_max,
            }
        )
    return rows


def natural_frequencies(params: GearboxParams, contact_ratio: float) -> NDArray[np.float64]:
    """Undamped natural frequencies |lambda| / 2 pi of the oscillatory modes, Hz.

    Eigenvalues of the time-averaged model A(k_m) with the rectangular wave's mean
    stiffness; real (overdamped) poles and the rigid-body pair are left out.
    """
    k_m = mesh_stiffness_model(params, contact_ratio).mean
    return GearboxModel(params).natural_frequencies(k_m)

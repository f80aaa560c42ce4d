"""The FE reference beside the potential-energy model: tables along the path of contact.

``single_pair_table``: one pair alone at nine positions along its path (the interior
points of ten equal steps from the start to the end of active contact): its stiffness
and the split of its compliance into each tooth's part and the local contact part, FE
in plane stress and plane strain, against :func:`pair_compliance` (``mesh="potential_energy"``)
and :func:`loaded_pair_compliance` (``mesh="potential_energy_wb"``).
``mesh_mean``: the mean of the mesh stiffness over one mesh period (every pair in contact
at each instant), by Gauss-Legendre points in each zone of constant pair count.
``convergence``: one position at two mesh refinements.
Positions in base pitches from the start of active contact; stiffness N/m, compliance
m/N.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace

import numpy as np

from gear_env.model.geometry import geometry
from gear_env.model.params import GearboxParams
from gear_env.stiffness.fem.elasticity import PLANE_STATES
from gear_env.stiffness.fem.reference import FESettings, PairResult, fe_pair
from gear_env.stiffness.loaded_mesh import loaded_pair_compliance, loaded_potential_energy_mesh
from gear_env.stiffness.potential_energy import (
    PairCompliance,
    pair_compliance,
    potential_energy_mesh,
)
from gear_env.support.validation import InputError, integer

__all__ = [
    "ConvergenceStudy",
    "MeanComparison",
    "convergence",
    "mesh_mean",
    "single_pair_positions",
    "single_pair_table",
]


def _run(args: tuple) -> PairResult:
    params, position, pairs, settings = args
    return fe_pair(params, position, pairs, PLANE_STATES, settings, beams=pairs == "single")


def _map(tasks: list[tuple], jobs: int) -> list[PairResult]:
    """:func:`fe_pair` on every task, in ``jobs`` processes (gmsh keeps one model per
    process)."""
    integer("jobs", jobs, low=1)
    if jobs == 1 or len(tasks) == 1:
        return [_run(t) for t in tasks]
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks))) as pool:
        return list(pool.map(_run, tasks))


def single_pair_positions(params: GearboxParams, points: int = 9) -> np.ndarray:
    """``points`` positions inside the path: eps i / (points + 1), i = 1..points."""
    integer("points", points, low=1)
    eps = geometry(params).contact_ratio
    return eps * np.arange(1, points + 1) / (points + 1)


def single_pair_table(
    params: GearboxParams,
    points: int = 9,
    settings: FESettings | None = None,
    jobs: int = 1,
) -> list[dict]:
    """One pair alone along its path, FE and potential energy side by side.

    Returns
    -------
    list of dict
        One row per position: ``position``, ``k_fe_stress``, ``k_fe_strain``, ``k_pe``,
        the pinion's and the gear's tooth compliance (``tooth1_*``, ``tooth2_*``) and the
        local contact compliance (``contact_*``) for fe_stress, fe_strain and pe; each
        tooth's beam (``beam1_*``, ``beam2_*``: the FE's tooth clamped across its root
        against the bending, shear and axial terms) and foundation (``foundation1_*``,
        ``foundation2_*``: the FE's tooth less its beam, against Sainsot's term), plane
        stress; the Hertzian half width ``half_width`` (m) and the FE's ``seconds``.
        The model at the operating load (``mesh="potential_energy_wb"``): ``k_wb``,
        ``tooth1_wb``, ``tooth2_wb`` (to the centre line), ``contact_wb`` (Weber and
        Banaschek's) and ``beam1_wb``, ``beam2_wb``.
    """
    settings = FESettings() if settings is None else settings
    u = single_pair_positions(params, points)
    results = _map([(params, float(x), "single", settings) for x in u], jobs)
    pe = pair_compliance(params, u)
    beam_pe = pe.bending + pe.shear + pe.axial
    teeth_pe = beam_pe + pe.foundation
    try:
        wb = loaded_pair_compliance(params, u)
    except InputError:  # a body the loaded model refuses: its columns are NaN
        nan = np.full(u.size, math.nan)
        wb = PairCompliance(nan, *(np.stack([nan, nan]) for _ in range(4)))
    beam_wb = wb.bending + wb.shear + wb.axial
    teeth_wb = beam_wb + wb.foundation
    rows = []
    for i, r in enumerate(results):
        row = {"position": float(u[i])}
        for state in PLANE_STATES:
            row[f"k_fe_{state}"] = r.stiffness[state]
        row["k_pe"] = float(pe.stiffness[i])
        row["k_wb"] = float(wb.stiffness[i])
        for state in PLANE_STATES:
            row[f"tooth1_fe_{state}"], row[f"tooth2_fe_{state}"] = r.tooth[state]
        row["tooth1_pe"], row["tooth2_pe"] = float(teeth_pe[0, i]), float(teeth_pe[1, i])
        row["tooth1_wb"], row["tooth2_wb"] = float(teeth_wb[0, i]), float(teeth_wb[1, i])
        for state in PLANE_STATES:
            row[f"contact_fe_{state}"] = r.contact[state]
        row["contact_pe"] = float(pe.hertz[i])
        row["contact_wb"] = float(wb.hertz[i])
        for t in range(2):
            row[f"beam{t + 1}_fe_stress"] = r.beam["stress"][t]
            row[f"beam{t + 1}_pe"] = float(beam_pe[t, i])
            row[f"beam{t + 1}_wb"] = float(beam_wb[t, i])
            row[f"foundation{t + 1}_fe_stress"] = r.tooth["stress"][t] - r.beam["stress"][t]
            row[f"foundation{t + 1}_pe"] = float(pe.foundation[t, i])
        row["half_width"] = r.half_widths[0]
        row["seconds"] = r.seconds
        rows.append(row)
    return rows


@dataclass(frozen=True)
class MeanComparison:
    """The mesh stiffness's mean over one period, N/m.

    Attributes
    ----------
    fe : dict
        ``{state: mean}`` of the FE by the Gauss points (the pairs coupled).
    fe_parallel : dict
        The same with the pairs in parallel (:attr:`PairResult.parallel`).
    pe_points : float
        The potential-energy curve by the same points (shows the rule's error).
    pe : float
        The potential-energy curve's exact mean.
    rows : list of dict
        ``phase``, ``pairs``, ``k_fe_stress``, ``k_fe_strain``, ``k_fe_parallel_stress``,
        ``k_fe_parallel_strain``, ``k_pe``, ``k_wb`` at each point.
    wb_points, wb : float
        The same two of the model at the operating load (``mesh="potential_energy_wb"``).
    """

    fe: dict
    fe_parallel: dict
    pe_points: float
    pe: float
    rows: list
    wb_points: float = math.nan
    wb: float = math.nan


def _zones(eps: float) -> list[tuple[float, float]]:
    """Phase intervals of one mesh period with a constant number of pairs."""
    frac = eps - math.floor(eps)
    if frac < 1e-9 or frac > 1.0 - 1e-9:
        return [(0.0, 1.0)]
    return [(0.0, frac), (frac, 1.0)]


def mesh_mean(
    params: GearboxParams,
    points_per_zone: int = 4,
    settings: FESettings | None = None,
    jobs: int = 1,
) -> MeanComparison:
    """Mean mesh stiffness over a period, FE and potential energy (Gauss-Legendre rule)."""
    integer("points_per_zone", points_per_zone, low=1)
    settings = FESettings() if settings is None else settings
    eps = geometry(params).contact_ratio
    x, w = np.polynomial.legendre.leggauss(points_per_zone)
    phases, weights = [], []
    for lo, hi in _zones(eps):
        phases += list(lo + (hi - lo) * (x + 1.0) / 2.0)
        weights += list((hi - lo) * w / 2.0)
    results = _map([(params, float(p), "mesh", settings) for p in phases], jobs)
    mesh = potential_energy_mesh(params)
    k_pe = mesh.at_phase(np.array(phases))
    try:
        loaded = loaded_potential_energy_mesh(params)
        k_wb, wb_mean = loaded.at_phase(np.array(phases)), loaded.mean
    except InputError:  # a body the loaded model refuses: NaN
        k_wb, wb_mean = np.full(len(phases), math.nan), math.nan
    rows = [
        {
            "phase": float(p),
            "pairs": len(r.positions),
            **{f"k_fe_{s}": r.stiffness[s] for s in PLANE_STATES},
            **{f"k_fe_parallel_{s}": r.parallel[s] for s in PLANE_STATES},
            "k_pe": float(k),
            "k_wb": float(kw),
        }
        for p, r, k, kw in zip(phases, results, k_pe, k_wb, strict=True)
    ]
    wts = np.array(weights)
    fe = {s: float(wts @ np.array([r.stiffness[s] for r in results])) for s in PLANE_STATES}
    par = {s: float(wts @ np.array([r.parallel[s] for r in results])) for s in PLANE_STATES}
    return MeanComparison(
        fe=fe,
        fe_parallel=par,
        pe_points=float(wts @ k_pe),
        pe=mesh.mean,
        rows=rows,
        wb_points=float(wts @ k_wb),
        wb=wb_mean,
    )


@dataclass(frozen=True)
class ConvergenceStudy:
    """One position at mesh refinements ``refines``: ``stiffness[state]`` per refinement,
    ``dofs`` (pinion, gear) per refinement, and ``change[state]``, the relative change
    of the last refinement against the one before."""

    position: float
    refines: tuple[float, ...]
    stiffness: dict
    dofs: list
    change: dict


def convergence(
    params: GearboxParams,
    position: float | None = None,
    refines: Sequence[float] = (1.0, 2.0),
    settings: FESettings | None = None,
    jobs: int = 1,
) -> ConvergenceStudy:
    """The single-pair FE at ``position`` (default the middle of the path) under mesh
    refinement: every element size divided by each of ``refines``."""
    settings = FESettings() if settings is None else settings
    if len(refines) < 2:
        raise InputError("a convergence study needs at least two refinements")
    if position is None:
        position = geometry(params).contact_ratio / 2.0
    tasks = [(params, position, "single", replace(settings, refine=r)) for r in refines]
    results = _map(tasks, jobs)
    stiffness = {s: [r.stiffness[s] for r in results] for s in PLANE_STATES}
    change = {s: abs(v[-1] / v[-2] - 1.0) for s, v in stiffness.items()}
    return ConvergenceStudy(
        position=float(position),
        refines=tuple(float(r) for r in refines),
        stiffness=stiffness,
        dofs=[r.dofs for r in results],
        change=change,
    )

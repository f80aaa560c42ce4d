"""The contact-ratio study with the stiffness computed from the geometry.

The seed changes the contact ratio by changing the addendum but keeps k_min and k_max
fixed. Here each contact ratio gets its own tooth geometry, equal addenda h_a with the
dedendum h_a + 0.25 (the standard 0.25-module tip clearance, so that longer addenda stay
feasible), and its own potential-energy mesh stiffness
(:func:`gear_env.stiffness.potential_energy.potential_energy_mesh`). Used by ``spurgear
reproduce`` (section "With stiffness from the geometry").
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gear_env.dynamics.simulation import simulate
from gear_env.model.geometry import TIP_CLEARANCE, equal_addenda, max_contact_ratio
from gear_env.model.params import GearboxParams
from gear_env.stiffness.faults import ToothFault
from gear_env.stiffness.potential_energy import (
    pair_compliance,
    path_of_contact,
    potential_energy_mesh,
)
from gear_env.study.sweeps import preset

__all__ = [
    "TIP_CLEARANCE",
    "GeometricTask",
    "curve_tables",
    "geometric_contact_ratios",
    "geometric_steady_metrics",
    "geometry_for_contact_ratio",
    "stiffness_sweep",
]

#: The sweep stops this far below the tip-interference limit of the contact ratio.
_LIMIT_MARGIN = 1e-3


def geometry_for_contact_ratio(
    params: GearboxParams, contact_ratio: float, clearance: float = TIP_CLEARANCE
) -> GearboxParams:
    """``params`` with the equal addenda that give ``contact_ratio``, dedendum h_a + clearance.

    Raises
    ------
    ValueError
        If the contact ratio is out of reach (tip interference) or the geometry is
        infeasible (pointed tooth).
    """
    out = equal_addenda(params, contact_ratio, clearance)
    potential_energy_mesh(out)  # checks the geometry and the bores
    return out


def geometric_contact_ratios(params: GearboxParams, n: int = 100) -> list[float]:
    """``n`` contact ratios from the params' own to just below tip interference."""
    low = potential_energy_mesh(params).contact_ratio
    high = max_contact_ratio(params)[0] - _LIMIT_MARGIN
    return [float(x) for x in np.linspace(low, high, n)]


def stiffness_sweep(
    params: GearboxParams, contact_ratios: Iterable[float], n_harmonics: int = 5
) -> list[dict[str, float]]:
    """Potential-energy stiffness figures against the contact ratio.

    Returns
    -------
    list of dict
        Per contact ratio: ``addendum_coefficient``, ``dedendum_coefficient``, mesh
        ``k_min``, ``k_max``, ``k_mean`` (N/m), the single-pair extremes
        ``pair_k_min``, ``pair_k_max`` (N/m) and the amplitudes ``k_h1`` ..
        ``k_h{n}`` of the mesh harmonics (N/m).
    """
    rows = []
    for eps in contact_ratios:
        geo = geometry_for_contact_ratio(params, float(eps))
        mesh = potential_energy_mesh(geo)
        pair = pair_compliance(geo, np.linspace(0.0, mesh.contact_ratio, 257)).stiffness
        row = {
            "contact_ratio": float(mesh.contact_ratio),
            "addendum_coefficient": geo.pinion_addendum_coefficient,
            "dedendum_coefficient": geo.dedendum_coefficient,
            "k_min": mesh.k_min,
            "k_max": mesh.k_max,
            "k_mean": mesh.mean,
            "pair_k_min": float(pair.min()),
            "pair_k_max": float(pair.max()),
        }
        for i, a in enumerate(mesh.harmonic_amplitudes(n_harmonics), start=1):
            row[f"k_h{i}"] = float(a)
        rows.append(row)
    return rows


@dataclass(frozen=True)
class GeometricTask:
    """One steady-state point with the geometric stiffness (balanced preset)."""

    contact_ratio: float
    mesh_frequency: float
    samples_per_mesh: int = 64


def geometric_steady_metrics(task: GeometricTask) -> dict[str, Any]:
    """Metrics on the periodic orbit with the potential-energy stiffness of the geometry."""
    params = geometry_for_contact_ratio(preset("balanced"), task.contact_ratio)
    sim = simulate(
        params,
        mesh_frequency=task.mesh_frequency,
        duration=2.0 / task.mesh_frequency,
        samples_per_mesh=task.samples_per_mesh,
        mesh="potential_energy",
        initial_state="periodic",
    )
    m = sim.metrics()
    keys = ("contact_ratio", "mesh_frequency", "y1_rms", "y1_ptp", "dte_ptp", "dynamic_factor")
    out = {k: m[k] for k in keys}
    out["requested_contact_ratio"] = task.contact_ratio
    if not math.isclose(out["contact_ratio"], task.contact_ratio, rel_tol=0, abs_tol=1e-9):
        raise RuntimeError(f"geometry gave eps {out['contact_ratio']}, asked {task.contact_ratio}")
    return out


def curve_tables(
    params: GearboxParams, fault: ToothFault | None = None, points_per_mesh: int = 200
) -> tuple[list[dict[str, float]], list[dict[str, float]]]:
    """Tables of the potential-energy stiffness of one geometry (``spurgear stiffness``).

    Returns
    -------
    mesh_rows : list of dict
        ``phase`` (mesh periods) and ``k`` (N/m) over one period of the model, at
        ``points_per_mesh`` points per mesh period.
    pair_rows : list of dict
        Along the path of contact (``position``, base pitches from its start): the contact
        radii on the pinion and the gear (m), every compliance term of one pair (m/N;
        the pinion tooth with the fault) and the pair stiffness ``k_pair`` (N/m).
    """
    mesh = potential_energy_mesh(params, fault)
    phase = np.arange(points_per_mesh * mesh.period) / points_per_mesh
    mesh_rows = [
        {"phase": float(x), "k": float(k)}
        for x, k in zip(phase, mesh.at_phase(phase), strict=True)
    ]
    u = np.linspace(0.0, mesh.contact_ratio, 201)
    comp = pair_compliance(params, u, fault)
    start, pitch, line = path_of_contact(params)
    r1 = np.hypot(params.base_radius_pinion, start + u * pitch)
    r2 = np.hypot(params.base_radius_gear, line - start - u * pitch)
    pair_rows = []
    for i in range(u.size):
        row = {"position": float(u[i]), "pinion_radius": float(r1[i]), "gear_radius": float(r2[i])}
        row["hertz"] = float(comp.hertz[i])
        for term in ("bending", "shear", "axial", "foundation"):
            row[f"pinion_{term}"] = float(getattr(comp, term)[0, i])
            row[f"gear_{term}"] = float(getattr(comp, term)[1, i])
        row["k_pair"] = float(comp.stiffness[i])
        pair_rows.append(row)
    return mesh_rows, pair_rows

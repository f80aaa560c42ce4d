"""The contact-ratio study with the stiffness computed from the geometry.

The paper changes the contact ratio by changing the addendum but keeps k_min and k_max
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
from gear_env.model.geometry import TIP_CLEARANCE, equal_addenda
from gear_env.model.params import GearboxParams
from gear_env.stiffness.faults import ToothFault
from gear_env.stiffness.potential_energy import (
    MESH_ROOTS,
    pair_compliance,
    path_of_contact,
    potential_energy_mesh,
    reachable_contact_ratio,
)
from gear_env.study.paper_runs import preset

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
    params: GearboxParams,
    contact_ratio: float,
    clearance: float = TIP_CLEARANCE,
    mesh: str = "potential_energy",
) -> GearboxParams:
    """``params`` with the equal addenda that give ``contact_ratio``, dedendum h_a + clearance.

    Raises
    ------
    ValueError
        If the contact ratio is out of reach (tip interference, or with the generated
        root of ``mesh="potential_energy"`` the teeth meeting off the involute) or the
        geometry is infeasible (pointed tooth).
    """
    out = equal_addenda(params, contact_ratio, clearance)
    potential_energy_mesh(out, root=MESH_ROOTS[mesh])  # checks the teeth and the bores
    return out


def geometric_contact_ratios(
    params: GearboxParams, n: int = 100, mesh: str = "potential_energy"
) -> list[float]:
    """``n`` contact ratios from the params' own to just below the reach of ``mesh``
    (:func:`gear_env.stiffness.potential_energy.reachable_contact_ratio`)."""
    low = potential_energy_mesh(params, root=MESH_ROOTS[mesh]).contact_ratio
    high = reachable_contact_ratio(params, mesh) - _LIMIT_MARGIN
    return [float(x) for x in np.linspace(low, high, n)]


def stiffness_sweep(
    params: GearboxParams,
    contact_ratios: Iterable[float],
    n_harmonics: int = 5,
    mesh: str = "potential_energy",
) -> list[dict[str, float]]:
    """Potential-energy stiffness figures against the contact ratio.

    Returns
    -------
    list of dict
        Per contact ratio: ``addendum_coefficient``, ``dedendum_coefficient``, the
        rack's ``rack_tip_radius_coefficient``, mesh ``k_min``, ``k_max``, ``k_mean``
        (N/m), the single-pair extremes ``pair_k_min``, ``pair_k_max`` (N/m) and the
        amplitudes ``k_h1`` .. ``k_h{n}`` of the mesh harmonics (N/m).
    """
    rows = []
    root = MESH_ROOTS[mesh]
    for eps in contact_ratios:
        geo = geometry_for_contact_ratio(params, float(eps), mesh=mesh)
        model = potential_energy_mesh(geo, root=root)
        u = np.linspace(0.0, model.contact_ratio, 257)
        pair = pair_compliance(geo, u, root=root).stiffness
        row = {
            "contact_ratio": float(model.contact_ratio),
            "addendum_coefficient": geo.pinion_addendum_coefficient,
            "dedendum_coefficient": geo.dedendum_coefficient,
            "rack_tip_radius_coefficient": geo.rack_tip_radius_coefficient,
            "k_min": model.k_min,
            "k_max": model.k_max,
            "k_mean": model.mean,
            "pair_k_min": float(pair.min()),
            "pair_k_max": float(pair.max()),
        }
        for i, a in enumerate(model.harmonic_amplitudes(n_harmonics), start=1):
            row[f"k_h{i}"] = float(a)
        rows.append(row)
    return rows


@dataclass(frozen=True)
class GeometricTask:
    """One steady-state point with the geometric stiffness (balanced preset)."""

    contact_ratio: float
    mesh_frequency: float
    samples_per_mesh: int = 64
    mesh: str = "potential_energy"


def geometric_steady_metrics(task: GeometricTask) -> dict[str, Any]:
    """Metrics on the periodic orbit with the potential-energy stiffness of the geometry."""
    params = geometry_for_contact_ratio(preset("balanced"), task.contact_ratio, mesh=task.mesh)
    sim = simulate(
        params,
        mesh_frequency=task.mesh_frequency,
        duration=2.0 / task.mesh_frequency,
        samples_per_mesh=task.samples_per_mesh,
        mesh=task.mesh,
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
    params: GearboxParams,
    fault: ToothFault | None = None,
    points_per_mesh: int = 200,
    root: str = "generated",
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
    mesh = potential_energy_mesh(params, fault, root=root)
    phase = np.arange(points_per_mesh * mesh.period) / points_per_mesh
    mesh_rows = [
        {"phase": float(x), "k": float(k)}
        for x, k in zip(phase, mesh.at_phase(phase), strict=True)
    ]
    u = np.linspace(0.0, mesh.contact_ratio, 201)
    comp = pair_compliance(params, u, fault, root=root)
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

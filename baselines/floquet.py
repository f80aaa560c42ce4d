"""Floquet analysis of the exact periodic system: multipliers and a stability chart.

The one-mesh-period map P of the exact propagator (piecewise-constant stiffness, exact
matrix exponentials) is the monodromy matrix of x' = A(k(t)) x: its eigenvalues are the
Floquet multipliers. The rigid rotation contributes multipliers at 1 (a double one
without load damping); every other multiplier inside the unit circle means the
periodic orbit is asymptotically stable, one outside a parametric resonance.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gear_env.dynamics.propagation import period_maps
from gear_env.model.gearbox import GearboxModel
from gear_env.model.params import GearboxParams
from gear_env.stiffness.registry import mesh_stiffness_model

__all__ = ["elastic_spectral_radius", "floquet_multipliers", "stability_chart"]


def floquet_multipliers(
    params: GearboxParams,
    contact_ratio: float,
    mesh_frequency: float,
    samples_per_mesh: int = 16,
) -> NDArray[np.complex128]:
    """Eigenvalues of the exact one-period map, sorted by decreasing modulus."""
    model = GearboxModel(params)
    mesh = mesh_stiffness_model(params, contact_ratio)
    maps = period_maps(model, mesh, float(mesh_frequency), samples_per_mesh, 1)
    mult = np.linalg.eigvals(maps.cum_state[-1])
    return mult[np.argsort(-np.abs(mult))]


def elastic_spectral_radius(
    params: GearboxParams,
    contact_ratio: float,
    mesh_frequency: float,
    include_couplings: bool = False,
) -> float:
    """Largest multiplier modulus of the elastic motion.

    Removed first: the rigid rotation's two multipliers, known from its own map ((r, 0)
    is a fixed vector; (0, r) decays by exp(-T c_L r_b^2 / r^T M r), 1 without load
    damping), and unless ``include_couplings`` the couplings' two slow creep modes,
    exp(-T k_c / c_c) (an 11 s time constant that would otherwise hide everything at
    0.9998). A value >= 1 marks a parametric resonance.
    """
    model = GearboxModel(params)
    mult = list(floquet_multipliers(params, contact_ratio, mesh_frequency))
    r = model.rigid_body_mode
    period = 1.0 / mesh_frequency
    decay = np.exp(-params.load_damping * r[-1] ** 2 / float(r @ model.mass_matrix @ r) * period)
    targets = [1.0, decay]
    if not include_couplings:
        creep = np.exp(-params.coupling_stiffness / params.coupling_damping * period)
        targets += [creep, creep]
    for target in targets:
        mult.pop(int(np.argmin([abs(m - target) for m in mult])))
    return float(max(abs(m) for m in mult))


def stability_chart(
    params: GearboxParams, contact_ratios: Sequence[float], mesh_frequencies: Sequence[float]
) -> NDArray[np.float64]:
    """Elastic spectral radius over (mesh frequency, contact ratio), shape (n_f, n_eps)."""
    return np.array(
        [[elastic_spectral_radius(params, e, f) for e in contact_ratios] for f in mesh_frequencies]
    )

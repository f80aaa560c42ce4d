"""Mesh stiffness from the geometry at the operating load: ``mesh="potential_energy_wb"``.

The potential-energy model of :mod:`gear_env.stiffness.potential_energy` with two
changes, both found by the finite-element reference (:mod:`gear_env.stiffness.fem`;
docs/model.md, "A potential-energy model checked by the FE"):

- **The local contact term is Weber and Banaschek's** (1953): each tooth's half-plane
  approach from the contact to its centre line along the line of action, under the
  Hertzian strip of the pair's share of the mesh force
  (:func:`gear_env.stiffness.local_contact.weber_banaschek`, plane stress). It depends on
  the load through the strip's half width a (a ~ sqrt(F)); Yang and Lin's constant
  4 (1 - nu^2) / (pi E L) is about five times too stiff.
- **Each tooth's beam ends where the line of action crosses its centre line**, the point
  the contact term's depth reaches (and where Sainsot's foundation term already puts
  the load). By the unit-load theorem the displacement of that point along the line of
  action is the beam integral from the root section up to it: a force's section
  resultants depend only on its line of action, so below that point the mesh force and
  a unit force there act alike, and above it one of them is zero. The model of release
  0.3 integrated up to the contact point, counting the material between the two twice
  (once as beam, once as contact), which made the tooth 17-90 % too soft.

Both teeth's terms are otherwise the same (bending, shear, axial compression and
Sainsot, Velex and Duverger's fillet-foundation fit, times the FE-calibrated factor of
:mod:`gear_env.stiffness.thin_rim` on a body with r_f / r_bore below 2), and the pairs in
contact act in parallel. The curve is evaluated at the operating load: the mesh force
F = M_1 / r_b1 (:func:`mesh_force`) shared by the pairs in contact in proportion to their
stiffness (a fixed point, solved per instant). It is the secant stiffness there (force
over approach at that load, as the FE measures it); the tangent stiffness of small
vibrations about it is higher by 2 / (pi E L) of compliance per pair (half of the
contact term's d(ln a)/d(ln F) = 1/2 for each tooth), about 3 % of the pair stiffness of
the seed's teeth. Lengths in m, forces in N, stiffness in N/m.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gear_env.model.geometry import geometry
from gear_env.model.params import GearboxParams
from gear_env.stiffness.faults import ToothFault
from gear_env.stiffness.local_contact import contact_half_width, weber_banaschek
from gear_env.stiffness.potential_energy import (
    DEFAULT_NODES_PER_PITCH,
    PairCompliance,
    PotentialEnergyMeshStiffness,
    ToothProfile,
    assemble_curve,
    check_teeth,
    contact_path,
    curve_breaks,
    foundation_lever,
    geometry_key,
    path_of_contact,
    teeth_for_contact_ratio,
    tooth_compliance,
    tooth_profiles,
)
from gear_env.stiffness.potential_energy import clear_cache as clear_pe_cache
from gear_env.stiffness.thin_rim import MIN_RIM_RATIO, RIM_REFERENCE_RATIO, rim_factor
from gear_env.support.validation import InputError, real_number

__all__ = [
    "MESH_NAME",
    "MIN_BORE_RATIO",
    "PLANE_STATE",
    "build_potential_energy_wb",
    "check_bores",
    "clear_cache",
    "loaded_pair_compliance",
    "loaded_potential_energy_mesh",
    "mesh_force",
]

#: The registered name of this model.
MESH_NAME = "potential_energy_wb"
#: The plane state of the contact term: the beam terms are E and G = E / (2 (1 + nu)),
#: and Sainsot's fit agrees with the plane-stress FE (docs/model.md).
PLANE_STATE = "stress"
#: Least r_f / r_bore of either gear: the thinnest body of the FE calibration of the
#: thin-rim factor (:mod:`gear_env.stiffness.thin_rim`). Below
#: :data:`~gear_env.stiffness.thin_rim.RIM_REFERENCE_RATIO` (2) the FE finds Sainsot's
#: fit, made on solid bodies, too compliant (the foundation at r_f / r_bore = 1.15 is
#: 0.46-0.84 of the fit's), and the model multiplies it by the calibrated factor.
MIN_BORE_RATIO = MIN_RIM_RATIO
#: The tooth terms of :class:`PairCompliance`.
_TERMS = ("bending", "shear", "axial", "foundation")
#: Relative change of the load shares that ends the fixed point.
_SHARE_TOLERANCE = 1e-12
#: At most this many rounds of the fixed point (it contracts by about 0.03 a round).
_SHARE_ROUNDS = 50


def mesh_force(params: GearboxParams) -> float:
    """The nominal mesh force M_1 / r_b1 along the line of action, N."""
    return params.motor_torque / geometry(params).base_radius[0]


def check_bores(params: GearboxParams) -> None:
    """Refuse bodies the loaded model does not describe: besides the potential-energy
    model's checks, r_f / r_bore below :data:`MIN_BORE_RATIO` for either gear."""
    check_teeth(params, "generated")
    for profile, name in zip(tooth_profiles(params), ("pinion", "gear"), strict=True):
        ratio = profile.root_radius / profile.bore_radius
        rim = (profile.root_radius - profile.bore_radius) * 1e3
        if ratio < MIN_BORE_RATIO:
            raise InputError(
                f"mesh={MESH_NAME!r}: {name} r_f / r_bore = {ratio:.3f} is below "
                f"{MIN_BORE_RATIO} (a body that ends {rim:.2f} mm "
                "under the root): below the thinnest body of the FE calibration of the "
                f"thin-rim foundation (docs/model.md); {name}_bore_radius at most "
                f"{profile.root_radius / MIN_BORE_RATIO * 1e3:.2f} mm"
            )


def _depths(profile: ToothProfile, tau_c: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance from the contact to the centre line along the line of action, m."""
    _, h_c, _ = profile.involute(tau_c)
    return h_c / np.cos(tau_c - profile.base_half_angle)


def _teeth(
    params: GearboxParams, u: NDArray[np.float64], fault: ToothFault | None
) -> tuple[list[dict], NDArray[np.float64], tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Both teeth's terms to the centre line, the flanks' equivalent radius and the
    contact depths at path positions ``u`` (base pitches)."""
    start, pitch, line = path_of_contact(params)
    pinion, gear = tooth_profiles(params)
    d1 = start + u * pitch
    taus = (d1 / pinion.base_radius, (line - d1) / gear.base_radius)
    e, nu, width = params.youngs_modulus, params.poisson_ratio, params.face_width
    terms = [
        tooth_compliance(pinion, taus[0], e, nu, width, fault, reach="centre_line"),
        tooth_compliance(gear, taus[1], e, nu, width, None, reach="centre_line"),
    ]
    for term, profile, tau in zip(terms, (pinion, gear), taus, strict=True):
        ratio = profile.root_radius / profile.bore_radius
        if ratio < RIM_REFERENCE_RATIO:  # a thin body: the FE-calibrated factor
            lever = foundation_lever(profile, tau)
            term["foundation"] = term["foundation"] * rim_factor(
                ratio, profile.root_half_angle, lever
            )
    rho1, rho2 = d1, line - d1
    radius = rho1 * rho2 / (rho1 + rho2)
    return terms, radius, (_depths(pinion, taus[0]), _depths(gear, taus[1]))


def _contact(
    params: GearboxParams,
    force: NDArray[np.float64],
    radius: NDArray[np.float64],
    depths: tuple[NDArray[np.float64], NDArray[np.float64]],
    width: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Weber and Banaschek's compliance at each pair's force over its contact width."""
    e, nu = params.youngs_modulus, params.poisson_ratio
    a = contact_half_width(force, radius, e, nu, width)
    return weber_banaschek(a, depths, e, nu, width, PLANE_STATE)


def loaded_pair_compliance(
    params: GearboxParams,
    position: ArrayLike,
    force: float | None = None,
    fault: ToothFault | None = None,
) -> PairCompliance:
    """Compliances of one tooth pair carrying ``force`` along the path of contact.

    Parameters
    ----------
    params : GearboxParams
    position : array_like
        Path positions from the start of active contact, base pitches, 0 to eps.
    force : float, optional
        The pair's load, N (default :func:`mesh_force`: the pair alone).
    fault : ToothFault, optional
        A fault of the pinion tooth (a spall shortens the contact line inside it).

    Returns
    -------
    PairCompliance
        ``hertz`` holds the local contact term (Weber and Banaschek's); the tooth terms
        reach the centre line.
    """
    check_bores(params)
    u = np.atleast_1d(np.asarray(position, dtype=float))
    eps = geometry(params).contact_ratio
    if np.any(u < -1e-12) or np.any(u > eps + 1e-12):
        raise InputError(f"contact position must be in [0, eps = {eps:.6f}] base pitches")
    total = mesh_force(params) if force is None else real_number("force", force, low=0.0)
    if not total > 0.0:
        raise InputError(f"force must be positive, got {total!r}")
    terms, radius, depths = _teeth(params, u, fault)
    width = np.full(u.shape, params.face_width)
    edges = None if fault is None else fault.contact_edges(contact_path(params))
    if edges is not None:
        width[(u >= edges[0]) & (u < edges[1])] -= fault.lost_width
    contact = _contact(params, np.full(u.shape, total), radius, depths, width)
    return PairCompliance(
        hertz=contact,
        **{k: np.stack([t[k] for t in terms]) for k in _TERMS},
    )


def _shared(
    full: NDArray[np.float64], scale: NDArray[np.float64], on: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """Stiffness of each pair (rows) at each instant (columns) when the pairs in contact
    (``on``) share the mesh force in proportion to their stiffness.

    ``full`` is each pair's compliance carrying the whole force; at a share s of it the
    contact term is ``full - scale ln(s)`` (a ~ sqrt(F) in both teeth's ln(2 h / a)),
    ``scale`` = 2 / (pi E L) in plane stress.
    """
    share = np.where(on, 1.0 / np.maximum(on.sum(axis=0), 1), 1.0)
    for _ in range(_SHARE_ROUNDS):
        k = np.where(on, 1.0 / (full - scale * np.log(share)), 0.0)
        new = np.where(on, k / np.maximum(k.sum(axis=0), np.finfo(float).tiny), 1.0)
        change = float(np.max(np.abs(new - share)))
        share = new
        if change <= _SHARE_TOLERANCE:
            return k
    raise RuntimeError("load sharing did not converge")  # pragma: no cover


def loaded_potential_energy_mesh(
    params: GearboxParams,
    fault: ToothFault | None = None,
    nodes_per_pitch: int = DEFAULT_NODES_PER_PITCH,
) -> PotentialEnergyMeshStiffness:
    """Mesh stiffness of the pair at its operating load (cached per geometry and load).

    The pairs' stiffness is computed exactly at every break of the curve (the points
    ``nodes_per_pitch`` per base pitch of each pair's path, shifted by whole mesh
    periods, the path's ends and a spall's edges) with the load shared there, and
    interpolated linearly between. Phase 0 and the period are those of
    :func:`gear_env.stiffness.potential_energy.potential_energy_mesh`.

    Examples
    --------
    >>> from gear_env import GearboxParams
    >>> k = loaded_potential_energy_mesh(GearboxParams.paper())
    >>> round(k.contact_ratio, 4), f"{k.mean:.4g}", f"{k.k_min:.4g}", f"{k.k_max:.4g}"
    (1.6456, '2.446e+08', '1.61e+08', '2.929e+08')
    """
    if not isinstance(nodes_per_pitch, int) or nodes_per_pitch < 8:
        raise InputError(f"nodes_per_pitch must be an integer >= 8, got {nodes_per_pitch!r}")
    if not isinstance(params, GearboxParams):
        raise InputError(f"params must be a GearboxParams, got {type(params).__name__}")
    check_bores(params)
    if not params.motor_torque > 0.0:
        raise InputError(
            f"mesh={MESH_NAME!r} evaluates the stiffness at the operating load: "
            f"motor_torque must be positive, got {params.motor_torque!r}"
        )
    if fault is not None and not isinstance(fault, ToothFault):
        raise InputError(
            f"fault must be a ToothFault (RootCrack, Spall), got {type(fault).__name__}"
        )
    if fault is not None and fault.is_healthy:
        fault = None
    return _build(_load_key(params), fault, nodes_per_pitch)


@lru_cache(maxsize=512)
def _load_key(params: GearboxParams) -> GearboxParams:
    """``params`` reduced to what the curve depends on: the teeth, the material and the
    load (not the speed, inertias or damping of the environments' per-episode contexts)."""
    key = geometry_key(params)
    if (key.youngs_modulus, key.motor_torque) == (params.youngs_modulus, params.motor_torque):
        return key
    return key.replace(youngs_modulus=params.youngs_modulus, motor_torque=params.motor_torque)


@lru_cache(maxsize=256)
def _build(
    params: GearboxParams, fault: ToothFault | None, nodes_per_pitch: int
) -> PotentialEnergyMeshStiffness:
    eps = geometry(params).contact_ratio
    period = params.pinion_teeth if fault is not None else 1
    edges = None if fault is None else fault.contact_edges(contact_path(params))
    nodes = np.arange(math.floor(eps * nodes_per_pitch + 1e-9) + 1) / nodes_per_pitch
    nodes = np.unique(np.concatenate([nodes, [eps], [] if edges is None else edges]))
    first = -math.ceil(eps)  # earliest mesh period whose pair may still be in contact
    starts = np.arange(first, period)
    breaks = curve_breaks(period, [c + nodes for c in starts])
    mids = 0.5 * (breaks[:-1] + breaks[1:])
    # Pair c (rows) on segment j (columns), evaluated at both ends of the segment.
    u_mid = mids[None, :] - starts[:, None]
    on = (u_mid >= 0.0) & (u_mid < eps)
    faulty = (starts % period == 0) if fault is not None else np.zeros(starts.size, bool)
    width = np.full(on.shape, params.face_width)
    if edges is not None:
        inside = faulty[:, None] & (u_mid >= edges[0]) & (u_mid < edges[1])
        width[inside] -= fault.lost_width
    # Both teeth's terms of every pair at every break (once per distinct position).
    grid = np.clip(breaks[None, :] - starts[:, None], 0.0, eps)
    teeth = np.zeros(grid.shape)
    radius = np.ones(grid.shape)  # off the path: any valid value, weight 0
    depths = (np.ones(grid.shape), np.ones(grid.shape))
    for tooth_fault, rows in ((None, ~faulty), (fault, faulty)):
        if not rows.any():
            continue
        u, inverse = np.unique(grid[rows], return_inverse=True)
        terms, r, d = _teeth(params, u, tooth_fault)
        shape = grid[rows].shape
        teeth[rows] = sum(t[k] for t in terms for k in _TERMS)[inverse].reshape(shape)
        radius[rows] = r[inverse].reshape(shape)
        depths[0][rows] = d[0][inverse].reshape(shape)
        depths[1][rows] = d[1][inverse].reshape(shape)
    force = np.full(on.shape, mesh_force(params))
    scale = 2.0 / (math.pi * params.youngs_modulus * width)
    values = []
    for cols in (slice(0, -1), slice(1, None)):  # each segment's start, then its end
        part = (radius[:, cols], (depths[0][:, cols], depths[1][:, cols]))
        full = teeth[:, cols] + _contact(params, force, part[0], part[1], width)
        values.append(_shared(full, scale, on).sum(axis=0))
    description = {
        "method": (
            "potential energy at the operating load (Weber-Banaschek contact, bending, "
            "shear, axial to the centre line, Sainsot foundation)"
        ),
        "contact_ratio": eps,
        "nodes_per_pitch": nodes_per_pitch,
        "root": "generated",
        "mesh_force": mesh_force(params),
        "plane_state": PLANE_STATE,
        "fault": None if fault is None else {"kind": type(fault).__name__, **vars(fault)},
    }
    return assemble_curve(eps, period, breaks, values[0], values[1], edges, description)


def clear_cache() -> None:
    """Empty the caches of this model and of the potential-energy model it builds on
    (benchmarks time a cold build)."""
    _build.cache_clear()
    _load_key.cache_clear()
    clear_pe_cache()


def build_potential_energy_wb(
    params: GearboxParams,
    contact_ratio: float | None = None,
    fault: ToothFault | None = None,
) -> PotentialEnergyMeshStiffness:
    """Registry builder of ``mesh="potential_energy_wb"``: the teeth that have
    ``contact_ratio`` (as :func:`gear_env.stiffness.potential_energy.build_potential_energy`
    reads it), at the params' operating load."""
    return loaded_potential_energy_mesh(teeth_for_contact_ratio(params, contact_ratio), fault)

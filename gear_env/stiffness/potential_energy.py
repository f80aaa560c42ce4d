"""Mesh stiffness from the tooth geometry: the analytical potential-energy method.

Each tooth is a non-uniform cantilever on the gear body, loaded at the contact point by
the mesh force F along the line of action (Yang and Lin 1987; Tian 2004; Chaari,
Fakhfakh and Haddar 2009). The compliance of one tooth pair is

    1/k_pair = 1/k_h + sum over both teeth of (1/k_b + 1/k_s + 1/k_a + 1/k_f)

with the Hertzian contact k_h = pi E L / (4 (1 - nu^2)), the bending, shear and axial
compressive energies of the tooth (integrated along the tooth centre line from the root
circle to the contact point) and the fillet-foundation deflection of Sainsot, Velex and
Duverger (2004). The pairs in contact act in parallel. Conventions and equations:
docs/model.md ("Mesh stiffness from the geometry").

Tooth profile: the involute above the base circle; below it, down to the root circle,
the radial line through the base-circle point (the fillet is not modelled). Lengths in
m, stiffness in N/m.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from gear_env.model.geometry import (
    CONTACT_RATIO_TOLERANCE,
    check_geometry,
    equal_addenda,
    geometry,
    involute,
    max_contact_ratio,
)
from gear_env.model.geometry import contact_ratio as geometric_contact_ratio
from gear_env.model.params import ISO_53_A_TIP_RADIUS, GearboxParams
from gear_env.model.tooth_form import (
    BasicRack,
    GearCircles,
    GeneratedTooth,
    generated_teeth,
    tooth_form_problems,
)
from gear_env.stiffness.base import PHASE_TOLERANCE, MeshStiffness
from gear_env.stiffness.faults import ContactPath, Spall, ToothFault
from gear_env.support.validation import InputError, real_number

__all__ = [
    "FOUNDATION_MAX_BORE_RATIO",
    "FOUNDATION_MIN_ROOT_ANGLE",
    "MESH_ROOTS",
    "MIN_BACKUP_RATIO",
    "ROOT_FORMS",
    "SAINSOT_COEFFICIENTS",
    "PairCompliance",
    "PotentialEnergyMeshStiffness",
    "ToothProfile",
    "assemble_curve",
    "build_potential_energy",
    "build_potential_energy_radial",
    "centre_line_roll",
    "check_teeth",
    "clear_cache",
    "contact_path",
    "curve_breaks",
    "foundation_lever",
    "geometry_key",
    "hertz_stiffness",
    "pair_compliance",
    "path_of_contact",
    "potential_energy_mesh",
    "reachable_contact_ratio",
    "spall_positions",
    "teeth_for_contact_ratio",
    "tooth_compliance",
    "tooth_profiles",
]

#: Sainsot, Velex and Duverger (2004), J. Mech. Des. 126:748, table of the polynomial
#: fits X*(h_f, theta_f) = A/theta_f^2 + B h_f^2 + C h_f/theta_f + D/theta_f + E h_f + F
#: for X* = L*, M*, P*, Q* (rows), columns A..F.
SAINSOT_COEFFICIENTS = np.array(
    [
        [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
        [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
        [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
        [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
    ]
)
#: The tooth's compliance terms, in :class:`PairCompliance`.
_TOOTH_TERMS = ("bending", "shear", "axial", "foundation")
#: Timoshenko shear coefficient of a rectangular section.
SHEAR_FACTOR = 1.2
#: Gauss-Legendre points per interval between two contact stations.
_GAUSS_POINTS = 6
#: Its nodes and weights on [-1, 1].
_GAUSS = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
#: Fewest equal intervals of the Gauss rule along the involute.
_MIN_INTERVALS = 32
#: Intervals of the Gauss rule along the generated fillet (graded towards the root).
_FILLET_INTERVALS = 24
#: Default points of the single-pair curve per base pitch.
DEFAULT_NODES_PER_PITCH = 256
#: Least backup ratio (rim below the root over the tooth depth) of a solid gear body:
#: AGMA 2001-D04's rim thickness factor K_B is 1 from m_B = 1.2 up. Thinner rims bend as
#: rings, which Sainsot's foundation formula (fitted on solid bodies) does not describe.
MIN_BACKUP_RATIO = 1.2
#: Where Sainsot's fit of the foundation deflection is used: root half angle theta_f at
#: least this (rad) ...
FOUNDATION_MIN_ROOT_ANGLE = 0.01
#: ... and h_f = r_f / r_bore at most this. Outside, the fit's 1/theta_f^2 and h_f^2 terms
#: take over (docs/model.md, "Where the foundation fit is used"): below theta_f = 0.01 the
#: foundation compliance of a 3.175 mm tooth halves by 0.006 rad and grows a hundredfold
#: by 0.0015 rad; from h_f = 2 to 7 it doubles and by 20 it grows elevenfold, where a
#: solid body's compliance should level off.
FOUNDATION_MAX_BORE_RATIO = 7.0


def hertz_stiffness(youngs_modulus: float, poisson_ratio: float, width: float) -> float:
    """Hertzian contact stiffness of two equal-material teeth, pi E L / (4 (1 - nu^2)), N/m.

    Yang and Lin (1987): independent of the contact position and of the load.
    """
    return math.pi * youngs_modulus * width / (4.0 * (1.0 - poisson_ratio**2))


#: Tooth roots the model knows: the fillet a basic rack generates, or the radial line
#: through the involute's base-circle point (the model of release 0.1).
ROOT_FORMS = ("generated", "radial")


@dataclass(frozen=True)
class ToothProfile(GearCircles):
    """Geometry of one gear's tooth: the involute, and below it the root.

    Parameters
    ----------
    teeth : int
    module : float
        m.
    pressure_angle : float
        rad.
    addendum_coefficient, dedendum_coefficient : float
        In modules. The dedendum is the cutting rack's addendum.
    bore_radius : float
        m.
    root : {"generated", "radial"}
        ``"generated"``: the involute down to the form circle, then the trochoid fillet
        the rack's rounded tip cuts, down to the root circle
        (:class:`gear_env.model.tooth_form.GeneratedTooth`). ``"radial"``: below the
        base circle, the radial line through the involute's base-circle point (no
        fillet; the model of release 0.1).
    rack_tip_radius : float
        The cutting rack's tip radius rho_fP, modules (``root="generated"`` only).
    profile_shift : float
        x, modules: the tip and root circles move out by x m and the tooth thickens by
        2 x m tan(alpha) at the pitch circle (psi_b grows by 2 x tan(alpha) / N).

    Notes
    -----
    The involute point of roll parameter tau = tan(alpha_r) (alpha_r the pressure angle at
    radius r) lies at r = r_b sqrt(1 + tau^2), at the half angle
    psi = psi_b - inv(alpha_r) from the tooth centre line, psi_b = pi / (2 N) + inv(alpha)
    being the half angle at the base circle. Its distance from the gear centre along the
    centre line is x = r cos(psi), its half thickness h = r sin(psi).
    """

    teeth: int
    module: float
    pressure_angle: float
    addendum_coefficient: float
    dedendum_coefficient: float
    bore_radius: float
    root: str = "generated"
    rack_tip_radius: float = ISO_53_A_TIP_RADIUS
    profile_shift: float = 0.0

    def __post_init__(self) -> None:
        if self.root not in ROOT_FORMS:
            raise InputError(f"root must be one of {', '.join(ROOT_FORMS)}, got {self.root!r}")

    @cached_property
    def generated(self) -> GeneratedTooth | None:
        """The rack-generated tooth (None for ``root="radial"``)."""
        if self.root != "generated":
            return None
        rack = BasicRack(self.pressure_angle, self.dedendum_coefficient, self.rack_tip_radius)
        return GeneratedTooth(self.teeth, self.module, rack, self.profile_shift)

    @property
    def root_radius(self) -> float:
        """m."""
        return self.pitch_radius - (self.dedendum_coefficient - self.profile_shift) * self.module

    @property
    def tip_radius(self) -> float:
        """m."""
        return self.pitch_radius + (self.addendum_coefficient + self.profile_shift) * self.module

    @property
    def base_half_angle(self) -> float:
        """psi_b, rad."""
        return (
            math.pi / (2.0 * self.teeth)
            + involute(self.pressure_angle)
            + 2.0 * self.profile_shift * math.tan(self.pressure_angle) / self.teeth
        )

    @property
    def form_radius(self) -> float:
        """Where the involute ends: the form circle (generated), else max(r_f, r_b), m."""
        if self.generated is not None:
            return self.generated.form_radius
        return max(self.root_radius, self.base_radius)

    @property
    def involute_start(self) -> float:
        """Roll parameter where the tooth's involute begins (at :attr:`form_radius`)."""
        return math.sqrt(max(self.form_radius / self.base_radius, 1.0) ** 2 - 1.0)

    @property
    def root_half_angle(self) -> float:
        """theta_f: half angle of the tooth at the root circle, rad."""
        if self.generated is not None:
            return self.generated.root_half_angle
        tau = self.involute_start
        return self.base_half_angle - (tau - math.atan(tau))

    def involute(self, tau: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """x, h and dx/dtau of the involute at roll parameter(s) ``tau``, m."""
        tau = np.asarray(tau, dtype=float)
        rb = self.base_radius
        r = rb * np.sqrt(1.0 + tau**2)
        psi = self.base_half_angle - (tau - np.arctan(tau))
        dr = rb * tau / np.sqrt(1.0 + tau**2)
        dpsi = -(tau**2) / (1.0 + tau**2)
        return r * np.cos(psi), r * np.sin(psi), dr * np.cos(psi) - r * np.sin(psi) * dpsi

    def radial_line(self, r: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """x, h and dx/dr of the radial flank below the base circle at radius r, m."""
        r = np.asarray(r, dtype=float)
        psi = self.base_half_angle
        return r * math.cos(psi), r * math.sin(psi), np.full_like(r, math.cos(psi))

    def fillet(self, gamma: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """x, h and dx/dgamma of the generated fillet at rack-tip normal angle(s) gamma, m."""
        h, y, _, dy = self.generated.fillet(gamma)
        return y, h, dy

    @property
    def root_segment(self) -> tuple[str, float, float] | None:
        """The flank below the involute as (kind, start, end) in its own parameter.

        ``("fillet", pi/2, gamma_form)`` for the generated root, ``("radial", r_f, r_b)``
        for the radial line when the root circle is below the base circle, else None.
        """
        if self.generated is not None:
            return "fillet", math.pi / 2.0, self.generated.form_gamma
        if self.root_radius < self.base_radius:
            return "radial", self.root_radius, self.base_radius
        return None

    def segment(self, kind: str) -> Callable[[ArrayLike], tuple[NDArray[np.float64], ...]]:
        """The curve (x, h, dx/ds) of a segment ``kind``: involute, radial or fillet."""
        return {"involute": self.involute, "radial": self.radial_line, "fillet": self.fillet}[kind]

    @property
    def root_section(self) -> tuple[float, float]:
        """(x_root, h_root): the root section's station and half thickness, m."""
        theta = self.root_half_angle
        rf = self.root_radius
        return rf * math.cos(theta), rf * math.sin(theta)

    @cached_property
    def critical_gamma(self) -> float:
        """Rack-tip angle of the generated fillet at the critical section (the point whose
        tangent is at 30 degrees to the centre line), rad."""
        tan30 = math.tan(math.radians(30.0))

        def slope(g: float) -> float:
            _, _, dh, dy = self.generated.fillet(g)
            return abs(float(dh)) - tan30 * abs(float(dy))

        lo, hi = self.generated.form_gamma, math.pi / 2.0 - 1e-9
        if not slope(lo) < 0.0 < slope(hi):
            raise InputError(
                f"{self.teeth} teeth: no 30-degree tangent on the root fillet (critical section)"
            )
        return float(brentq(slope, lo, hi, xtol=1e-14))

    @cached_property
    def critical_section(self) -> tuple[float, float]:
        """(x, h) where a root crack starts on the loaded flank, m.

        Generated root: the fillet point whose tangent is at 30 degrees to the centre
        line (ISO 6336-3's critical section of external teeth, where bending fatigue
        cracks start). Radial root: the root section (Tian 2004).
        """
        if self.generated is None:
            return self.root_section
        x, h, _ = self.fillet(self.critical_gamma)
        return float(x), float(h)


def tooth_profiles(
    params: GearboxParams, root: str = "generated"
) -> tuple[ToothProfile, ToothProfile]:
    """(pinion, gear) :class:`ToothProfile` of ``params`` with the tooth root ``root``."""
    alpha, rho = params.pressure_angle, params.rack_tip_radius_coefficient
    return (
        ToothProfile(
            params.pinion_teeth,
            params.module,
            alpha,
            params.pinion_addendum_coefficient,
            params.dedendum_coefficient,
            params.pinion_bore_radius,
            root,
            rho,
            params.profile_shift,
        ),
        ToothProfile(
            params.gear_teeth,
            params.module,
            alpha,
            params.gear_addendum_coefficient,
            params.dedendum_coefficient,
            params.gear_bore_radius,
            root,
            rho,
            -params.profile_shift,
        ),
    )


def _crossings(profile: ToothProfile, kind: str, lo: float, hi: float, h_q: float) -> list[float]:
    """Parameters in (lo, hi) of segment ``kind`` where the half thickness equals h_q."""
    fn = profile.segment(kind)
    grid = np.linspace(lo, hi, 257)
    g = fn(grid)[1] - h_q
    return [
        brentq(lambda t: float(fn(t)[1]) - h_q, grid[i], grid[i + 1])
        for i in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)
    ]


def _crack_kinks(profile: ToothProfile, h_q: float, tau_end: float) -> list[tuple[str, float]]:
    """Where the flank's half thickness crosses the crack tip's h_q (kinks of the section)."""
    kinks: list[tuple[str, float]] = []
    root = profile.root_segment
    if root is not None:
        kind, lo, hi = root
        kinks += [(kind, v) for v in _crossings(profile, kind, lo, hi, h_q)]
    kinks += [
        ("involute", v)
        for v in _crossings(profile, "involute", profile.involute_start, tau_end, h_q)
    ]
    return kinks


def _integrate(
    profile: ToothProfile, kind: str, lo: NDArray[np.float64], hi: NDArray[np.float64], h_q: float
) -> NDArray[np.float64]:
    """J0, J1, J2, JA over the intervals [lo, hi] of segment ``kind`` (Gauss-Legendre in
    its parameter), shape (4, intervals)."""
    x_root, _ = profile.root_section
    nodes, weights = _GAUSS
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    s = mid[:, None] + half[:, None] * nodes[None, :]
    x, h, dx = profile.segment(kind)(s)
    t = h + np.minimum(h, h_q)
    xi = x - x_root
    w = weights[None, :] * half[:, None] * dx
    return np.stack(
        [
            (w / t**3).sum(1),
            (w * xi / t**3).sum(1),
            (w * xi**2 / t**3).sum(1),
            (w / t).sum(1),
        ]
    )


def _loaded_half_thickness(profile: ToothProfile, fault: ToothFault | None) -> float:
    """What the loaded side of each section carries at most (inf: the whole half)."""
    # A fault may cap it (a root crack, from the critical section).
    h_start = profile.critical_section[1]
    return math.inf if fault is None else fault.loaded_half_thickness(h_start)


def _root_cuts(profile: ToothProfile, kinks: list[tuple[str, float]]) -> list:
    """Interval ends of the Gauss rule below the involute, from the root section to the
    segment's end, in the segment's parameter."""
    kind, lo, hi = profile.root_segment
    cuts = [lo, *sorted((v for k, v in kinks if k == kind), reverse=hi < lo), hi]
    if kind == "fillet":
        # The fillet turns fast near the root circle: more intervals, graded there.
        inner = lo + (hi - lo) * np.linspace(0.0, 1.0, _FILLET_INTERVALS + 1) ** 2
        cuts = sorted({*cuts, *inner.tolist()}, reverse=hi < lo)
    return cuts


def _section_integrals(
    profile: ToothProfile, tau_c: NDArray[np.float64], fault: ToothFault | None
) -> NDArray[np.float64]:
    """Cumulative J0, J1, J2 (int xi^n dx / t^3) and JA (int dx / t) from the root section.

    xi = x - x_root; t is the section thickness (2 h, or h plus the cracked side's);
    returned per end station on the involute (roll ``tau_c``), shape (4, n). Gauss-Legendre
    on every interval between consecutive stations and section kinks (form circle,
    crack-tip crossings), in the parameter of each segment (the fillet's rack-tip angle,
    the radial line's radius, the involute's roll).
    """
    h_q = _loaded_half_thickness(profile, fault)
    # Below the involute (the fillet, or the radial flank): one block of intervals.
    total_root = np.zeros(4)
    kinks = _crack_kinks(profile, h_q, float(tau_c.max())) if math.isfinite(h_q) else []
    root = profile.root_segment
    if root is not None:
        cuts = _root_cuts(profile, kinks)
        total_root = _integrate(profile, root[0], np.array(cuts[:-1]), np.array(cuts[1:]), h_q)
        total_root = total_root.sum(1)
    # Involute: intervals between sorted stations, kinks and a floor of _MIN_INTERVALS
    # equal intervals (for few stations), then cumulative sums.
    grid = np.linspace(profile.involute_start, float(tau_c.max()), _MIN_INTERVALS + 1)
    stations = np.unique(np.concatenate([grid, tau_c, [v for k, v in kinks if k == "involute"]]))
    parts = _integrate(profile, "involute", stations[:-1], stations[1:], h_q)
    cum = np.concatenate([np.zeros((4, 1)), np.cumsum(parts, axis=1)], axis=1)
    idx = np.searchsorted(stations, tau_c)
    return cum[:, idx] + total_root[:, None]


def _root_integrals(
    profile: ToothProfile, x_end: NDArray[np.float64], fault: ToothFault | None
) -> NDArray[np.float64]:
    """J0, J1, J2, JA from the root section to the fillet's stations ``x_end`` (between the
    root and form circles), shape (4, n): the root block's rule up to the interval that
    holds each end, then Gauss on that interval's part."""
    h_q = _loaded_half_thickness(profile, fault)
    kinks = _crack_kinks(profile, h_q, profile.involute_start) if math.isfinite(h_q) else []
    cuts = np.array(_root_cuts(profile, kinks))
    parts = _integrate(profile, "fillet", cuts[:-1], cuts[1:], h_q)
    cum = np.concatenate([np.zeros((4, 1)), np.cumsum(parts, axis=1)], axis=1)
    # x grows from the root circle (gamma = pi/2) to the form circle along the cuts.
    x_cuts = profile.fillet(cuts)[0]
    idx = np.clip(np.searchsorted(x_cuts, x_end, side="right") - 1, 0, cuts.size - 2)
    gamma = cuts[idx] + (cuts[idx + 1] - cuts[idx]) * (x_end - x_cuts[idx]) / (
        x_cuts[idx + 1] - x_cuts[idx]
    )
    for _ in range(60):
        x, _, dx = profile.fillet(gamma)
        step = (x - x_end) / dx
        gamma = np.clip(
            gamma - step,
            np.minimum(cuts[idx], cuts[idx + 1]),
            np.maximum(cuts[idx], cuts[idx + 1]),
        )
        if np.all(np.abs(step) <= 1e-13):
            break
    else:
        raise RuntimeError("fillet station: Newton's method did not converge")
    return cum[:, idx] + _integrate(profile, "fillet", cuts[idx], gamma, h_q)


def centre_line_roll(profile: ToothProfile, tau_c: ArrayLike) -> NDArray[np.float64]:
    """Where the line of action of a contact at roll ``tau_c`` crosses the centre line.

    Returns the involute roll parameter whose station x equals
    x* = x_c - h_c tan(beta) (beta = tau_c - psi_b, the force's angle to the normal of
    the centre line), by Newton's method from the contact; NaN where x* lies below the
    form circle (on the fillet).
    """
    tau_c = np.atleast_1d(np.asarray(tau_c, dtype=float))
    x_c, h_c, _ = profile.involute(tau_c)
    target = x_c - h_c * np.tan(tau_c - profile.base_half_angle)
    x_form = float(profile.involute(profile.involute_start)[0])
    on = target >= x_form
    tau = np.where(on, tau_c, np.nan)
    for _ in range(60):
        x, _, dx = profile.involute(tau[on])
        step = (x - target[on]) / dx
        tau[on] = np.maximum(tau[on] - step, profile.involute_start)
        if np.all(np.abs(step) <= 1e-13 * (1.0 + np.abs(tau[on]))):
            return tau
    raise RuntimeError("centre-line crossing: Newton's method did not converge")


@dataclass(frozen=True)
class PairCompliance:
    """Compliances (1/stiffness, m/N) of one tooth pair at contact stations.

    Attributes
    ----------
    hertz : ndarray
        1/k_h.
    bending, shear, axial, foundation : ndarray, shape (2, n)
        Each tooth's terms, (pinion, gear).
    """

    hertz: NDArray[np.float64]
    bending: NDArray[np.float64]
    shear: NDArray[np.float64]
    axial: NDArray[np.float64]
    foundation: NDArray[np.float64]

    @property
    def total(self) -> NDArray[np.float64]:
        """1/k_pair, m/N."""
        return self.hertz + (self.bending + self.shear + self.axial + self.foundation).sum(0)

    @property
    def stiffness(self) -> NDArray[np.float64]:
        """k_pair, N/m."""
        return 1.0 / self.total


def _foundation_lever(
    profile: ToothProfile,
    x_c: NDArray[np.float64],
    h_c: NDArray[np.float64],
    beta: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Sainsot's u_f / s_f: the height above the root circle where the line of action
    crosses the centre line, over the root chord 2 r_f theta_f."""
    rf = profile.root_radius
    return (x_c - h_c * np.tan(beta) - rf) / (2.0 * rf * profile.root_half_angle)


def foundation_lever(profile: ToothProfile, tau_c: ArrayLike) -> NDArray[np.float64]:
    """Sainsot's u_f / s_f at contact roll parameters ``tau_c`` (dimensionless): where
    the line of action crosses the tooth's centre line, above the root circle, over the
    root chord 2 r_f theta_f."""
    tau_c = np.atleast_1d(np.asarray(tau_c, dtype=float))
    x_c, h_c, _ = profile.involute(tau_c)
    return _foundation_lever(profile, x_c, h_c, tau_c - profile.base_half_angle)


def tooth_compliance(
    profile: ToothProfile,
    tau_c: ArrayLike,
    youngs_modulus: float,
    poisson_ratio: float,
    face_width: float,
    fault: ToothFault | None = None,
    reach: str = "contact",
) -> dict[str, NDArray[np.float64]]:
    """Bending, shear, axial and fillet-foundation compliances of one tooth, m/N.

    Parameters
    ----------
    profile : ToothProfile
    tau_c : array_like
        Roll parameter tan(alpha_r) of the contact point(s) on the involute.
    youngs_modulus, poisson_ratio, face_width : float
        Pa, -, m.
    fault : ToothFault, optional
        A fault of this tooth (its :meth:`~ToothFault.loaded_half_thickness` applies).
    reach : {"contact", "centre_line"}
        Where the beam integrals end: at the contact point's section (Yang and Lin; the
        model of ``mesh="potential_energy"``), or where the line of action crosses the
        centre line (:func:`centre_line_roll`): the displacement of that point along the
        line of action, the tooth compliance Weber and Banaschek's contact term needs
        (``mesh="potential_energy_wb"``; docs/model.md).

    Returns
    -------
    dict
        ``bending``, ``shear``, ``axial``, ``foundation`` arrays like ``tau_c``, and the
        load angle ``beta`` (rad) between the force and the normal to the centre line.
    """
    if reach not in ("contact", "centre_line"):
        raise InputError(f"reach must be 'contact' or 'centre_line', got {reach!r}")
    tau_c = np.atleast_1d(np.asarray(tau_c, dtype=float))
    e, width = youngs_modulus, face_width
    g = e / (2.0 * (1.0 + poisson_ratio))
    x_root, _ = profile.root_section
    x_c, h_c, _ = profile.involute(tau_c)
    beta = tau_c - profile.base_half_angle
    cb, sb = np.cos(beta), np.sin(beta)
    if reach == "contact":
        j0, j1, j2, ja = _section_integrals(profile, tau_c, fault)
    else:
        # Up to the lower of the contact's section and the crossing (a unit force at
        # the crossing and the mesh force share their section resultants below both).
        tau_end = np.minimum(centre_line_roll(profile, tau_c), tau_c)
        on = np.isfinite(tau_end)
        j = np.empty((4, tau_c.size))
        if on.any():
            j[:, on] = _section_integrals(profile, tau_end[on], fault)
        if not on.all():
            if profile.generated is None:
                raise InputError(
                    "reach='centre_line' below the form circle needs the generated root"
                )
            x_end = x_c - h_c * np.tan(beta)
            j[:, ~on] = _root_integrals(profile, x_end[~on], fault)
        j0, j1, j2, ja = j
    arm = (x_c - x_root) * cb - h_c * sb  # moment arm at the root, per unit force
    bending = 12.0 * (arm**2 * j0 - 2.0 * arm * cb * j1 + cb**2 * j2) / (e * width)
    shear = SHEAR_FACTOR * cb**2 * ja / (g * width)
    axial = sb**2 * ja / (e * width)
    # Sainsot et al. (2004): fillet-foundation deflection per unit force.
    theta = profile.root_half_angle
    rf = profile.root_radius
    hr = rf / profile.bore_radius
    basis = np.array([1.0 / theta**2, hr**2, hr / theta, 1.0 / theta, hr, 1.0])
    l_s, m_s, p_s, q_s = SAINSOT_COEFFICIENTS @ basis
    ratio = _foundation_lever(profile, x_c, h_c, beta)
    shape = l_s * ratio**2 + m_s * ratio + p_s * (1.0 + q_s * np.tan(beta) ** 2)
    foundation = cb**2 / (e * width) * shape
    return {
        "bending": bending,
        "shear": shear,
        "axial": axial,
        "foundation": foundation,
        "beta": beta,
    }


@lru_cache(maxsize=32)
def _healthy_tooth(
    profile: ToothProfile, tau_bytes: bytes, youngs_modulus: float, poisson: float, width: float
) -> dict[str, NDArray[np.float64]]:
    """:func:`tooth_compliance` of a healthy tooth at the roll parameters ``tau_bytes``
    (float64 bytes), cached, read-only."""
    tau = np.frombuffer(tau_bytes, dtype=np.float64)
    out = tooth_compliance(profile, tau, youngs_modulus, poisson, width)
    for arr in out.values():
        arr.setflags(write=False)
    return out


def path_of_contact(params: GearboxParams) -> tuple[float, float, float]:
    """(start of active contact from the pinion tangency point, base pitch, line length), m."""
    g = geometry(params)
    line = g.centre_distance * math.sin(params.pressure_angle)
    reach_gear = math.sqrt(g.tip_radius[1] ** 2 - g.base_radius[1] ** 2)
    return line - reach_gear, g.base_pitch, line


def contact_path(params: GearboxParams) -> ContactPath:
    """The pinion flank along the path of contact, for the hooks of the faults."""
    start, pitch, _ = path_of_contact(params)
    pinion, _ = tooth_profiles(params)
    return ContactPath(
        start=start,
        base_pitch=pitch,
        contact_ratio=geometry(params).contact_ratio,
        base_radius=pinion.base_radius,
        pitch_radius=pinion.pitch_radius,
        face_width=params.face_width,
    )


def pair_compliance(
    params: GearboxParams,
    position: ArrayLike,
    fault: ToothFault | None = None,
    contact_line: bool = True,
    root: str = "generated",
) -> PairCompliance:
    """Compliances of one tooth pair along the path of contact.

    Parameters
    ----------
    params : GearboxParams
        Geometry (module, teeth, pressure angle, face width, addenda, dedendum, bore
        radii) and material (E, nu).
    position : array_like
        Contact position along the line of action from the start of active contact
        (the gear tip on the pinion flank), in base pitches, 0 to eps.
    fault : ToothFault, optional
        A fault of the pinion tooth.
    contact_line : bool
        Apply the fault's shorter contact line (:meth:`ToothFault.contact_edges`) to the
        Hertzian term; the curve of :func:`potential_energy_mesh` applies it per segment.
    root : {"generated", "radial"}
        The tooth root (:class:`ToothProfile`).

    Returns
    -------
    PairCompliance
    """
    u = np.atleast_1d(np.asarray(position, dtype=float))
    eps = geometry(params).contact_ratio
    if np.any(u < -1e-12) or np.any(u > eps + 1e-12):
        raise InputError(f"contact position must be in [0, eps = {eps:.6f}] base pitches")
    start, pitch, line = path_of_contact(params)
    pinion, gear = tooth_profiles(params, root)
    d1 = start + u * pitch
    taus = (d1 / pinion.base_radius, (line - d1) / gear.base_radius)
    e, nu, width = params.youngs_modulus, params.poisson_ratio, params.face_width
    terms = [
        tooth_compliance(pinion, taus[0], e, nu, width, fault),
        # the gear tooth is healthy: a pinion fault's many sizes reuse its terms
        _healthy_tooth(gear, taus[1].tobytes(), e, nu, width),
    ]
    contact_width = np.full(u.shape, width)
    edges = (
        None if fault is None or not contact_line else fault.contact_edges(contact_path(params))
    )
    if edges is not None:
        lo, hi = edges
        contact_width[(u >= lo) & (u < hi)] = width - fault.lost_width
    hertz = 1.0 / hertz_stiffness(e, nu, 1.0) / contact_width
    return PairCompliance(
        hertz=hertz,
        **{k: np.stack([t[k] for t in terms]) for k in _TOOTH_TERMS},
    )


def spall_positions(params: GearboxParams, spall: Spall) -> tuple[float, float]:
    """Path positions (base pitches) where the contact enters and leaves the spall.

    :meth:`Spall.contact_edges` on the pair's :func:`contact_path`.
    """
    edges = spall.contact_edges(contact_path(params))
    if edges is None:
        raise InputError("a zero-size spall has no edges")
    return edges


@dataclass(frozen=True, eq=False)
class PotentialEnergyMeshStiffness(MeshStiffness):
    """Mesh stiffness from the geometry, piecewise linear in the phase (with jumps).

    Build it with :func:`potential_energy_mesh`. k_min and k_max are its extremes;
    :attr:`period` is 1 mesh period for healthy teeth and N1 (a pinion revolution) with
    a fault on one pinion tooth. Phase 0 is the instant a pair enters contact at the
    start of active contact, as for the rectangular model.

    Attributes
    ----------
    breaks : ndarray, shape (n + 1,)
        Segment boundaries in mesh periods, 0 to :attr:`period`.
    start_values, end_values : ndarray, shape (n,)
        k at the start and at the end of each segment (linear in between), N/m.
    tooth_period : int
        Mesh periods after which k repeats.
    jumps : ndarray
        Phases in [0, period) where k jumps (pairs entering and leaving, spall edges).
    description : dict
        What the model was built from (for saved runs).
    """

    breaks: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 1.0]))
    start_values: NDArray[np.float64] = field(default_factory=lambda: np.ones(1))
    end_values: NDArray[np.float64] = field(default_factory=lambda: np.ones(1))
    tooth_period: int = 1
    jumps: NDArray[np.float64] = field(default_factory=lambda: np.empty(0))
    description: dict = field(default_factory=dict)

    #: Sub-intervals per sample of the exact simulator: the error of the piecewise-
    #: constant sampling falls as 1/substeps^2, about 6e-6 of the y1 peak-to-peak at 8
    #: (tests/test_potential_energy.py, docs/model.md).
    default_substeps = 8

    @property
    def period(self) -> int:
        return self.tooth_period

    @property
    def mean(self) -> float:
        return float(self.integral(float(self.period)) / self.period)

    def zone_means(self) -> dict[int, float]:
        """Mean k over the phases with n pairs in contact, by n (healthy teeth), N/m.

        With eps between n and n + 1, n + 1 pairs are in contact for the first
        eps - n of each mesh period and n for the rest (for eps = 1.6456: the double-
        and the single-pair levels).
        """
        n = math.floor(self.contact_ratio + PHASE_TOLERANCE)
        frac = self.contact_ratio - n
        out = {}
        if frac > PHASE_TOLERANCE:
            out[n + 1] = float(self.integral(frac) / frac)
        out[n] = float((self.integral(1.0) - self.integral(frac)) / (1.0 - frac))
        return out

    def extremes(self) -> tuple[float, float]:
        """Exact minimum and maximum (a piecewise-linear k has them at segment ends), N/m."""
        both = np.concatenate([self.start_values, self.end_values])
        return float(both.min()), float(both.max())

    def _locate(self, phase: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        p = np.mod(np.asarray(phase, dtype=float), self.period)
        last = self.start_values.size - 1
        i = np.clip(np.searchsorted(self.breaks, p, side="right") - 1, 0, last)
        return p, i

    def at_phase(self, phase: ArrayLike) -> NDArray[np.float64]:
        p, i = self._locate(phase)
        b0, b1 = self.breaks[i], self.breaks[i + 1]
        w = (p - b0) / (b1 - b0)
        return self.start_values[i] * (1.0 - w) + self.end_values[i] * w

    def integral(self, phase: ArrayLike) -> NDArray[np.float64]:
        cum = self._cumulative
        p_raw = np.asarray(phase, dtype=float)
        whole = np.floor(p_raw / self.period)
        p, i = self._locate(p_raw)
        value = self.at_phase(p)
        part = 0.5 * (p - self.breaks[i]) * (self.start_values[i] + value)
        return whole * cum[-1] + cum[i] + part

    @cached_property
    def _cumulative(self) -> NDArray[np.float64]:
        seg = 0.5 * np.diff(self.breaks) * (self.start_values + self.end_values)
        return np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def switching_phases(self) -> NDArray[np.float64]:
        return self.jumps

    def fourier_coefficients(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Cosine and sine coefficients of mesh harmonics 1..n, exact for the segments, N/m.

        k(phase) = mean + sum_i a_i cos(2 pi i phase) + b_i sin(2 pi i phase) + (shaft
        orders of a faulted tooth, not returned).
        """
        omega = 2.0 * np.pi * np.arange(1, int(n) + 1, dtype=float)[:, None]
        x0, x1 = self.breaks[:-1], self.breaks[1:]
        slope = (self.end_values - self.start_values) / (x1 - x0)
        alpha = self.start_values - slope * x0

        def antiderivative(x: NDArray[np.float64]) -> NDArray[np.complex128]:
            # int (alpha + s x) e^(-i w x) dx = e^(-i w x) (i (alpha + s x) / w + s / w^2)
            return np.exp(-1j * omega * x) * (1j * (alpha + slope * x) / omega + slope / omega**2)

        c = (antiderivative(x1) - antiderivative(x0)).sum(axis=1) * 2.0 / self.period
        return c.real, -c.imag

    def describe(self) -> dict:
        return {"model": type(self).__name__, **self.description}


def _pair_curve(
    params: GearboxParams, nodes_per_pitch: int, fault: ToothFault | None, root: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Single-pair stiffness as segments over [0, eps]: breaks, start and end values."""
    eps = geometry(params).contact_ratio
    n = math.floor(eps * nodes_per_pitch + 1e-9)
    nodes = np.arange(n + 1) / nodes_per_pitch
    edges = None if fault is None else fault.contact_edges(contact_path(params))
    if edges is not None:
        nodes = np.concatenate([nodes, edges])
    nodes = np.unique(np.concatenate([nodes, [eps]]))
    nodes = nodes[np.concatenate([[True], np.diff(nodes) > PHASE_TOLERANCE])]
    nodes[-1] = eps
    # The shorter contact line is applied per segment below (one-sided at its edges).
    comp = pair_compliance(params, nodes, fault, contact_line=False, root=root)
    k_nodes = comp.stiffness
    k0, k1 = k_nodes[:-1].copy(), k_nodes[1:].copy()
    if edges is not None:
        mids = 0.5 * (nodes[:-1] + nodes[1:])
        inside = (mids >= edges[0]) & (mids < edges[1])
        width = params.face_width
        extra = 1.0 / hertz_stiffness(params.youngs_modulus, params.poisson_ratio, 1.0)
        extra *= 1.0 / (width - fault.lost_width) - 1.0 / width
        k0[inside] = 1.0 / (1.0 / k0[inside] + extra)
        k1[inside] = 1.0 / (1.0 / k1[inside] + extra)
    return nodes, k0, k1


@lru_cache(maxsize=64)
def _healthy_pair_curve(
    params: GearboxParams, nodes_per_pitch: int, root: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`_pair_curve` of healthy teeth, cached: a fault's many sizes share it."""
    return _pair_curve(params, nodes_per_pitch, None, root)


def potential_energy_mesh(
    params: GearboxParams,
    fault: ToothFault | None = None,
    nodes_per_pitch: int = DEFAULT_NODES_PER_PITCH,
    root: str = "generated",
) -> PotentialEnergyMeshStiffness:
    """Mesh stiffness of the pair from its geometry by the potential-energy method (cached).

    The single-pair stiffness is computed at ``nodes_per_pitch`` points per base pitch
    along the path of contact (and at the spall edges) and interpolated linearly; the
    pairs in contact are summed. With a fault on pinion tooth 0 the result repeats every
    N1 mesh periods; mesh period c starts when pinion tooth c mod N1 enters contact.

    Parameters
    ----------
    params : GearboxParams
    fault : ToothFault, optional
        A fault of pinion tooth 0; a zero-size fault gives the healthy model.
    nodes_per_pitch : int
        Interpolation points per base pitch, >= 8 (256: the interpolation error is about
        2e-6 of the mean k, docs/model.md).
    root : {"generated", "radial"}
        The tooth root: ``"generated"`` (default), the fillet the basic rack of
        :func:`gear_env.model.tooth_form.rack_of` cuts; ``"radial"``, the radial flank
        below the base circle of the model of release 0.1 (its numbers unchanged).

    Raises
    ------
    ValueError
        If the geometry is infeasible (:func:`gear_env.model.geometry.check_geometry`),
        the generated teeth would meet off the involute
        (:func:`gear_env.model.tooth_form.tooth_form_problems`), a rim is thin (backup
        ratio below :data:`MIN_BACKUP_RATIO`) or the fault does not fit the tooth.

    Examples
    --------
    >>> from gear_env import GearboxParams
    >>> from gear_env.stiffness.faults import RootCrack
    >>> k = potential_energy_mesh(GearboxParams.paper())
    >>> round(k.contact_ratio, 4), f"{k.mean:.4g}", f"{k.k_min:.4g}", f"{k.k_max:.4g}"
    (1.6456, '3.01e+08', '1.988e+08', '3.605e+08')
    >>> old = potential_energy_mesh(GearboxParams.paper(), root="radial")
    >>> f"{old.mean:.4g}", f"{old.k_min:.4g}", f"{old.k_max:.4g}"
    ('2.484e+08', '1.668e+08', '2.963e+08')
    >>> cracked = potential_energy_mesh(GearboxParams.paper(), RootCrack(depth=0.002))
    >>> cracked.period, f"{cracked.k_min:.4g}"
    (19, '1.826e+08')
    """
    if not isinstance(nodes_per_pitch, int) or nodes_per_pitch < 8:
        raise InputError(f"nodes_per_pitch must be an integer >= 8, got {nodes_per_pitch!r}")
    if root not in ROOT_FORMS:
        raise InputError(f"root must be one of {', '.join(ROOT_FORMS)}, got {root!r}")
    # The curve depends on the teeth and the material only, and is proportional to
    # Young's modulus (every compliance of the method is 1/E): build it for the geometry
    # at the reference modulus, whatever else the params say (torques, speed, inertias,
    # damping: the environments' per-episode contexts), and scale it. The teeth's checks
    # depend on the same fields: once per geometry.
    key = geometry_key(params)
    check_teeth(key, root)
    if fault is not None and not isinstance(fault, ToothFault):
        raise InputError(
            f"fault must be a ToothFault (RootCrack, Spall), got {type(fault).__name__}"
        )
    if fault is not None and fault.is_healthy:
        fault = None
    model = _build(key, fault, nodes_per_pitch, root)
    scale = params.youngs_modulus / key.youngs_modulus
    return model if scale == 1.0 else _scaled(model, scale)


@lru_cache(maxsize=512)
def check_teeth(params: GearboxParams, root: str) -> None:
    """Refuse teeth the model does not describe (the geometry, the bores and rims, the
    foundation fit's range, the generated tooth form); cached per geometry (a refusal
    raises again on every call)."""
    check_geometry(params)
    for profile, name in zip(tooth_profiles(params, root), ("pinion", "gear"), strict=True):
        if not profile.bore_radius < profile.root_radius:
            raise InputError(
                f"{name}_bore_radius {profile.bore_radius * 1e3:.3f} mm must be below the "
                f"{name} root radius {profile.root_radius * 1e3:.3f} mm"
            )
        depth = profile.tip_radius - profile.root_radius
        backup = (profile.root_radius - profile.bore_radius) / depth
        if backup < MIN_BACKUP_RATIO:
            raise InputError(
                f"thin {name} rim: {(profile.root_radius - profile.bore_radius) * 1e3:.3f} mm "
                f"below the root for a {depth * 1e3:.3f} mm deep tooth (backup ratio "
                f"{backup:.2f} < {MIN_BACKUP_RATIO}; {name}_bore_radius "
                f"{profile.bore_radius * 1e3:.3f} mm): the fillet-foundation term assumes "
                "a solid body, thin rims are not modelled"
            )
        theta, ratio = profile.root_half_angle, profile.root_radius / profile.bore_radius
        if theta < FOUNDATION_MIN_ROOT_ANGLE or ratio > FOUNDATION_MAX_BORE_RATIO:
            raise InputError(
                f"{name}: root half angle {theta:.4f} rad and r_f / r_bore = {ratio:.2f} are "
                f"outside the range where the fillet-foundation fit is used (theta_f >= "
                f"{FOUNDATION_MIN_ROOT_ANGLE}, r_f / r_bore <= {FOUNDATION_MAX_BORE_RATIO}: "
                f"theta_f falls as 1 / teeth; {name}_bore_radius >= "
                f"{profile.root_radius / FOUNDATION_MAX_BORE_RATIO * 1e3:.2f} mm)"
            )
    if root == "generated":
        problems = tooth_form_problems(params)
        if problems:
            raise InputError("generated tooth form: " + "; ".join(problems))


#: The fields of GearboxParams the potential-energy curve depends on (besides E).
_GEOMETRY_FIELDS = (
    "module",
    "pinion_teeth",
    "gear_teeth",
    "pressure_angle_deg",
    "face_width",
    "pinion_addendum_coefficient",
    "gear_addendum_coefficient",
    "dedendum_coefficient",
    "poisson_ratio",
    "pinion_bore_radius",
    "gear_bore_radius",
    "rack_tip_radius_coefficient",
    "profile_shift",
)


@lru_cache(maxsize=512)
def _reference_params() -> GearboxParams:
    return GearboxParams.paper()


def geometry_key(params: GearboxParams) -> GearboxParams:
    """``params`` reduced to what the curve depends on: Table 1 with its teeth and material,
    at Table 1's Young's modulus."""
    ref = _reference_params()
    values = {name: getattr(params, name) for name in _GEOMETRY_FIELDS}
    if all(getattr(ref, name) == v for name, v in values.items()):
        return ref
    return ref.replace(**values)


def _scaled(model: PotentialEnergyMeshStiffness, scale: float) -> PotentialEnergyMeshStiffness:
    """The curve of a modulus ``scale`` times the reference's: every value times ``scale``."""
    k0, k1 = model.start_values * scale, model.end_values * scale
    for arr in (k0, k1):
        arr.setflags(write=False)
    return dataclasses.replace(
        model,
        k_min=model.k_min * scale,
        k_max=model.k_max * scale,
        start_values=k0,
        end_values=k1,
    )


def clear_cache() -> None:
    """Empty the cache of built stiffness curves (benchmarks time a cold build)."""
    _build.cache_clear()
    _healthy_pair_curve.cache_clear()
    _healthy_tooth.cache_clear()
    check_teeth.cache_clear()


@lru_cache(maxsize=512)
def _build(
    params: GearboxParams, fault: ToothFault | None, nodes_per_pitch: int, root: str
) -> PotentialEnergyMeshStiffness:
    eps = geometry(params).contact_ratio
    period = params.pinion_teeth if fault is not None else 1
    healthy = _healthy_pair_curve(params, nodes_per_pitch, root)
    faulty = _pair_curve(params, nodes_per_pitch, fault, root) if fault is not None else healthy
    first = -math.ceil(eps)  # earliest mesh period whose pair may still be in contact
    starts = np.arange(first, period)
    curves = [faulty if c % period == 0 and fault is not None else healthy for c in starts]
    breaks = curve_breaks(period, [c + curve[0] for c, curve in zip(starts, curves, strict=True)])
    mids = 0.5 * (breaks[:-1] + breaks[1:])
    k0 = np.zeros(mids.size)
    k1 = np.zeros(mids.size)
    for c, (nodes, v0, v1) in zip(starts, curves, strict=True):
        u = mids - c
        on = (u >= 0.0) & (u < eps)
        j = np.clip(np.searchsorted(nodes, u[on], side="right") - 1, 0, v0.size - 1)
        span = nodes[j + 1] - nodes[j]
        for out, end in ((k0, breaks[:-1]), (k1, breaks[1:])):
            w = (end[on] - c - nodes[j]) / span
            out[on] += v0[j] * (1.0 - w) + v1[j] * w
    edges = None if fault is None else fault.contact_edges(contact_path(params))
    description = {
        "method": "potential energy (Hertz, bending, shear, axial, Sainsot foundation)",
        "contact_ratio": eps,
        "nodes_per_pitch": nodes_per_pitch,
        "root": root,
        "fault": None if fault is None else {"kind": type(fault).__name__, **vars(fault)},
    }
    return assemble_curve(eps, period, breaks, k0, k1, edges, description)


def curve_breaks(period: int, shifted: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """The breaks of a mesh curve over ``period`` mesh periods: 0, the period and every
    pair's nodes shifted to its mesh period (``shifted``) that fall inside, sorted, with
    those closer than :data:`PHASE_TOLERANCE` merged."""
    breaks = np.concatenate([[0.0, float(period)], *shifted])
    breaks = np.unique(breaks[(breaks >= 0.0) & (breaks <= period)])
    breaks = breaks[np.concatenate([[True], np.diff(breaks) > PHASE_TOLERANCE])]
    breaks[-1] = float(period)
    return breaks


def assemble_curve(
    eps: float,
    period: int,
    breaks: NDArray[np.float64],
    k0: NDArray[np.float64],
    k1: NDArray[np.float64],
    edges: tuple[float, float] | None,
    description: dict,
) -> PotentialEnergyMeshStiffness:
    """The read-only curve of the segments' start and end values ``k0``, ``k1`` between
    ``breaks``, with its jumps: where a pair enters (each period's start), where one
    leaves (eps's fraction later) and a spall's ``edges``."""
    frac = eps - math.floor(eps)
    jumps = [np.arange(period, dtype=float)]
    if frac > PHASE_TOLERANCE:
        jumps.append(np.arange(period) + frac)
    if edges is not None:
        jumps.append(np.mod(np.array(edges), period))
    jumps = np.unique(np.mod(np.concatenate(jumps), period))
    both = np.concatenate([k0, k1])
    for arr in (breaks, k0, k1, jumps):
        arr.setflags(write=False)
    return PotentialEnergyMeshStiffness(
        k_min=float(both.min()),
        k_max=float(both.max()),
        contact_ratio=float(eps),
        breaks=breaks,
        start_values=k0,
        end_values=k1,
        tooth_period=period,
        jumps=jumps,
        description=description,
    )


def build_potential_energy(
    params: GearboxParams,
    contact_ratio: float | None = None,
    fault: ToothFault | None = None,
    root: str = "generated",
) -> PotentialEnergyMeshStiffness:
    """Registry builder: the stiffness of the teeth that have ``contact_ratio``.

    One meaning of a contact ratio everywhere (simulator, environments, study): the
    params' own teeth when it is None or within :data:`CONTACT_RATIO_TOLERANCE` of
    theirs, else equal addenda that give it with dedendum h_a + 0.25
    (:func:`gear_env.model.geometry.equal_addenda`).
    """
    return potential_energy_mesh(teeth_for_contact_ratio(params, contact_ratio), fault, root=root)


def teeth_for_contact_ratio(params: GearboxParams, contact_ratio: float | None) -> GearboxParams:
    """The teeth a geometric model reads ``contact_ratio`` as: ``params``' own when it is
    None or within :data:`CONTACT_RATIO_TOLERANCE` of theirs, else equal addenda that
    give it (:func:`gear_env.model.geometry.equal_addenda`)."""
    if contact_ratio is not None:
        own = geometric_contact_ratio(params)
        if abs(real_number("contact_ratio", contact_ratio) - own) > CONTACT_RATIO_TOLERANCE:
            return equal_addenda(params, contact_ratio)
    return params


#: The tooth root of each registered geometric mesh model.
MESH_ROOTS = {
    "potential_energy": "generated",
    "potential_energy_radial": "radial",
    "potential_energy_wb": "generated",
}


def reachable_contact_ratio(params: GearboxParams, mesh: str = "potential_energy") -> float:
    """Upper end of the contact ratios the equal-addenda teeth of ``params`` reach, exclusive.

    The family of :func:`gear_env.model.geometry.equal_addenda` (dedendum h_a + 0.25)
    ends at tip interference (:func:`gear_env.model.geometry.max_contact_ratio`) and,
    with the generated root (``mesh="potential_energy"``), where the start of active
    profile of a gear falls below its form circle
    (:func:`gear_env.model.tooth_form.tooth_form_problems`): the deeper rack of longer
    teeth undercuts a small pinion. Found by Brent's method on the least radial margin
    between the two to 1e-12 (cached per geometry).

    Examples
    --------
    >>> from gear_env import GearboxParams
    >>> p = GearboxParams.paper()
    >>> round(reachable_contact_ratio(p, "potential_energy_radial"), 4)
    2.0567
    >>> round(reachable_contact_ratio(p), 4)
    1.9516
    """
    if mesh not in MESH_ROOTS:
        raise InputError(f"mesh must be one of {', '.join(MESH_ROOTS)}, got {mesh!r}")
    return _reachable(geometry_key(params), MESH_ROOTS[mesh])


@lru_cache(maxsize=64)
def _reachable(params: GearboxParams, root: str) -> float:
    limit = max_contact_ratio(params)[0]
    if root == "radial":
        return limit

    def margin(eps: float) -> float:
        teeth = equal_addenda(params, eps)
        low = geometry(teeth).lowest_contact_radius
        return min(low[i] - t.form_radius for i, t in enumerate(generated_teeth(teeth)))

    top = limit - 1e-9
    if margin(top) >= 0.0:
        return limit
    low = geometric_contact_ratio(params)
    if not margin(low) > 0.0:
        return low
    return float(brentq(margin, low, top, xtol=1e-12))


def build_potential_energy_radial(
    params: GearboxParams, contact_ratio: float | None = None, fault: ToothFault | None = None
) -> PotentialEnergyMeshStiffness:
    """Registry builder of ``mesh="potential_energy_radial"``: :func:`build_potential_energy`
    with the radial flank below the base circle (the model of release 0.1)."""
    return build_potential_energy(
        params, contact_ratio, fault, root=MESH_ROOTS["potential_energy_radial"]
    )

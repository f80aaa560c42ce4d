"""Involute spur-gear geometry: contact ratio from the addendum and its inverse.

External spur pair, standard centre distance a = m (N1 + N2) / 2, no profile shift,
zero backlash. With r = m N / 2, r_b = r cos(alpha) and the tip radius r_a = r + h_a m,

    eps = [sqrt(ra1^2 - rb1^2) + sqrt(ra2^2 - rb2^2) - a sin(alpha)] / (pi m cos(alpha)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from scipy.optimize import brentq

from gear_env.support.validation import InputError, real_number

__all__ = [
    "CONTACT_RATIO_TOLERANCE",
    "TIP_CLEARANCE",
    "GearGeometry",
    "ToothedPair",
    "addendum_for_contact_ratio",
    "check_contact_ratio",
    "check_geometry",
    "contact_ratio",
    "contact_ratio_limit",
    "equal_addenda",
    "full_round_tip_radius",
    "geometry",
    "geometry_problems",
    "involute",
    "max_contact_ratio",
]


#: Two contact ratios closer than this stand for the same teeth (a contact ratio given
#: with the geometry's own, to the digits one writes, means that geometry).
CONTACT_RATIO_TOLERANCE = 1e-4
#: Tip clearance of :func:`equal_addenda`, modules: dedendum = addendum + this.
TIP_CLEARANCE = 0.25


@runtime_checkable
class ToothedPair(Protocol):
    """What the geometry needs of a gear pair (:class:`GearboxParams` has it all)."""

    module: float
    pinion_teeth: int
    gear_teeth: int
    pressure_angle_deg: float
    pinion_addendum_coefficient: float
    gear_addendum_coefficient: float
    dedendum_coefficient: float
    rack_tip_radius_coefficient: float

    @property
    def pressure_angle(self) -> float: ...

    def replace(self, **changes: object) -> ToothedPair: ...


def full_round_tip_radius(pressure_angle: float, addendum: float) -> float:
    """Largest tip radius a basic rack of this addendum can have (a full round tip), modules.

    The tip circle touches both flanks and the tip line: the rack tooth's half width at
    its tip, pi/4 - h_fP tan(alpha), divided by 1/cos(alpha) - tan(alpha).

    Examples
    --------
    >>> round(full_round_tip_radius(math.radians(20.0), 1.25), 4)
    0.4719
    """
    half_tip = math.pi / 4.0 - addendum * math.tan(pressure_angle)
    return half_tip / (1.0 / math.cos(pressure_angle) - math.tan(pressure_angle))


def involute(angle: float) -> float:
    """The involute function inv(alpha) = tan(alpha) - alpha, rad."""
    return math.tan(angle) - angle


@dataclass(frozen=True)
class GearGeometry:
    """Derived geometry of the pair (all lengths in m, angles in rad).

    Attributes
    ----------
    centre_distance : float
        a = m (N1 + N2) / 2.
    pitch_radius, base_radius, tip_radius, root_radius : tuple of float
        (pinion, gear).
    path_of_contact : float
        Length of the line of action between the tips, m.
    base_pitch : float
        pi m cos(alpha), m.
    contact_ratio : float
        path_of_contact / base_pitch.
    tip_thickness : tuple of float
        Circular tooth thickness at the tip circle, m (0 for a pointed tooth).
    lowest_contact_radius : tuple of float
        Radius of the lowest point of contact on each flank, m.
    clearance : tuple of float
        Radial clearance between each gear's tip and the other's root, m.
    """

    centre_distance: float
    pitch_radius: tuple[float, float]
    base_radius: tuple[float, float]
    tip_radius: tuple[float, float]
    root_radius: tuple[float, float]
    path_of_contact: float
    base_pitch: float
    contact_ratio: float
    tip_thickness: tuple[float, float]
    lowest_contact_radius: tuple[float, float]
    clearance: tuple[float, float]


def _tip_thickness(
    r: float, rb: float, ra: float, m: float, alpha: float, x: float = 0.0
) -> float:
    alpha_a = math.acos(min(rb / ra, 1.0))
    half = math.pi * m / (4.0 * r) + x * m * math.tan(alpha) / r
    return 2.0 * ra * (half + involute(alpha) - involute(alpha_a))


def _geometry(
    m: float, n1: int, n2: int, alpha: float, ha1: float, ha2: float, hf: float, x: float = 0.0
) -> GearGeometry:
    r = (m * n1 / 2.0, m * n2 / 2.0)
    rb = (r[0] * math.cos(alpha), r[1] * math.cos(alpha))
    shift = (x, -x)  # V-zero: the pinion's x, the gear's -x
    ra = (r[0] + (ha1 + shift[0]) * m, r[1] + (ha2 + shift[1]) * m)
    rf = (r[0] - (hf - shift[0]) * m, r[1] - (hf - shift[1]) * m)
    a = r[0] + r[1]
    # Tip radii below the base circle have no involute: treat the reach as zero.
    reach = tuple(math.sqrt(max(ra[i] ** 2 - rb[i] ** 2, 0.0)) for i in range(2))
    line = a * math.sin(alpha)
    path = reach[0] + reach[1] - line
    pb = math.pi * m * math.cos(alpha)
    # Lowest contact point on gear i is where the other gear's tip meets the line.
    low = tuple(math.sqrt(rb[i] ** 2 + max(line - reach[1 - i], 0.0) ** 2) for i in range(2))
    thick = tuple(_tip_thickness(r[i], rb[i], ra[i], m, alpha, shift[i]) for i in range(2))
    clear = ((hf - ha2) * m, (hf - ha1) * m)
    return GearGeometry(
        centre_distance=a,
        pitch_radius=r,
        base_radius=rb,
        tip_radius=ra,
        root_radius=rf,
        path_of_contact=path,
        base_pitch=pb,
        contact_ratio=path / pb,
        tip_thickness=thick,
        lowest_contact_radius=low,
        clearance=clear,
    )


def geometry(params: ToothedPair) -> GearGeometry:
    """Derived geometry of the pair described by ``params``."""
    return _geometry(
        params.module,
        params.pinion_teeth,
        params.gear_teeth,
        params.pressure_angle,
        params.pinion_addendum_coefficient,
        params.gear_addendum_coefficient,
        params.dedendum_coefficient,
        getattr(params, "profile_shift", 0.0),
    )


def contact_ratio(params: ToothedPair) -> float:
    """Transverse contact ratio of the pair from its addenda, dimensionless.

    Examples
    --------
    >>> from gear_env import GearboxParams
    >>> round(contact_ratio(GearboxParams.paper()), 4)
    1.6456
    """
    return geometry(params).contact_ratio


def geometry_problems(params: ToothedPair) -> list[str]:
    """List what makes the geometry infeasible (empty when it is feasible).

    Checks tip interference (a tip reaching past the other gear's interference point,
    i.e. contact below its base circle), contact below the root circle, a pointed or
    undercut tip (tip thickness <= 0) and missing tip-root clearance.
    :class:`GearboxParams` refuses a geometry with any of them, so for a constructed
    ``params`` this list is empty; :func:`addendum_for_contact_ratio` uses the same
    checks on a candidate design.
    """
    return _problems(geometry(params), params.pressure_angle, params.dedendum_coefficient)


def _problems(g: GearGeometry, alpha: float, hf: float) -> list[str]:
    names = ("pinion", "gear")
    line = g.centre_distance * math.sin(alpha)
    problems = []
    for i in range(2):
        other = 1 - i
        reach = math.sqrt(max(g.tip_radius[other] ** 2 - g.base_radius[other] ** 2, 0.0))
        if reach > line:
            problems.append(
                f"tip interference: the {names[other]} tip reaches {reach * 1e3:.3f} mm along "
                f"the line of action, beyond the {names[i]} interference point at "
                f"{line * 1e3:.3f} mm"
            )
        elif g.lowest_contact_radius[i] < g.root_radius[i]:
            problems.append(
                f"contact below the {names[i]} root circle "
                f"({g.lowest_contact_radius[i] * 1e3:.3f} mm < {g.root_radius[i] * 1e3:.3f} mm)"
            )
        if g.tip_thickness[i] <= 0.0:
            problems.append(
                f"pointed {names[i]} tooth: tip thickness {g.tip_thickness[i] * 1e3:.3f} mm"
            )
        if g.clearance[i] <= 0.0:
            problems.append(
                f"no clearance at the {names[other]} root: {names[i]} addendum reaches "
                f"{-g.clearance[i] * 1e3:.3f} mm past it (dedendum_coefficient={hf})"
            )
    return problems


def check_geometry(params: ToothedPair) -> None:
    """Raise :class:`ValueError` listing every problem of :func:`geometry_problems`."""
    problems = geometry_problems(params)
    if problems:
        raise InputError("infeasible gear geometry: " + "; ".join(problems))


def _unshifted(params: ToothedPair, what: str) -> None:
    """The equal-addenda family is of unshifted teeth: refuse a profile shift."""
    x = getattr(params, "profile_shift", 0.0)
    if x != 0.0:
        raise InputError(
            f"{what} describes unshifted teeth (the equal-addenda family); got profile_shift={x!r}"
        )


def max_contact_ratio(params: ToothedPair) -> tuple[float, float]:
    """Largest contact ratio of equal addenda before tip interference, and its h_a.

    The common addendum coefficient at which the first tip reaches the other gear's
    interference point (the tangency point of the line of action with its base circle).

    Examples
    --------
    >>> from gear_env import GearboxParams
    >>> eps, h = max_contact_ratio(GearboxParams.paper())
    >>> round(eps, 4), round(h, 4)
    (2.0567, 1.2962)
    """
    _unshifted(params, "max_contact_ratio")
    m, n1, n2 = params.module, params.pinion_teeth, params.gear_teeth
    alpha, hf = params.pressure_angle, params.dedendum_coefficient
    line = (m * (n1 + n2) / 2.0) * math.sin(alpha)
    h_max = min(
        (math.hypot(r * math.cos(alpha), line) - r) / m for r in (m * n1 / 2.0, m * n2 / 2.0)
    )
    return _geometry(m, n1, n2, alpha, h_max, h_max, hf).contact_ratio, h_max


def contact_ratio_limit(params: ToothedPair) -> float:
    """Upper bound of any contact ratio of this pair of teeth: (N1 + N2) tan(alpha) / (2 pi).

    The path of contact cannot extend past the two points where the line of action
    touches the base circles (beyond them the involutes would interfere), so it is at
    most a sin(alpha) long, and eps = path / (pi m cos(alpha)) is at most this, whatever
    the addenda. The models that take a contact ratio apart from the geometry (the paper's
    rectangular and Fourier stiffness) refuse larger values with it.

    Examples
    --------
    >>> from gear_env import GearboxParams
    >>> round(contact_ratio_limit(GearboxParams.paper()), 4)
    3.8812
    """
    return (
        (params.pinion_teeth + params.gear_teeth)
        * math.tan(params.pressure_angle)
        / (2.0 * math.pi)
    )


def check_contact_ratio(params: ToothedPair, value: object, name: str = "contact_ratio") -> float:
    """``value`` as a float if it is a contact ratio this pair can have at all.

    1 <= eps <= :func:`contact_ratio_limit` (to the 4 digits the message prints); the one
    check of a contact ratio given apart from the teeth (the paper's models, the
    environments' operating points). Raises :class:`InputError` naming ``name``.
    """
    return real_number(name, value, low=1.0, high=round(contact_ratio_limit(params), 4))


def addendum_for_contact_ratio(params: ToothedPair, contact_ratio: float) -> float:
    """Common addendum coefficient h_a (both gears) that gives ``contact_ratio``.

    Solves eps(h_a) = contact_ratio by Brent's method (eps grows monotonically with
    h_a), then checks the resulting geometry with :func:`geometry_problems`.

    Parameters
    ----------
    params : GearboxParams
        Module, teeth, pressure angle and dedendum are taken from here; its addenda are
        ignored.
    contact_ratio : float
        Target transverse contact ratio, >= 1.

    Returns
    -------
    float
        h_a in modules (addendum = h_a x module, m). Apply it with
        ``params.replace(pinion_addendum_coefficient=h, gear_addendum_coefficient=h)``.

    Raises
    ------
    ValueError
        If the target is not finite or below 1, cannot be reached before tip
        interference, or the geometry that reaches it is infeasible (pointed tooth, no
        clearance with the given dedendum).

    Examples
    --------
    >>> from gear_env import GearboxParams
    >>> p = GearboxParams.paper()
    >>> round(addendum_for_contact_ratio(p, 1.6456), 3)
    1.0
    """
    if not isinstance(params, ToothedPair):
        raise InputError(f"params must be a GearboxParams, got {type(params).__name__}")
    _unshifted(params, "addendum_for_contact_ratio")
    eps = real_number("contact_ratio", contact_ratio, low=1.0)
    m, n1, n2, alpha = params.module, params.pinion_teeth, params.gear_teeth, params.pressure_angle
    hf = params.dedendum_coefficient

    def eps_of(h: float) -> float:
        return _geometry(m, n1, n2, alpha, h, h, hf).contact_ratio - eps

    eps_max, h_max = max_contact_ratio(params)
    if eps_max < eps:
        raise InputError(
            f"contact_ratio {eps} is out of reach for {n1}/{n2} teeth at "
            f"{params.pressure_angle_deg} deg: tip interference first at "
            f"eps = {eps_max:.4f} (h_a = {h_max:.4f})"
        )
    h = brentq(eps_of, 1e-6, h_max, xtol=1e-14, rtol=1e-14)
    problems = _problems(_geometry(m, n1, n2, alpha, h, h, hf), alpha, hf)
    if problems:
        raise InputError(
            f"contact_ratio {eps} needs h_a = {h:.4f}, an infeasible geometry: "
            + "; ".join(problems)
        )
    return h


def equal_addenda(
    params: ToothedPair, contact_ratio: float, clearance: float = TIP_CLEARANCE
) -> ToothedPair:
    """``params`` with the equal addenda that give ``contact_ratio``, dedendum h_a + clearance.

    The meaning of a contact ratio for the models that take it from the teeth (the
    potential-energy stiffness, in the simulator, the environments and the study). The
    cutting rack's addendum is the new dedendum; its tip radius
    (``rack_tip_radius_coefficient``) is kept where it fits that rack, else it is the
    full round tip (:func:`full_round_tip_radius`; ISO 53 profile D's choice for deep
    teeth: h_fP 1.4, rho_fP 0.39).

    Raises
    ------
    InputError
        If the contact ratio is out of reach (tip interference) or the teeth are
        infeasible (pointed tips).
    """
    # The contact ratio does not depend on the dedendum: solve with a deep one, then set it.
    deep = params.replace(dedendum_coefficient=max(params.dedendum_coefficient, 2.0))
    h = addendum_for_contact_ratio(deep, contact_ratio)
    rounded = full_round_tip_radius(params.pressure_angle, h + clearance)
    return params.replace(
        pinion_addendum_coefficient=h,
        gear_addendum_coefficient=h,
        dedendum_coefficient=h + clearance,
        rack_tip_radius_coefficient=min(params.rack_tip_radius_coefficient, rounded),
    )

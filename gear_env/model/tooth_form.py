"""The tooth a basic rack generates: involute flank, trochoid root fillet, undercut.

A hob or a rack cutter is a basic rack (ISO 53): straight flanks at the pressure angle
alpha, an addendum h_fP (it cuts the gear's root circle) and a tip rounded to the
radius rho_fP. Rolling the rack's pitch line without slip on the gear's pitch circle,
its straight flank envelops the involute, and its rounded tip envelops the root fillet
(a trochoid's parallel curve) and the root circle. Conventions and equations:
docs/model.md ("The generated tooth form"). Lengths in m, angles in rad; rack
dimensions in modules.

Frame of one tooth: origin at the gear centre, the tooth's centre line along +y, the
flank described here on the +x side. A point's half thickness is its x, its station
along the centre line its y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq

from gear_env.model.geometry import ToothedPair, full_round_tip_radius, geometry, involute
from gear_env.model.params import ISO_53_A_TIP_RADIUS
from gear_env.support.validation import InputError, integer, real_number

__all__ = [
    "ISO_53_A_TIP_RADIUS",
    "BasicRack",
    "GearCircles",
    "GeneratedTooth",
    "full_round_tip_radius",
    "generated_teeth",
    "rack_of",
    "tooth_form_problems",
]


@dataclass(frozen=True)
class BasicRack:
    """A basic rack (the cutter's profile), dimensions in modules.

    Parameters
    ----------
    pressure_angle : float
        Flank angle alpha, rad, in (0, pi/4).
    addendum : float
        h_fP: how far the rack's tip reaches below its pitch line, modules (the gear's
        dedendum; 1.25 for ISO 53 profile A).
    tip_radius : float
        rho_fP, modules, in (0, :func:`full_round_tip_radius`] (0.38 for profile A).

    Raises
    ------
    InputError
        On a value out of range, naming it; a tip radius that does not fit the rack's
        tip names the largest that does.
    """

    pressure_angle: float
    addendum: float
    tip_radius: float = ISO_53_A_TIP_RADIUS

    def __post_init__(self) -> None:
        real_number(
            "rack pressure_angle",
            self.pressure_angle,
            low=0.0,
            high=math.pi / 4,
            low_open=True,
            high_open=True,
        )
        real_number("rack addendum", self.addendum, low=0.0, low_open=True)
        real_number("rack tip_radius", self.tip_radius, low=0.0, low_open=True)
        limit = full_round_tip_radius(self.pressure_angle, self.addendum)
        if not limit > 0.0:
            raise InputError(
                f"rack addendum {self.addendum} modules at {math.degrees(self.pressure_angle):g}"
                " deg leaves the rack tooth pointed before its tip"
            )
        if self.tip_radius > limit * (1.0 + 1e-12):
            raise InputError(
                f"rack tip_radius {self.tip_radius} modules does not fit a rack of addendum "
                f"{self.addendum} at {math.degrees(self.pressure_angle):g} deg: the full "
                f"round tip is {limit:.4f} modules"
            )


class GearCircles:
    """Pitch and base circle of a gear with ``teeth``, ``module`` and ``pressure_angle``
    (a mixin of the tooth descriptions)."""

    teeth: int
    module: float
    pressure_angle: float

    @property
    def pitch_radius(self) -> float:
        """r = m z / 2, m."""
        return self.module * self.teeth / 2.0

    @property
    def base_radius(self) -> float:
        """r_b = r cos(alpha), m."""
        return self.pitch_radius * math.cos(self.pressure_angle)


#: Angle (rad) within which the fillet's polar angle and the involute's count as equal at
#: the base circle. Just past the onset of undercut the fillet crosses the involute at the
#: base circle itself: for the paper's 19-tooth pinion the computed gap there is 0.0 at
#: 17 nm of undercut (eps 1.80286), -6.5e-15 rad at 0.33 um, -2.2e-7 rad at 0.1 mm. A
#: gap of exactly 0 was refused as "not modelled" (a PPO run on the design task found
#: one); within the tolerance the form circle is the base circle.
FORM_ANGLE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class GeneratedTooth(GearCircles):
    """One gear's tooth as ``rack`` generates it.

    Parameters
    ----------
    teeth : int
        Number of teeth z, >= 5.
    module : float
        m, m.
    rack : BasicRack
    profile_shift : float
        x, modules (the rack's pitch line is x m off the pitch circle, outward for
        x > 0). A pair's are ``GearboxParams.profile_shift`` and its negative.

    Notes
    -----
    With the rack tip's centre at (u_c, v_c) in the rack frame (u along the rack from
    the tooth's centre line, v from the rack's pitch line, both m):
    v_c = (rho - h_fP) m, u_c = pi m / 4 + rho m / cos(alpha) - v_c tan(alpha) and
    A = x m + v_c (the centre's height over the rolling line, the pitch circle), the
    point of the tip circle with normal angle gamma (alpha <= gamma <= pi/2) touches the
    gear when the rack has moved by s = A cot(gamma) - u_c (its normal then passes
    through the pitch point), i.e. when the gear has turned by phi = s / r. Its
    gear-frame position is that world point, (A cot(gamma) - rho cos(gamma),
    r + A - rho sin(gamma)), turned back by phi.

    Examples
    --------
    >>> t = GeneratedTooth(19, 25.4e-3 / 8, BasicRack(math.radians(20.0), 1.25))
    >>> round(t.root_half_angle, 4), round(t.form_radius * 1e3, 3), t.undercut < 0
    (0.1586, 28.362, True)
    """

    teeth: int
    module: float
    rack: BasicRack
    profile_shift: float = 0.0

    def __post_init__(self) -> None:
        integer("teeth", self.teeth, low=5)
        real_number("module", self.module, low=0.0, low_open=True)
        if not isinstance(self.rack, BasicRack):
            raise InputError(f"rack must be a BasicRack, got {type(self.rack).__name__}")
        real_number("profile_shift", self.profile_shift)
        if not self.root_radius > 0.0:
            raise InputError(
                f"the rack cuts through the gear centre: root radius {self.root_radius:.3g} m"
            )

    # ----------------------------------------------------------------- circles
    @property
    def pressure_angle(self) -> float:
        """alpha, rad."""
        return self.rack.pressure_angle

    @property
    def root_radius(self) -> float:
        """r_f = r - (h_fP - x) m: the rack's tip line rolls it, m."""
        return self.pitch_radius - (self.rack.addendum - self.profile_shift) * self.module

    @property
    def base_half_angle(self) -> float:
        """psi_b: the involute's half angle at the base circle, rad.

        pi/(2z) + inv(alpha) + 2 x tan(alpha)/z.
        """
        alpha = self.pressure_angle
        return (
            math.pi / (2.0 * self.teeth)
            + involute(alpha)
            + 2.0 * self.profile_shift * math.tan(alpha) / self.teeth
        )

    @property
    def _tip_centre(self) -> tuple[float, float]:
        m, alpha, rho = self.module, self.pressure_angle, self.rack.tip_radius * self.module
        v_c = (self.rack.tip_radius - self.rack.addendum) * m
        # The rack's flank is u + v tan(alpha) = pi m / 4 in its own frame (v from its
        # reference line); the tip circle touches it and the tip line.
        u_c = math.pi * m / 4.0 + rho / math.cos(alpha) - v_c * math.tan(alpha)
        return u_c, v_c

    @property
    def root_half_angle(self) -> float:
        """theta_f: half angle where the fillet meets the root circle, u_c / r, rad."""
        return self._tip_centre[0] / self.pitch_radius

    @property
    def undercut(self) -> float:
        """How far the rack flank reaches past the interference point, m (> 0: undercut).

        The flank ends (at the tip rounding) h_fP - rho (1 - sin alpha) - x modules below
        the rolling line; the involute is generated down to the base circle only while
        that is at most r sin^2(alpha).
        """
        alpha, m = self.pressure_angle, self.module
        depth = (self.rack.addendum - self.rack.tip_radius * (1.0 - math.sin(alpha))) * m
        depth -= self.profile_shift * m
        return depth - self.pitch_radius * math.sin(alpha) ** 2

    # ----------------------------------------------------------------- fillet
    def fillet(self, gamma: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """Points of the root fillet at the rack tip's normal angle(s) ``gamma``, rad.

        Returns
        -------
        h, y, dh, dy : ndarray
            Half thickness and station along the centre line (m), and their
            derivatives with respect to gamma (m/rad). gamma = pi/2 is the root-circle
            end, gamma = alpha the flank end.
        """
        g = np.asarray(gamma, dtype=float)
        u_c, v_c = self._tip_centre
        r, rho = self.pitch_radius, self.rack.tip_radius * self.module
        a = self.profile_shift * self.module + v_c
        sin_g, cos_g = np.sin(g), np.cos(g)
        cot = cos_g / sin_g
        phi = (a * cot - u_c) / r
        xw = a * cot - rho * cos_g
        yw = r + a - rho * sin_g
        dxw = -a / sin_g**2 + rho * sin_g
        dyw = -rho * cos_g
        dphi = -a / (r * sin_g**2)
        c, s = np.cos(phi), np.sin(phi)
        h = xw * c - yw * s
        y = xw * s + yw * c
        dh = dxw * c - dyw * s - dphi * y
        dy = dxw * s + dyw * c + dphi * h
        return h, y, dh, dy

    def _fillet_polar(self, gamma: float) -> tuple[float, float]:
        h, y, _, _ = self.fillet(gamma)
        return float(math.hypot(h, y)), float(math.atan2(h, y))

    def involute_half_angle(self, radius: ArrayLike) -> NDArray[np.float64]:
        """Half angle of the involute flank at ``radius`` (>= r_b), rad."""
        rad = np.asarray(radius, dtype=float)
        alpha_r = np.arccos(np.minimum(self.base_radius / rad, 1.0))
        return self.base_half_angle - (np.tan(alpha_r) - alpha_r)

    @cached_property
    def _form(self) -> tuple[float, float]:
        """(gamma, radius) where the fillet joins the involute."""
        alpha = self.pressure_angle
        if self.undercut <= 0.0:
            # The flank end of the tip rounding generates the involute's lowest point:
            # the fillet meets it there, tangentially.
            return alpha, self._fillet_polar(alpha)[0]
        # Undercut: the fillet cuts into the involute; the flank is the involute above
        # the crossing and the fillet below it.
        rb = self.base_radius

        def outside(g: float) -> float:
            radius, psi = self._fillet_polar(g)
            return psi - float(self.involute_half_angle(radius))

        g_base = brentq(lambda g: self._fillet_polar(g)[0] - rb, alpha, math.pi / 2, xtol=1e-15)
        at_base = outside(g_base)
        if 0.0 <= at_base <= FORM_ANGLE_TOLERANCE:
            # The onset of undercut (tens of nm): the crossing is at the base circle within
            # the rounding of the two angles, so the form circle is the base circle.
            return g_base, rb
        if not at_base < 0.0:
            raise InputError(
                f"{self.teeth} teeth: the undercut fillet does not cross the involute above "
                "the base circle; this tooth form is not modelled"
            )
        at_alpha = outside(alpha)
        if at_alpha <= 0.0:
            # The same onset seen from the flank end: the two angles there differ by their
            # rounding only (g_base - alpha is 1e-12 rad or less), and the crossing is it.
            if at_alpha < -FORM_ANGLE_TOLERANCE:
                raise InputError(
                    f"{self.teeth} teeth: the fillet starts inside the involute; this tooth "
                    "form is not modelled"
                )
            return alpha, self._fillet_polar(alpha)[0]
        g = brentq(outside, alpha, g_base, xtol=1e-15)
        return g, self._fillet_polar(g)[0]

    @property
    def form_gamma(self) -> float:
        """Rack-tip normal angle that generates the top of the fillet, rad."""
        return self._form[0]

    @property
    def form_radius(self) -> float:
        """Radius of the form circle, where the involute ends and the fillet begins, m."""
        return self._form[1]


def rack_of(params: ToothedPair) -> BasicRack:
    """The basic rack that cut both gears of ``params``: its pressure angle, addendum
    ``dedendum_coefficient`` (the root circles are the rack's) and tip radius
    ``rack_tip_radius_coefficient``."""
    return BasicRack(
        params.pressure_angle,
        params.dedendum_coefficient,
        params.rack_tip_radius_coefficient,
    )


def generated_teeth(params: ToothedPair) -> tuple[GeneratedTooth, GeneratedTooth]:
    """(pinion, gear) teeth of ``params`` as :func:`rack_of` generates them, with the
    profile shifts x_1 and -x_1 (``profile_shift``)."""
    rack = rack_of(params)
    x = getattr(params, "profile_shift", 0.0)
    return (
        GeneratedTooth(params.pinion_teeth, params.module, rack, x),
        GeneratedTooth(params.gear_teeth, params.module, rack, -x),
    )


def tooth_form_problems(params: ToothedPair) -> list[str]:
    """What makes the generated teeth of ``params`` unusable (empty when they are fine).

    The start of active profile (the lowest point of contact on each flank, from the
    other gear's tip) must lie on the involute, at or above the form circle; below it
    the teeth would meet on the fillet (interference with an undercut or a large
    fillet). An undercut that stays below the start of active profile is allowed and
    shows in :attr:`GeneratedTooth.undercut`.
    """
    names = ("pinion", "gear")
    g = geometry(params)
    problems = []
    for i, tooth in enumerate(generated_teeth(params)):
        sap = g.lowest_contact_radius[i]
        if sap < tooth.form_radius * (1.0 - 1e-12):
            cause = "undercut" if tooth.undercut > 0.0 else "root fillet"
            problems.append(
                f"{names[i]} contact starts at radius {sap * 1e3:.4f} mm, below its form "
                f"circle at {tooth.form_radius * 1e3:.4f} mm (the {cause} of the "
                f"{tooth.teeth}-tooth {names[i]} cut by the rack): the teeth would meet off "
                "the involute"
            )
    return problems

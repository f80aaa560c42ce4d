"""The outline of a whole gear body: every tooth as the rack generates it, and the bore.

Frame: origin at the gear centre, tooth 0's centre line along +y; tooth k's centre line
is turned by 2 pi k / z towards +x (clockwise). Each tooth's loaded flank is its +x
("right") flank. Lengths in m, angles in rad.

On that flank the involute point of roll parameter tau = tan(alpha_r) is the end of a
string unwound from the base circle at the half angle psi_b - tau; the line of action
through it is that string, and the mesh force pushes along it from the point towards
the base circle, into the tooth: direction (-cos(beta), -sin(beta)) in the tooth's own
frame with beta = tau - psi_b, the load angle of the potential-energy model. Tooth k's
flank crosses the same line at tau + 2 pi k / z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from gear_env.model.tooth_form import GeneratedTooth
from gear_env.support.validation import InputError, real_number

__all__ = ["FlankPoint", "GearBody", "ToothOutline", "turned"]


def turned(points: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """``points`` (n, 2) turned clockwise by ``angle`` (towards +x from +y)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.column_stack(
        [c * points[:, 0] + s * points[:, 1], -s * points[:, 0] + c * points[:, 1]]
    )


@dataclass(frozen=True)
class FlankPoint:
    """A point of contact on tooth ``tooth``'s loaded flank.

    Attributes
    ----------
    tooth : int
        Which tooth (0 is the one on +y).
    roll : float
        Roll parameter tau = tan(alpha_r) on that tooth's involute.
    point : ndarray, shape (2,)
        Its position in the body frame, m.
    direction : ndarray, shape (2,)
        The unit load direction (along the line of action, into the tooth).
    curvature_radius : float
        The involute's radius of curvature there, r_b tau, m.
    """

    tooth: int
    roll: float
    point: NDArray[np.float64]
    direction: NDArray[np.float64]
    curvature_radius: float


@dataclass(frozen=True)
class ToothOutline:
    """The pieces of one tooth's right half, from the tip's centre to the gap's middle.

    Attributes
    ----------
    tip, involute, fillet, root : ndarray, shape (n, 2)
        Points of the tip arc (from the centre line), the involute (tip to form circle),
        the fillet (form circle to root circle) and the root arc (to the middle of the
        gap), in tooth 0's frame, each piece starting where the previous one ends. The
        root arc is empty when the fillets of neighbouring teeth meet (they are then
        cut where they cross the gap's middle).
    """

    tip: NDArray[np.float64]
    involute: NDArray[np.float64]
    fillet: NDArray[np.float64]
    root: NDArray[np.float64]


@dataclass(frozen=True)
class GearBody:
    """A gear's body for the finite-element reference.

    Parameters
    ----------
    tooth : GeneratedTooth
        The tooth form (teeth, module, rack, profile shift).
    tip_radius : float
        r_a, m: above the form circle and below the pointed-tip radius.
    bore_radius : float
        m, below the root circle.
    """

    tooth: GeneratedTooth
    tip_radius: float
    bore_radius: float

    def __post_init__(self) -> None:
        t = self.tooth
        real_number("tip_radius", self.tip_radius, low=t.form_radius, low_open=True)
        real_number(
            "bore_radius",
            self.bore_radius,
            low=0.0,
            high=t.root_radius,
            low_open=True,
            high_open=True,
        )
        if not float(t.involute_half_angle(self.tip_radius)) > 0.0:
            raise InputError(
                f"tip_radius {self.tip_radius * 1e3:.4f} mm is above where the "
                f"{t.teeth}-tooth flanks meet: the tooth is pointed"
            )

    @property
    def teeth(self) -> int:
        """z."""
        return self.tooth.teeth

    @property
    def pitch_angle(self) -> float:
        """2 pi / z, rad."""
        return 2.0 * math.pi / self.teeth

    def roll_range(self) -> tuple[float, float]:
        """Roll parameters (tau) of the involute's ends, from the form circle to the tip."""
        rb = self.tooth.base_radius
        lo = math.sqrt(max(self.tooth.form_radius / rb, 1.0) ** 2 - 1.0)
        return lo, math.sqrt((self.tip_radius / rb) ** 2 - 1.0)

    def involute_point(self, roll: float) -> NDArray[np.float64]:
        """Tooth 0's right-flank involute point at roll parameter ``roll``, m."""
        r = self.tooth.base_radius * math.hypot(1.0, roll)
        psi = float(self.tooth.involute_half_angle(r))
        return np.array([r * math.sin(psi), r * math.cos(psi)])

    def flank_point(self, roll: float, tooth: int = 0) -> FlankPoint:
        """The contact point at ``roll`` on tooth ``tooth``'s right flank.

        Raises
        ------
        InputError
            When ``roll`` is off that tooth's involute.
        """
        lo, hi = self.roll_range()
        if not lo - 1e-12 <= roll <= hi + 1e-12:
            raise InputError(
                f"roll parameter {roll:.6f} is off the {self.teeth}-tooth involute "
                f"[{lo:.6f}, {hi:.6f}]"
            )
        roll = min(max(roll, lo), hi)
        beta = roll - self.tooth.base_half_angle
        local = self.involute_point(roll)[None, :]
        direction = np.array([[-math.cos(beta), -math.sin(beta)]])
        angle = tooth * self.pitch_angle
        # Directions turn like points about the origin.
        return FlankPoint(
            tooth=tooth,
            roll=roll,
            point=turned(local, angle)[0],
            direction=turned(direction, angle)[0],
            curvature_radius=self.tooth.base_radius * roll,
        )

    def outline(self, samples: int = 24) -> ToothOutline:
        """Tooth 0's right half as point pieces, ``samples`` points per piece (at least 4)."""
        if samples < 4:
            raise InputError(f"samples must be at least 4, got {samples}")
        t = self.tooth
        half_gap = math.pi / t.teeth
        ra = self.tip_radius
        psi_a = float(t.involute_half_angle(ra))
        ang = np.linspace(0.0, psi_a, samples)
        tip = np.column_stack([ra * np.sin(ang), ra * np.cos(ang)])
        lo, hi = self.roll_range()
        # Roll parameter spacing crowds points near the base circle, where the flank bends.
        rolls = np.linspace(hi, lo, samples)
        involute = np.array([self.involute_point(r) for r in rolls])
        g_form = t.form_gamma
        g_end = math.pi / 2.0
        polar_root = t.root_half_angle
        if polar_root > half_gap:
            # Neighbouring fillets cross before the root circle: end at the gap's middle.
            def beyond(g: float) -> float:
                h, y, _, _ = t.fillet(g)
                return math.atan2(float(h), float(y)) - half_gap

            g_end = brentq(beyond, g_form, g_end, xtol=1e-15)
        gam = np.linspace(g_form, g_end, samples)
        h, y, _, _ = t.fillet(gam)
        fillet = np.column_stack([h, y])
        if polar_root < half_gap:
            rf = t.root_radius
            ang = np.linspace(polar_root, half_gap, samples)
            root = np.column_stack([rf * np.sin(ang), rf * np.cos(ang)])
        else:
            root = np.zeros((0, 2))
        return ToothOutline(tip=tip, involute=involute, fillet=fillet, root=root)

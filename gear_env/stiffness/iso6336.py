"""ISO 6336-1 Method B mesh stiffness: the standard's reference for spur gears.

ISO 6336-1:2006, clause 9 (Method B), for external spur gears of solid steel bodies:
the single stiffness c' (largest stiffness of one tooth pair per unit face width) and
the mesh stiffness c_gamma_alpha (mean over the mesh cycle),

    q' = C1 + C2 / z1 + C3 / z2 + C4 x1 + C5 x1 / z1 + C6 x2 + C7 x2 / z2 + C8 x1^2
         + C9 x2^2 mm um/N,   C1 = 0.04723, C2 = 0.15551, C3 = 0.25791, C4 = -0.00635,
    C5 = -0.11654, C6 = -0.00193, C7 = -0.24188, C8 = 0.00529, C9 = 0.00182
    (x1 = ``profile_shift``, x2 = -x1)
    c' = (1 / q') C_M C_R C_B,     C_M = 0.8, C_R = 1 (solid bodies),
    C_B = [1 + 0.5 (1.2 - h_fP / m)] [1 - 0.02 (20 deg - alpha)],
    c_gamma_alpha = c' (0.75 eps_alpha + 0.25),

in N/(mm um) per mm of face width, for a line load F_t K_A / b of at least 100 N/mm;
below it the standard lowers both by the factor (F_t K_A / b / 100 N/mm)^0.25
(:attr:`IsoStiffness.low_load_factor`; F_t the nominal tangential force at the
reference circle, K_A = 1 here). Used to check the model
(docs/model.md, "Validation against ISO 6336-1") and reported beside it by
``spurgear reproduce``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gear_env.model.geometry import geometry
from gear_env.model.params import GearboxParams

__all__ = ["ISO_C1", "ISO_C2", "ISO_C3", "ISO_SHIFT_TERMS", "IsoStiffness", "iso_6336_stiffness"]

#: Coefficients of q', mm um/N (ISO 6336-1:2006, table 7): the unshifted terms ...
ISO_C1, ISO_C2, ISO_C3 = 0.04723, 0.15551, 0.25791
#: ... and those of the profile shifts x1, x2 (C4 to C9).
ISO_SHIFT_TERMS = (-0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182)
#: Theoretical-to-measured correction C_M and solid-body factor C_R.
ISO_CM, ISO_CR = 0.8, 1.0


@dataclass(frozen=True)
class IsoStiffness:
    """ISO 6336-1 Method B stiffness of a pair, N/m (for its whole face width).

    Attributes
    ----------
    single : float
        c' b: the largest stiffness of one tooth pair.
    mesh : float
        c_gamma_alpha b: the mean mesh stiffness.
    contact_ratio : float
        eps_alpha used for ``mesh``.
    line_load : float
        F_t / b at the params' motor torque, N/mm (F_t = M_1 / r_1).
    """

    single: float
    mesh: float
    contact_ratio: float
    line_load: float = math.nan

    @property
    def low_load_factor(self) -> float:
        """(F_t / b / 100 N/mm)^0.25 below 100 N/mm, else 1: the standard's reduction
        of c' and c_gamma for light loads (1 when the line load is unknown)."""
        if not math.isfinite(self.line_load) or self.line_load >= 100.0:
            return 1.0
        return (self.line_load / 100.0) ** 0.25

    @property
    def single_at_load(self) -> float:
        """:attr:`single` times :attr:`low_load_factor`, N/m."""
        return self.single * self.low_load_factor

    @property
    def mesh_at_load(self) -> float:
        """:attr:`mesh` times :attr:`low_load_factor`, N/m."""
        return self.mesh * self.low_load_factor


def iso_6336_stiffness(params: GearboxParams, face_width: float | None = None) -> IsoStiffness:
    """ISO 6336-1:2006 Method B single and mean mesh stiffness of ``params``' pair, N/m.

    Parameters
    ----------
    params : GearboxParams
        Teeth, pressure angle, dedendum (the rack's addendum h_fP) and face width.
    face_width : float, optional
        m; default ``params.face_width``.

    Examples
    --------
    >>> from gear_env import GearboxParams
    >>> iso = iso_6336_stiffness(GearboxParams.paper())
    >>> f"{iso.single:.4g}", f"{iso.mesh:.4g}", round(iso.contact_ratio, 4)
    ('2.053e+08', '3.047e+08', 1.6456)
    >>> round(iso.line_load, 1), round(iso.low_load_factor, 3), f"{iso.mesh_at_load:.4g}"
    (24.7, 0.705, '2.147e+08')
    """
    width = params.face_width if face_width is None else face_width
    z1, z2 = params.pinion_teeth, params.gear_teeth
    q = ISO_C1 + ISO_C2 / z1 + ISO_C3 / z2
    x1 = params.profile_shift
    if x1 != 0.0:
        x2 = -x1
        c4, c5, c6, c7, c8, c9 = ISO_SHIFT_TERMS
        q += c4 * x1 + c5 * x1 / z1 + c6 * x2 + c7 * x2 / z2 + c8 * x1**2 + c9 * x2**2
    c_b = (1.0 + 0.5 * (1.2 - params.dedendum_coefficient)) * (
        1.0 - 0.02 * (20.0 - params.pressure_angle_deg)
    )
    c_single = ISO_CM * ISO_CR * c_b / q  # N/(mm um) per mm = 1e9 N/m per m
    eps = geometry(params).contact_ratio
    scale = width * 1e9
    tangential = params.motor_torque / geometry(params).pitch_radius[0]
    return IsoStiffness(
        single=c_single * scale,
        mesh=c_single * (0.75 * eps + 0.25) * scale,
        contact_ratio=eps,
        line_load=tangential / (width * 1e3),
    )

"""Gearbox parameters: Table 1 of the paper in SI units, with validation and TOML I/O.

The one place where every physical constant of the gearbox lives. Derived quantities
(base radii, mesh-stiffness extremes, contact ratio) are computed from these fields and
never stored twice.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import tomli_w

from gear_env.support.validation import InputError, integer

__all__ = ["KMAX_REFERENCE_MODULUS", "KMAX_REFERENCE_STIFFNESS", "GearboxParams"]

#: Constant of the paper's k_max formula, k_max = 14e9 (E / 2.1e11) b s, in N/m^2.
KMAX_REFERENCE_STIFFNESS = 14.0e9
#: Reference Young's modulus of the same formula, Pa.
KMAX_REFERENCE_MODULUS = 2.1e11

#: Tip radius of ISO 53 basic rack profile A, modules (the default rack of both gears).
ISO_53_A_TIP_RADIUS = 0.38

_INTEGER_FIELDS = ("pinion_teeth", "gear_teeth")
#: Fields that may be zero (all others must be positive).
_NON_NEGATIVE_FIELDS = ("load_damping",)
#: Fields that may have either sign (checked for range in __post_init__).
_SIGNED_FIELDS = ("profile_shift",)


@dataclass(frozen=True)
class GearboxParams:
    """Physical parameters of the one-stage spur gearbox (SI units throughout).

    Every quantity of Table 1 of the paper, the gear geometry and the constants of
    the mesh-stiffness formula. Instances are immutable and hashable; use
    :meth:`replace` (or :func:`dataclasses.replace`) to vary a field. Construction
    validates every field and raises :class:`ValueError` naming the field and value.

    Parameters
    ----------
    motor_inertia : float
        Mass moment of inertia of the motor I_m, kg m^2.
    load_inertia : float
        Mass moment of inertia of the load I_b, kg m^2.
    pinion_inertia : float
        Mass moment of inertia of the pinion I_1, kg m^2.
    gear_inertia : float
        Mass moment of inertia of the gear I_2, kg m^2.
    pinion_mass : float
        Mass of the pinion m_1, kg.
    gear_mass : float
        Mass of the gear m_2, kg.
    coupling_stiffness : float
        Torsional stiffness of each flexible coupling k_c = k_p = k_g, N m/rad.
    coupling_damping : float
        Torsional damping of each coupling c_c = c_p = c_g, N m s/rad (Table 1 prints
        "Nm/rad", a unit slip).
    bearing_stiffness : float
        Radial stiffness of each bearing k_r = k_1 = k_2 (y direction), N/m.
    bearing_damping : float
        Radial damping of each bearing c_r = c_1 = c_2, N s/m.
    motor_torque : float
        Input motor torque M_1, N m.
    load_torque : float
        Output load torque M_2, N m (positive resists the rotation).
    mesh_frequency : float
        Nominal mesh frequency f_m = input shaft frequency x pinion teeth, Hz.
    module : float
        Gear module m, m (the paper's "diametral pitch 0.2032 m^-1" is 8 teeth per inch,
        m = 25.4 mm / 8 = 3.175 mm).
    pinion_teeth, gear_teeth : int
        Numbers of teeth N_1, N_2.
    pressure_angle_deg : float
        Pressure angle, degrees.
    face_width : float
        Face width L of the teeth, m.
    pinion_addendum_coefficient, gear_addendum_coefficient : float
        Addendum h_a in modules (addendum = h_a m); 1 is the standard full-depth tooth.
    dedendum_coefficient : float
        Dedendum h_f in modules, both gears (1.25 standard).
    youngs_modulus : float
        Young's modulus E of the gear bodies, Pa.
    poisson_ratio : float
        Poisson's ratio nu, dimensionless.
    stiffness_width : float
        Effective width b in the paper's k_max formula, m. The paper prints 0.16 m, ten
        times the face width; the paper preset keeps it (it gives the magnitudes of the
        paper's Tables 2-3).
    shape_factor : float
        Shape factor s of the k_max formula, dimensionless.
    stiffness_ratio : float
        r = k_min / k_max, dimensionless, 0 < r < 1.
    mesh_damping_factor : float
        mu in c_t = mu k_t, s.
    load_damping : float
        Speed dependence of the load torque, dM2/d(omega_b), N m s/rad, >= 0: the load
        torque is M2 + c_L (omega_b - Omega_b) about the nominal load speed Omega_b. Zero
        in Table 1 (the paper's constant load); a positive value keeps the train's speed
        bounded under any bounded torque (the environment uses one).
    pinion_bore_radius, gear_bore_radius : float
        Radius of the shaft bore of each gear body, m. Only the potential-energy mesh
        model uses them (fillet-foundation term; it checks they are below the roots).
        Not in the paper: the defaults, 12.5 mm and 20 mm, are shafts sized for the 30 N m
        and 76 N m the pinion and gear carry (see docs/model.md).
    rack_tip_radius_coefficient : float
        Tip radius rho_fP of the basic rack that cut both gears, in modules (0.38: ISO 53
        profile A). The rack's addendum is ``dedendum_coefficient`` (it cuts the root
        circles). Only the potential-energy mesh model uses it (the generated root
        fillet, :mod:`gear_env.model.tooth_form`). Not in the paper.
    profile_shift : float
        The pinion's profile shift coefficient x_1 (the cutting rack moved x_1 m away
        from its centre); the gear's is -x_1 ("V-zero" shift: the centre distance and
        the operating pressure angle stay those of unshifted teeth, the tip and root
        circles move by x m and the tooth thickness at the pitch circle by 2 x m
        tan(alpha)). -1 < x_1 < 1; 0 (the default, and the paper's) is unshifted.

    Notes
    -----
    Derived quantities: :attr:`base_radius_pinion`, :attr:`base_radius_gear`,
    :attr:`k_max`, :attr:`k_min`, :attr:`input_shaft_frequency`. The contact ratio is a
    function of the geometry, :func:`gear_env.contact_ratio`.

    Examples
    --------
    >>> p = GearboxParams.paper()
    >>> round(p.k_max / 1e9, 4)
    1.0368
    >>> round(p.balanced().load_torque, 2)
    30.06
    """

    motor_inertia: float
    load_inertia: float
    pinion_inertia: float
    gear_inertia: float
    pinion_mass: float
    gear_mass: float
    coupling_stiffness: float
    coupling_damping: float
    bearing_stiffness: float
    bearing_damping: float
    motor_torque: float
    load_torque: float
    mesh_frequency: float
    module: float
    pinion_teeth: int
    gear_teeth: int
    pressure_angle_deg: float
    face_width: float
    pinion_addendum_coefficient: float
    gear_addendum_coefficient: float
    dedendum_coefficient: float
    youngs_modulus: float
    poisson_ratio: float
    stiffness_width: float
    shape_factor: float
    stiffness_ratio: float
    mesh_damping_factor: float
    load_damping: float
    pinion_bore_radius: float = 0.0125
    gear_bore_radius: float = 0.020
    rack_tip_radius_coefficient: float = ISO_53_A_TIP_RADIUS
    profile_shift: float = 0.0

    # ------------------------------------------------------------------ presets
    @classmethod
    def paper(cls) -> GearboxParams:
        """Table 1 of the paper, literal (unbalanced torques M1 = 11.9, M2 = 48.8 N m)."""
        return cls(
            motor_inertia=0.0021,
            load_inertia=0.0105,
            pinion_inertia=4.3659e-4,
            gear_inertia=8.3602e-3,
            pinion_mass=0.96,
            gear_mass=2.88,
            coupling_stiffness=4.4e4,
            coupling_damping=5.0e5,
            bearing_stiffness=6.56e7,
            bearing_damping=1.8e5,
            motor_torque=11.9,
            load_torque=48.8,
            mesh_frequency=570.0,
            module=25.4e-3 / 8.0,
            pinion_teeth=19,
            gear_teeth=48,
            pressure_angle_deg=20.0,
            face_width=0.016,
            pinion_addendum_coefficient=1.0,
            gear_addendum_coefficient=1.0,
            dedendum_coefficient=1.25,
            youngs_modulus=2.068e11,
            poisson_ratio=0.3,
            stiffness_width=0.16,
            shape_factor=0.47,
            stiffness_ratio=0.5476,
            mesh_damping_factor=3.99e-6,
            load_damping=0.0,
            pinion_bore_radius=0.0125,
            gear_bore_radius=0.020,
            rack_tip_radius_coefficient=ISO_53_A_TIP_RADIUS,
        )

    def balanced(self) -> GearboxParams:
        """The same gearbox with the load torque that balances the motor, M2 = M1 Rb2/Rb1."""
        return self.replace(load_torque=self.balanced_load_torque())

    def balanced_load_torque(self) -> float:
        """The load torque that balances the motor torque, M2 = M1 Rb2/Rb1 = M1 N2/N1, N m.

        The one place of the torque balance: :meth:`balanced`, :meth:`at_load`, the
        environments' nominal load.
        """
        return self.motor_torque * self.gear_ratio

    def at_load(self, load_torque: float) -> GearboxParams:
        """The gearbox at load ``load_torque`` with the motor torque that balances it, N m."""
        return self.replace(
            load_torque=float(load_torque), motor_torque=float(load_torque) / self.gear_ratio
        )

    def replace(self, **changes: Any) -> GearboxParams:
        """Return a copy with ``changes`` applied (validated like the constructor)."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ validation
    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _INTEGER_FIELDS:
                integer(f.name, value)
                if value < 5:
                    raise InputError(f"{f.name} must be at least 5 teeth, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise InputError(f"{f.name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise InputError(f"{f.name} must be finite, got {value!r}")
            if f.name in _SIGNED_FIELDS:
                if not -1.0 < value < 1.0:
                    raise InputError(f"{f.name} must be in (-1, 1), got {value!r}")
            elif f.name in _NON_NEGATIVE_FIELDS:
                if value < 0.0:
                    raise InputError(f"{f.name} must be non-negative, got {value!r}")
            elif value <= 0.0:
                raise InputError(f"{f.name} must be positive, got {value!r}")
        if not self.stiffness_ratio < 1.0:
            raise InputError(
                f"stiffness_ratio must be below 1 (k_min < k_max), got {self.stiffness_ratio!r}"
            )
        if not self.poisson_ratio < 0.5:
            raise InputError(f"poisson_ratio must be below 0.5, got {self.poisson_ratio!r}")
        if not self.pressure_angle_deg < 45.0:
            raise InputError(
                f"pressure_angle_deg must be below 45 degrees, got {self.pressure_angle_deg!r}"
            )
        # Imported here: geometry imports this module.
        from gear_env.model.geometry import contact_ratio, geometry_problems

        eps = contact_ratio(self)
        if not eps >= 1.0:
            raise InputError(
                "contact ratio from the geometry must be at least 1, got "
                f"{eps:.4f} (pinion_addendum_coefficient={self.pinion_addendum_coefficient!r}, "
                f"gear_addendum_coefficient={self.gear_addendum_coefficient!r})"
            )
        # Teeth that cannot exist (tip interference, pointed tips, contact below the
        # root, no tip-root clearance) are refused here, once, for every user.
        problems = geometry_problems(self)
        if problems:
            raise InputError("infeasible gear geometry: " + "; ".join(problems))

    # ------------------------------------------------------------------ derived
    @property
    def pressure_angle(self) -> float:
        """Pressure angle, rad."""
        return math.radians(self.pressure_angle_deg)

    @property
    def pitch_radius_pinion(self) -> float:
        """Pitch radius of the pinion m N1 / 2, m."""
        return self.module * self.pinion_teeth / 2.0

    @property
    def pitch_radius_gear(self) -> float:
        """Pitch radius of the gear m N2 / 2, m."""
        return self.module * self.gear_teeth / 2.0

    @property
    def base_radius_pinion(self) -> float:
        """Base-circle radius of the pinion R_b1, m."""
        return self.pitch_radius_pinion * math.cos(self.pressure_angle)

    @property
    def base_radius_gear(self) -> float:
        """Base-circle radius of the gear R_b2, m."""
        return self.pitch_radius_gear * math.cos(self.pressure_angle)

    @property
    def gear_ratio(self) -> float:
        """Speed reduction N2 / N1 = R_b2 / R_b1, dimensionless."""
        return self.gear_teeth / self.pinion_teeth

    @property
    def k_max(self) -> float:
        """Maximum (double-pair) mesh stiffness of the paper, 14e9 (E/2.1e11) b s, N/m."""
        return (
            KMAX_REFERENCE_STIFFNESS
            * (self.youngs_modulus / KMAX_REFERENCE_MODULUS)
            * self.stiffness_width
            * self.shape_factor
        )

    @property
    def k_min(self) -> float:
        """Minimum (single-pair) mesh stiffness r k_max, N/m."""
        return self.stiffness_ratio * self.k_max

    @property
    def input_shaft_frequency(self) -> float:
        """Pinion shaft rotation frequency f_m / N1, Hz."""
        return self.mesh_frequency / self.pinion_teeth

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, float | int]:
        """All fields as a plain dict (field name -> value)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GearboxParams:
        """Build from a dict holding every field (defaulted ones may be left out).

        Raises
        ------
        ValueError
            On unknown or missing keys, or invalid values.
        """
        if not isinstance(data, Mapping):
            raise InputError(
                f"GearboxParams data must be a mapping of field names, got {type(data).__name__}"
            )
        names = [f.name for f in fields(cls)]
        unknown = sorted(map(str, set(data) - set(names)))
        if unknown:
            raise InputError(f"unknown GearboxParams key(s): {', '.join(unknown)}")
        missing = [
            f.name for f in fields(cls) if f.name not in data and f.default is dataclasses.MISSING
        ]
        if missing:
            raise InputError(f"missing GearboxParams key(s): {', '.join(missing)}")
        return cls(**data)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the parameters as TOML (atomically: temp file, then rename)."""
        path = Path(path)
        tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        tmp.write_bytes(tomli_w.dumps({"gearbox": self.to_dict()}).encode())
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> GearboxParams:
        """Read parameters written by :meth:`save` (a ``[gearbox]`` table with every field).

        Raises
        ------
        ValueError
            If the file has no ``[gearbox]`` table, other tables, unknown or missing
            keys, or invalid values.
        """
        try:
            with open(path, "rb") as fh:
                data = tomllib.load(fh)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"{path}: not a valid TOML file ({exc})") from None
        except IsADirectoryError:
            raise InputError(f"{path}: is a directory, not a TOML file of GearboxParams") from None
        extra = sorted(set(data) - {"gearbox"})
        if extra:
            raise InputError(f"{path}: unknown top-level key(s): {', '.join(extra)}")
        if "gearbox" not in data or not isinstance(data["gearbox"], dict):
            raise InputError(f"{path}: no [gearbox] table")
        try:
            return cls.from_dict(data["gearbox"])
        except ValueError as exc:
            raise InputError(f"{path}: {exc}") from None

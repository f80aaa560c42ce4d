"""The gearbox: parameters (Table 1 of the paper), tooth geometry, and the 6-DOF matrices."""

from gear_env.model.gearbox import DOF_NAMES, INPUT_NAMES, STATE_NAMES, GearboxModel
from gear_env.model.geometry import (
    addendum_for_contact_ratio,
    check_geometry,
    contact_ratio,
    contact_ratio_limit,
    geometry,
    geometry_problems,
)
from gear_env.model.params import GearboxParams

__all__ = [
    "DOF_NAMES",
    "INPUT_NAMES",
    "STATE_NAMES",
    "GearboxModel",
    "GearboxParams",
    "addendum_for_contact_ratio",
    "check_geometry",
    "contact_ratio",
    "contact_ratio_limit",
    "geometry",
    "geometry_problems",
]

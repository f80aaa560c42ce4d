"""gear_env: spur gearbox dynamics with time-varying mesh stiffness.

The physics (parameters, geometry, mesh stiffness, gearbox model, exact propagation and
simulation) imports neither gymnasium nor torch.
"""

from gear_env.gearbox import DOF_NAMES, INPUT_NAMES, STATE_NAMES, GearboxModel
from gear_env.geometry import (
    addendum_for_contact_ratio,
    check_geometry,
    contact_ratio,
    geometry,
    geometry_problems,
)
from gear_env.mesh_stiffness import (
    FourierMeshStiffness,
    MeshStiffness,
    RectangularMeshStiffness,
    mesh_stiffness_model,
)
from gear_env.params import GearboxParams
from gear_env.simulation import Simulation, simulate

__version__ = "0.1.0"

__all__ = [
    "DOF_NAMES",
    "INPUT_NAMES",
    "STATE_NAMES",
    "FourierMeshStiffness",
    "GearboxModel",
    "GearboxParams",
    "MeshStiffness",
    "RectangularMeshStiffness",
    "Simulation",
    "addendum_for_contact_ratio",
    "check_geometry",
    "contact_ratio",
    "geometry",
    "geometry_problems",
    "mesh_stiffness_model",
    "simulate",
]

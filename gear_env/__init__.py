"""gear_env: spur gearbox dynamics with time-varying mesh stiffness.

The physics (parameters, geometry, mesh stiffness, gearbox model, exact propagation and
simulation) imports neither gymnasium nor torch; importing the package registers the
Gymnasium environment ``SpurGear-v0`` (gear_env.envs).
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


def _register() -> None:
    from gymnasium.envs.registration import register, registry

    from gear_env.envs.spur_gear import DEFAULT_MAX_EPISODE_STEPS

    if "SpurGear-v0" not in registry:
        register(
            id="SpurGear-v0",
            entry_point="gear_env.envs.spur_gear:SpurGearEnv",
            vector_entry_point="gear_env.envs.vector:SpurGearVectorEnv",
            max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
        )
    if "SpurGearContactRatio-v0" not in registry:
        # The same environment in contact-ratio mode, under its own id so that tools
        # keyed by id (rl-zoo3's hyperparameter files) can name it; 64 designs a episode.
        register(
            id="SpurGearContactRatio-v0",
            entry_point="gear_env.envs.spur_gear:SpurGearEnv",
            vector_entry_point="gear_env.envs.vector:SpurGearVectorEnv",
            max_episode_steps=64,
            kwargs={"action_mode": "contact_ratio"},
        )


_register()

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

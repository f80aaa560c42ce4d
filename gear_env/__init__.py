"""gear_env: spur gearbox dynamics with time-varying mesh stiffness.

The package is layered (docs/architecture.md): ``support`` < ``model`` < ``stiffness``
< ``dynamics`` < ``study`` and ``envs``. The physics imports neither gymnasium, torch nor
control. The Gymnasium environments (``SpurGear-v0`` and its kin) are registered when
Gymnasium is imported, before or after this package, so ``gym.make("SpurGear-v0")``
works after ``import gear_env`` without this package importing Gymnasium itself.
"""

from gear_env import _compat
from gear_env.support.version import __version__ as __version__

_compat.install()

from gear_env.dynamics.simulation import Simulation, simulate  # noqa: E402
from gear_env.model.gearbox import DOF_NAMES, INPUT_NAMES, STATE_NAMES, GearboxModel  # noqa: E402
from gear_env.model.geometry import (  # noqa: E402
    addendum_for_contact_ratio,
    check_geometry,
    contact_ratio,
    geometry,
    geometry_problems,
)
from gear_env.model.params import GearboxParams  # noqa: E402
from gear_env.stiffness.base import MeshStiffness  # noqa: E402
from gear_env.stiffness.registry import (  # noqa: E402
    FourierMeshStiffness,
    RectangularMeshStiffness,
    mesh_stiffness_model,
)


def _register_envs() -> None:
    from gear_env.envs.registration import register_envs

    register_envs()


_compat.when_imported("gymnasium", _register_envs)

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

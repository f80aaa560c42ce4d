"""Gymnasium tasks over one plant core: torque control and design selection, each built
from its config (:mod:`gear_env.envs.config`), and the native vector env."""

from gear_env.envs.config import DesignConfig, TaskConfig, TorqueConfig
from gear_env.envs.core import SpurGearTask
from gear_env.envs.design import DesignTask
from gear_env.envs.registration import CONTACT_RATIO_EPISODE_STEPS, DEFAULT_MAX_EPISODE_STEPS
from gear_env.envs.spur_gear import SpurGearEnv
from gear_env.envs.torque import TorqueTask

__all__ = [
    "CONTACT_RATIO_EPISODE_STEPS",
    "DEFAULT_MAX_EPISODE_STEPS",
    "DesignConfig",
    "DesignTask",
    "SpurGearEnv",
    "SpurGearTask",
    "TaskConfig",
    "TorqueConfig",
    "TorqueTask",
]

#: Class names of release 0.1 and their classes' names now (removed in 0.3.0).
_RENAMED = {"TorqueControlEnv": "TorqueTask", "DesignSelectionEnv": "DesignTask"}


def __getattr__(name: str) -> type:
    if name in _RENAMED:
        import warnings

        warnings.warn(
            f"gear_env.envs.{name} is deprecated and goes away in release 0.3.0: use "
            f"{_RENAMED[name]}",
            DeprecationWarning,
            stacklevel=2,
        )
        return globals()[_RENAMED[name]]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

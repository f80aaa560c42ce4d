"""Gymnasium tasks over one plant core: torque control and design selection, and the
native vector env. ``SpurGearEnv(action_mode=...)`` builds the task of that mode."""

from gear_env.envs.core import SpurGearTask
from gear_env.envs.design import DesignSelectionEnv
from gear_env.envs.registration import CONTACT_RATIO_EPISODE_STEPS, DEFAULT_MAX_EPISODE_STEPS
from gear_env.envs.spur_gear import SpurGearEnv
from gear_env.envs.torque import TorqueControlEnv

__all__ = [
    "CONTACT_RATIO_EPISODE_STEPS",
    "DEFAULT_MAX_EPISODE_STEPS",
    "DesignSelectionEnv",
    "SpurGearEnv",
    "SpurGearTask",
    "TorqueControlEnv",
]

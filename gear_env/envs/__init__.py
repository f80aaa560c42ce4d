"""Gymnasium environments: ``SpurGear-v0`` (single) and its native vector version."""

from gear_env.envs.spur_gear import DEFAULT_MAX_EPISODE_STEPS, SpurGearEnv

__all__ = ["DEFAULT_MAX_EPISODE_STEPS", "SpurGearEnv"]

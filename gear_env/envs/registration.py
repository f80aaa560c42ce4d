"""The registered Gymnasium ids of the package (run when Gymnasium is imported)."""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

__all__ = ["CONTACT_RATIO_EPISODE_STEPS", "DEFAULT_MAX_EPISODE_STEPS", "register_envs"]

#: Registered episode length: 64 mesh periods at the default 32 control periods each.
DEFAULT_MAX_EPISODE_STEPS = 2048
#: Registered episode length of the contact-ratio mode: 64 designs an episode.
CONTACT_RATIO_EPISODE_STEPS = 64


def register_envs() -> None:
    """Register ``SpurGear-v0`` and ``SpurGearContactRatio-v0`` (once)."""
    if "SpurGear-v0" not in registry:
        register(
            id="SpurGear-v0",
            entry_point="gear_env.envs.spur_gear:SpurGearEnv",
            vector_entry_point="gear_env.envs.vector:SpurGearVectorEnv",
            max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
        )
    if "SpurGearContactRatio-v0" not in registry:
        # The same environment in contact-ratio mode, under its own id so that tools
        # keyed by id (rl-zoo3's hyperparameter files) can name it.
        register(
            id="SpurGearContactRatio-v0",
            entry_point="gear_env.envs.spur_gear:SpurGearEnv",
            vector_entry_point="gear_env.envs.vector:SpurGearVectorEnv",
            max_episode_steps=CONTACT_RATIO_EPISODE_STEPS,
            kwargs={"action_mode": "contact_ratio"},
        )

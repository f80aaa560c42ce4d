"""A Stable-Baselines3 ``VecEnv`` over the native batched ``SpurGear-v0``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from gear_env.envs.registration import DEFAULT_MAX_EPISODE_STEPS
from gear_env.envs.vector import VECTOR_ENVS
from gear_env.support.seeding import STREAMS, stream_seeds
from gear_env.support.validation import InputError

__all__ = ["IndependentSeeds", "SeededDummyVecEnv", "SpurGearVecEnv"]


class IndependentSeeds:
    """``seed(s)`` of an SB3 VecEnv from independent streams (mixed in before the VecEnv).

    SB3 seeds environment i with ``s + i``, so the environments of runs ``s`` and ``s + 1``
    overlap; here environment i gets :func:`gear_env.support.seeding.stream_seeds`
    ``(s, self.stream, num_envs)[i]``. ``stream`` is the run's purpose ("train", or
    "evaluation" for the evaluation environment). SB3 calls ``seed`` with the model's
    seed when the model is built, so the training envs are seeded so whatever builds it.
    """

    stream = "train"
    num_envs: int
    _seeds: list[int | None]

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        if seed is None:
            return super().seed(None)  # type: ignore[misc]
        if self.stream not in STREAMS:
            raise InputError(f"stream must be one of {', '.join(STREAMS)}, got {self.stream!r}")
        self._seeds = list(stream_seeds(seed, self.stream, self.num_envs))
        return self._seeds


class SeededDummyVecEnv(IndependentSeeds, DummyVecEnv):
    """SB3's ``DummyVecEnv`` seeded from independent streams (:class:`IndependentSeeds`)."""


class SpurGearVecEnv(IndependentSeeds, VecEnv):
    """``num_envs`` SpurGear-v0 environments stepped as one batch, for SB3 algorithms.

    Same trajectories as ``DummyVecEnv([lambda: gym.make("SpurGear-v0", ...)] * n)``
    (a test), at the batched environment's speed. Resets are same-step, with
    ``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]`` as SB3 expects;
    ``seed(s)`` seeds environment i from an independent stream (:class:`IndependentSeeds`).

    Parameters
    ----------
    num_envs : int
    max_episode_steps : int
        Truncation length (the registered 2048 by default).
    action_mode : {"torque", "contact_ratio"}
        The task (:data:`gear_env.envs.vector.VECTOR_ENVS`).
    **kwargs
        Arguments of the task (its config's fields).
    """

    def __init__(
        self,
        num_envs: int,
        max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
        action_mode: str = "torque",
        **kwargs: Any,
    ) -> None:
        if action_mode not in VECTOR_ENVS:
            raise InputError(
                f"action_mode must be one of {', '.join(VECTOR_ENVS)}, got {action_mode!r}"
            )
        self.venv = VECTOR_ENVS[action_mode](
            num_envs,
            max_episode_steps=max_episode_steps,
            autoreset_mode=AutoresetMode.SAME_STEP,
            **kwargs,
        )
        super().__init__(
            num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self._actions: np.ndarray | None = None

    def reset(self) -> VecEnvObs:
        seeds = [None if s is None else int(s) for s in self._seeds]
        options = [o or None for o in self._options]
        if all(s is None for s in seeds):
            obs, _ = self.venv.reset(options=options)
        else:
            obs, _ = self.venv.reset(seed=seeds, options=options)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        actions = self._actions
        if self.venv.action_mode == "torque":
            actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, 1)
        obs, reward, terminated, truncated, info = self.venv.step(actions)
        dones = terminated | truncated
        keys = [k for k in info if not k.startswith("_") and k != "final_obs"]
        infos: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            item = {k: info[k][i] for k in keys}
            item["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            if dones[i]:
                item["terminal_observation"] = info["final_obs"][i]
            infos.append(item)
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.venv.close()

    def _targets(self, indices: VecEnvIndices) -> Sequence[gym.Env]:
        return [self.venv.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(env, attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        return [
            getattr(env, method_name)(*method_args, **kwargs) for env in self._targets(indices)
        ]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._targets(indices)]

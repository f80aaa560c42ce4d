"""Privileged observations for an asymmetric actor-critic.

In simulation the critic of an actor-critic may read what the deployed controller never
will: it is thrown away after training (Pinto et al. 2018, "Asymmetric actor critic for
image-based robot learning"). On the sensor task (``SpurGearSensors-v0``) the actor has
two encoders, an accelerometer and the pending command; :class:`Privileged` appends to
that observation the full state and the hidden model scales
(:meth:`gear_env.envs.torque.TorqueTask.privileged_observation`), and the policy
:class:`agents.policies.AsymmetricActorCriticPolicy` lets only its critic read them.

A model trained this way is scored on the raw task, as every agent is
(:class:`PrivilegedAgentPolicy`): the privileged entries it is given there are zeros,
which the actor's fixed mask discards, so the score is the actor's from the sensors
alone (tests/test_privileged.py checks that its actions do not depend on them).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from agents.policy_wrapper import AgentPolicyWrapper
from gear_env.support.validation import InputError

__all__ = ["Privileged", "PrivilegedAgentPolicy", "privileged_size"]


def privileged_size(env: gym.Env) -> int:
    """The privileged entries ``env``'s task appends (refused for a task without them)."""
    task = env.unwrapped
    if not hasattr(task, "privileged_observation"):
        raise InputError(
            f"{type(task).__name__} has no privileged observation: a torque task is needed"
        )
    return int(task.privileged_size)


class Privileged(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """The task's observation followed by its privileged observation (see the module
    docstring): ``observation_space.shape[0]`` = the task's + :func:`privileged_size`.

    The privileged entries have no declared bound (the state's deviations are of order
    one on the open-loop orbit, the contexts within [-1, 1] inside their ranges).
    """

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ObservationWrapper.__init__(self, env)
        inner = env.observation_space
        if not isinstance(inner, gym.spaces.Box) or len(inner.shape) != 1:
            raise InputError("a privileged observation needs a flat Box observation")
        extra = np.full(privileged_size(env), np.inf, dtype=np.float32)
        self.observation_space = gym.spaces.Box(
            np.concatenate([inner.low, -extra]).astype(np.float32),
            np.concatenate([inner.high, extra]).astype(np.float32),
            dtype=np.float32,
        )

    def observation(self, observation: NDArray[np.float32]) -> NDArray[np.float32]:
        extra = self.env.unwrapped.privileged_observation()
        return np.concatenate([observation, extra]).astype(np.float32)


class PrivilegedAgentPolicy(AgentPolicyWrapper):
    """A model trained on a :class:`Privileged` task acting on the raw task: its
    observation padded with zeros where training had the privileged entries (the
    actor's mask discards them).

    Parameters
    ----------
    agent : agents.train.AgentPolicy
        The model with its statistics and frame stack.
    n_privileged : int
        The privileged entries of its training task (:func:`privileged_size`).
    """

    def __init__(self, agent: Any, n_privileged: int) -> None:
        super().__init__(agent)
        self.n_privileged = int(n_privileged)

    def _padded(self, obs: Any) -> NDArray[np.float32]:
        x = np.asarray(obs, dtype=np.float32)
        pad = np.zeros((*x.shape[:-1], self.n_privileged), dtype=np.float32)
        return np.concatenate([x, pad], axis=-1)

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        return self.agent.act(self._padded(obs), info)

    def act_batch(
        self, obs: NDArray[np.float32], infos: Sequence[dict[str, Any]] | None = None
    ) -> NDArray[np.float32]:
        return self.agent.act_batch(self._padded(obs), infos)

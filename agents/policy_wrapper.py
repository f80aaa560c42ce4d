"""The base of the policies that act through a trained agent on its raw task.

A model trained on a wrapped task (a privileged observation, a residual on a classical
controller) is scored on the raw task through a policy that adapts the task's
observation to the model's and the model's action to the task's command
(:class:`agents.privileged.PrivilegedAgentPolicy`, :class:`agents.train.ResidualAgentPolicy`).
:class:`AgentPolicyWrapper` holds what they share: the agent's attributes the scorers
read, and calls forwarded unchanged where a subclass adapts nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from numpy.typing import NDArray


class AgentPolicyWrapper:
    """A policy acting through ``agent`` (an :class:`agents.train.AgentPolicy`: the
    model with its statistics and frame stack), with its ``name``, ``model``,
    ``vecnormalize``, ``env_kwargs`` and ``env_id``; every call goes to it unchanged
    unless a subclass overrides it."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.name = agent.name
        self.model = agent.model
        self.vecnormalize = agent.vecnormalize
        self.env_kwargs = agent.env_kwargs
        self.env_id = agent.env_id

    def reset(self, env: Any) -> None:
        self.agent.reset(env)

    def act(self, obs: NDArray[Any], info: dict[str, Any]) -> NDArray[Any]:
        return self.agent.act(obs, info)

    def reset_batch(self, n: int, envs: Sequence[Any] | None = None) -> None:
        self.agent.reset_batch(n, envs)

    def act_batch(
        self, obs: NDArray[Any], infos: Sequence[dict[str, Any]] | None = None
    ) -> NDArray[Any]:
        return self.agent.act_batch(obs, infos)

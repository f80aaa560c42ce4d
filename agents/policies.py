"""Policy classes: one that can represent the periodic optimum, and an asymmetric
actor-critic.

The periodic optimum of the torque task (:class:`baselines.controllers.PeriodicLQRPolicy`)
is a phase-scheduled affine law of the state: a_j = -K_j (x - x_s) - f_j, with gains
that jump where the stiffness does. An MLP on the state and sin/cos of the phase has to
approximate those jumps; a per-phase linear head holds them exactly.

:class:`PhaseLinearExtractor` turns an observation with a one-hot phase
(``phase_encoding="one_hot"``) into the features onehot_j (x) [obs_linear, 1] (the outer
product, flattened: one block of the linear observation and a 1 per phase). With no
hidden layer on the policy side (``net_arch=dict(pi=[], vf=[...])``) SB3's action net is
one linear layer on those features, so the mean action is w_j . obs + b_j for the
current phase j: every phase-scheduled affine law of the observation, the optimum's
among them (a test sets the weights from the periodic LQR and gets its return). Use::

    PPO("MlpPolicy", env, policy_kwargs=dict(
        features_extractor_class=PhaseLinearExtractor,
        features_extractor_kwargs=dict(n_linear=11, n_phases=32),
        net_arch=dict(pi=[], vf=[64, 64])))

:class:`AsymmetricActorCriticPolicy` (``policy: AsymmetricMlpPolicy`` in a hyperparameter
file, PPO only) is SB3's ``MlpPolicy`` whose actor sees only the first ``actor_entries``
of each observation frame: the critic reads the whole observation, the task's followed
by what only a simulator knows (:class:`agents.privileged.Privileged`: the full state and
the hidden contexts), while the actor's input has the privileged entries set to zero
(:class:`ActorView`), so that the trained actor acts from the sensors alone (Pinto et
al. 2018, "Asymmetric actor critic for image-based robot learning").
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor

from agents.config import ASYMMETRIC_POLICY
from gear_env.support.validation import InputError, integer

__all__ = [
    "POLICIES",
    "ActorView",
    "AsymmetricActorCriticPolicy",
    "PhaseLinearExtractor",
    "policy_argument",
]


class PhaseLinearExtractor(BaseFeaturesExtractor):
    """Features onehot_phase (x) [linear observation, 1] (x) [1, contexts], flattened.

    Parameters
    ----------
    observation_space : gymnasium.spaces.Box
    n_linear : int
        The linear observation entries at the start of the observation (11 for the
        full-state torque task; ``env.phase_slice.start``).
    n_phases : int
        The one-hot phase entries that follow them (``control_periods_per_mesh``).
    n_context : int
        The observed contexts that follow the phase (``len(env.observed_contexts)``) to
        schedule the gains with: with them the law is w_j(c) . obs + b_j(c), each weight
        affine in the contexts c (gain scheduling, linear in the speed and the load).
        0 (the default): the contexts are not used.
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        n_linear: int,
        n_phases: int,
        n_context: int = 0,
    ):
        super().__init__(
            observation_space, features_dim=n_phases * (n_linear + 1) * (n_context + 1)
        )
        need = n_linear + n_phases + n_context
        if observation_space.shape[0] < need:
            raise InputError(
                f"the observation has {observation_space.shape[0]} entries, fewer than "
                f"n_linear + n_phases + n_context = {need}"
            )
        self.n_linear = n_linear
        self.n_phases = n_phases
        self.n_context = n_context

    def forward(self, observations: th.Tensor) -> th.Tensor:
        x = observations[:, : self.n_linear]
        start = self.n_linear + self.n_phases
        onehot = observations[:, self.n_linear : start]
        ones = th.ones_like(x[:, :1])
        xa = th.cat([x, ones], dim=1)
        if self.n_context:
            c = th.cat([ones, observations[:, start : start + self.n_context]], dim=1)
            xa = (xa[:, :, None] * c[:, None, :]).flatten(1)
        return (onehot[:, :, None] * xa[:, None, :]).flatten(1)


class ActorView(BaseFeaturesExtractor):
    """The observation with every entry but the actor's set to zero (a fixed mask).

    Parameters
    ----------
    observation_space : gymnasium.spaces.Box
        Flat: ``frames`` frames of ``frame_entries`` entries each (``VecFrameStack``'s
        layout, oldest first).
    actor_entries : int
        The entries at the start of each frame the actor may read.
    frame_entries : int, optional
        The entries of one frame (default the whole observation: no frames stacked).

    The features have the observation's size (SB3's actor and critic networks take
    features of one size); a masked entry is 0 whatever the observation holds (inf and
    nan included), so the actor's output and its gradients do not depend on it.
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        actor_entries: int,
        frame_entries: int | None = None,
    ) -> None:
        n = int(np.prod(observation_space.shape))
        super().__init__(observation_space, features_dim=n)
        frame = n if frame_entries is None else integer("frame_entries", frame_entries, low=1)
        actor_entries = integer("actor_entries", actor_entries, low=1)
        if n % frame:
            raise InputError(
                f"the observation's {n} entries are not whole frames of frame_entries = {frame}"
            )
        if actor_entries >= frame:
            raise InputError(
                f"actor_entries = {actor_entries} leaves the critic nothing of its own in a "
                f"frame of {frame} entries"
            )
        keep = (np.arange(n) % frame) < actor_entries
        # not in the state dict: the mask follows from the constructor's arguments
        self.register_buffer("mask", th.as_tensor(keep), persistent=False)
        self.actor_entries = actor_entries
        self.frame_entries = frame

    def forward(self, observations: th.Tensor) -> th.Tensor:
        x = observations.flatten(1)
        return th.where(self.mask, x, th.zeros_like(x))  # (not x * mask: inf * 0 is nan)


class AsymmetricActorCriticPolicy(ActorCriticPolicy):
    """SB3's actor-critic policy with the actor restricted to the task's observation.

    Parameters
    ----------
    observation_space, action_space, lr_schedule
        As :class:`stable_baselines3.common.policies.ActorCriticPolicy`.
    actor_entries : int
        The entries at the start of each observation frame the actor reads (the task's
        observation; the rest of a frame is the critic's privileged input).
    frame_entries : int, optional
        The entries of one frame when frames are stacked (``frame_stack``).
    **kwargs
        :class:`ActorCriticPolicy`'s (``net_arch``, ``log_std_init``, ...). The features
        extractor is SB3's flatten, one per network (``share_features_extractor`` False).
    """

    def __init__(
        self,
        observation_space: gym.spaces.Space,
        action_space: gym.spaces.Space,
        lr_schedule: Any,
        *args: Any,
        actor_entries: int,
        frame_entries: int | None = None,
        **kwargs: Any,
    ) -> None:
        if kwargs.get("share_features_extractor", False):
            raise InputError("an asymmetric actor-critic cannot share its features extractor")
        if kwargs.get("features_extractor_class", FlattenExtractor) is not FlattenExtractor:
            raise InputError("an asymmetric actor-critic takes SB3's flatten extractor only")
        kwargs["share_features_extractor"] = False
        self.actor_entries = actor_entries
        self.frame_entries = frame_entries
        super().__init__(observation_space, action_space, lr_schedule, *args, **kwargs)

    def _build(self, lr_schedule: Any) -> None:
        # SB3 calls this once both extractors are made, before the networks and the
        # optimiser: the actor's becomes the masked view, the critic's stays the flatten.
        view = ActorView(self.observation_space, self.actor_entries, self.frame_entries)
        self.features_extractor = self.pi_features_extractor = view
        super()._build(lr_schedule)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(actor_entries=self.actor_entries, frame_entries=self.frame_entries)
        return data


#: The package's policies a hyperparameter file's ``policy`` may name beside SB3's
#: aliases: the class, and the names of the algorithm classes it serves.
POLICIES: dict[str, tuple[type, tuple[str, ...]]] = {
    ASYMMETRIC_POLICY: (AsymmetricActorCriticPolicy, ("PPO",)),
}


def policy_argument(algo: type, name: str) -> str | type:
    """What the algorithm class ``algo``'s constructor takes for the policy ``name``: the
    name itself for one of its aliases, the class for one of :data:`POLICIES`."""
    aliases = getattr(algo, "policy_aliases", {})
    if name in aliases:
        return name
    if name not in POLICIES:
        known = ", ".join([*aliases, *POLICIES])
        raise InputError(f"policy {name!r} is not one of {algo.__name__}'s ({known})")
    cls, algos = POLICIES[name]
    if algo.__name__ not in algos:
        raise InputError(f"policy {name} serves {', '.join(algos)} only, not {algo.__name__}")
    return cls

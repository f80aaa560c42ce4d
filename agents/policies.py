"""Policy classes that can represent the periodic optimum.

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
"""

from __future__ import annotations

import gymnasium as gym
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from gear_env.support.validation import InputError

__all__ = ["PhaseLinearExtractor"]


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

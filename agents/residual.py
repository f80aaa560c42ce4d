"""A residual policy on the LQG: the learner corrects a classical controller.

``LQGResidual`` wraps a sensor task (``observation="sensors"``, e.g.
``SpurGearSensors-v0``). At every step the periodic LQG of
:class:`baselines.output_feedback.PeriodicLQGPolicy`, designed at reset on the nominal
model at the observed contexts (what a real controller can have), computes its action
u_LQG from the sensors; the agent's action a in [-1, 1] adds a correction, and the
gearbox gets

    u = clip(u_LQG + authority a, -1, 1)

(action units of the environment: fractions of its torque bound). The LQG's Kalman
filter then predicts with the u actually applied, so its estimate stays that of the
plant it drives. The agent observes the sensors followed by u_LQG and the LQG's
predicted state, less the LQR's set point, divided by its typical size (so each entry
is of order one on the open-loop orbit); it can learn where the nominal model is wrong
(hidden stiffness and damping scales, faults) and leave the LQG alone where it is right.
With a = 0 the wrapped task is the LQG's closed loop, step for step (tests/test_residual.py).

``info`` gains ``applied_action`` (u), ``lqg_action`` (its LQG part) and
``residual_clipped`` (the agent's actions outside [-1, 1] this episode, bounded as the
task bounds its own).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from baselines.output_feedback import PeriodicLQGPolicy
from gear_env.support.validation import InputError, real_number

__all__ = ["DEFAULT_AUTHORITY", "LQGResidual"]

#: The correction's range, in action units (half the torque bound either way).
DEFAULT_AUTHORITY = 0.5


class LQGResidual(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The agent's action corrects the LQG's (see the module docstring).

    Parameters
    ----------
    env : gym.Env
        A task observed through its sensors.
    authority : float
        How far the correction reaches, action units, in (0, 2].
    lqg : dict, optional
        Keyword arguments of :class:`PeriodicLQGPolicy` (its noise levels).
    """

    def __init__(
        self, env: gym.Env, authority: float = DEFAULT_AUTHORITY, lqg: dict | None = None
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, authority=authority, lqg=lqg)
        gym.Wrapper.__init__(self, env)
        if getattr(env.unwrapped, "observation", None) != "sensors":
            raise InputError("LQGResidual needs a task with observation='sensors'")
        self.authority = real_number("authority", authority, low=0.0, high=2.0, low_open=True)
        self._lqg_kwargs = dict(lqg or {})
        self.lqg = PeriodicLQGPolicy(**self._lqg_kwargs)
        inner = env.observation_space
        if not isinstance(inner, gym.spaces.Box) or len(inner.shape) != 1:
            raise InputError("LQGResidual needs a flat Box observation")
        self._u_lqg = 0.0
        self._clipped = 0
        # The filter's state (the gearbox, the actuator's lag and pending commands) has a
        # size the task fixes, not its context: one design at construction sizes the
        # observation space, as Gymnasium wants it before the first reset.
        self.env.reset()
        self.lqg.reset(self.env)
        self._n_x = self.lqg.n_x
        # u_LQG lies in [-1, 1]; the scaled estimate is of order one but has no bound.
        extra = np.full(self._n_x, np.inf, dtype=np.float32)
        self.observation_space = gym.spaces.Box(
            np.concatenate([inner.low, [-1.0], -extra]).astype(np.float32),
            np.concatenate([inner.high, [1.0], extra]).astype(np.float32),
            dtype=np.float32,
        )

    def _augment(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        """The LQG's next action from ``obs``, and the observation the agent gets."""
        u = float(self.lqg.act(obs, info)[0])
        self._u_lqg = u
        n_x = self._n_x
        if self.lqg.n_x != n_x:
            raise RuntimeError("the LQG's state size changed between resets")
        scaled = (self.lqg.predicted - self.lqg.lqr.static) / self.lqg.size[:n_x]
        return np.concatenate([obs, [u], scaled]).astype(np.float32)

    def reset(self, **kwargs: Any) -> tuple[NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.lqg.reset(self.env)
        self._clipped = 0
        return self._augment(obs, info), info

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict]:
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if not np.isfinite(a):
            raise InputError(f"the residual action must be finite, got {action!r}")
        if not -1.0 <= a <= 1.0:  # the agent's Box, bounded as the task bounds its own
            a = min(max(a, -1.0), 1.0)
            self._clipped += 1
        lqg_part = self._u_lqg
        commanded = lqg_part + self.authority * a
        applied = min(max(commanded, -1.0), 1.0)  # the torque bound
        if applied != lqg_part:
            # (unchanged, the filter keeps its own unrounded action: a = 0 is the LQG's
            # closed loop bit for bit)
            self.lqg.record_applied(applied)
        obs, reward, terminated, truncated, info = self.env.step(
            np.array([applied], dtype=np.float32)
        )
        aug = self._augment(obs, info)
        info = dict(
            info,
            applied_action=applied,
            lqg_action=lqg_part,
            residual_clipped=self._clipped,
        )
        return aug, reward, terminated, truncated, info

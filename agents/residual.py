"""Residual policies: the learner corrects a classical controller.

A :class:`ResidualController` puts a classical controller, the *base*, under the agent:
at every step the base computes its action u_b, the agent's action a in [-1, 1] adds a
correction, and the gearbox is commanded

    u = u_b + authority a

(action units of the environment: fractions of its torque bound; the task clips u to
[-1, 1] and counts the step as saturated, as it does for any policy). Two bases, each a
controller that needs nothing a real one could not have (the nominal gearbox at the
observed contexts, :meth:`gear_env.envs.core.GearboxEnvCore.known_point`):

``"lqg"`` (a sensor task, ``observation="sensors"``: ``SpurGearSensors-v0``)
    The periodic LQG of :class:`baselines.output_feedback.PeriodicLQGPolicy`. Its Kalman
    filter predicts with the action the gearbox gets (u within the bound), so its
    estimate stays that of the plant it drives. The agent observes the sensors followed
    by u_b and the LQG's predicted state less the LQR's set point, divided by its typical
    size (each entry of order one on the open-loop orbit).
``"nominal-lqr"`` (a full-state task: ``SpurGearBenchmark-v0``, ``SpurGearFault-v0``)
    The periodic LQR designed on the nominal model,
    :class:`baselines.controllers.NominalPeriodicLQRPolicy`. The agent observes the
    task's observation followed by u_b.

Either way the agent can learn where the nominal model is wrong (the hidden stiffness
and damping scales, a fault) and leave the base alone where it is right; with a = 0 the
residual task is the base's closed loop, step for step (tests/test_residual.py).

The same controller serves training and scoring: :class:`Residual` wraps a task for the
learner (Gymnasium wrapper: rl-zoo3's ``env_wrapper``, so an rl-zoo3 hyperparameter file
names it as ``env_wrapper: [{agents.residual.Residual: {base: lqg}}]``), and a trained
model is scored on the raw task, the controller running on the policy's side
(:class:`agents.train.ResidualAgentPolicy`), so the classical controllers and the
references play the very same episodes.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from baselines.controllers import NominalPeriodicLQRPolicy
from baselines.output_feedback import PeriodicLQGPolicy
from gear_env.support.validation import InputError, real_number

__all__ = [
    "BASES",
    "DEFAULT_AUTHORITY",
    "START_LOG_STD",
    "Residual",
    "ResidualController",
    "start_at_base",
]

#: The correction's range, in action units (half the torque bound either way).
DEFAULT_AUTHORITY = 0.5
#: The base controllers, and the observation each needs.
BASES = {"lqg": "sensors", "nominal-lqr": "state"}
#: An off-policy residual's initial exploration (SAC): the log standard deviation of
#: its Gaussian before the squashing, as the PPO residual entries' ``log_std_init``.
START_LOG_STD = -2.0


def start_at_base(model: Any, log_std: float = START_LOG_STD) -> None:
    """Make a new off-policy agent's actor start at the action 0: a residual's
    correction 0 (it starts at its base), a plain agent's torque 0 (the open loop).

    SB3 gives PPO's action layer a gain of 0.01 (the correction starts near 0), but the
    actors of TD3 and SAC start with PyTorch's default initialisation, whose correction
    is not 0 (untrained, on the nominal LQR: 0.988 on ``benchmark-train`` against the
    base's 0.995, docs/agents.md). Here the actor's output layer is zeroed, weights and
    bias (and TD3's target actor with it), so the deterministic action is exactly 0 and
    the run starts at the base's closed loop, as a residual should; the hidden layers
    keep their random weights, so the gradients reach them. SAC's log standard deviation
    layer gets zero weights and the bias ``log_std`` (without gSDE; with gSDE its
    ``log_std_init`` already sets it). ``spurgear train`` applies it to every new TD3
    or SAC residual run, and to a plain one whose settings say ``quiet_start: true``.

    Parameters
    ----------
    model : stable_baselines3.TD3 or stable_baselines3.SAC
        A model just built, before any learning.
    log_std : float
        SAC's initial log standard deviation before the squashing (default
        :data:`START_LOG_STD`; an entry's ``start_log_std`` sets it).
    """
    import torch
    from torch import nn

    actor = model.actor
    sac = hasattr(actor, "log_std") and hasattr(actor, "action_dist")
    # SAC's mean layer; TD3's mu is the MLP ending in Linear, Tanh
    out = actor.mu if sac else [m for m in actor.mu if isinstance(m, nn.Linear)][-1]
    with torch.no_grad():
        out.weight.zero_()
        out.bias.zero_()
        if sac and not actor.use_sde:  # (with gSDE, log_std is log_std_init's parameter)
            actor.log_std.weight.zero_()
            actor.log_std.bias.fill_(log_std)
    if getattr(model, "actor_target", None) is not None:
        model.actor_target.load_state_dict(actor.state_dict())


def _observation(env: gym.Env) -> str:
    return str(getattr(env.unwrapped, "observation", "state"))


class ResidualController:
    """A base controller and the agent's correction (see the module docstring).

    Parameters
    ----------
    base : {"lqg", "nominal-lqr"}
        The classical controller under the agent.
    authority : float
        How far the correction reaches, action units, in (0, 2].
    lqg : dict, optional
        Keyword arguments of :class:`PeriodicLQGPolicy` (its noise levels); base "lqg" only.
    """

    def __init__(
        self, base: str = "lqg", authority: float = DEFAULT_AUTHORITY, lqg: dict | None = None
    ) -> None:
        if base not in BASES:
            raise InputError(f"base must be one of {', '.join(BASES)}, got {base!r}")
        if lqg is not None and base != "lqg":
            raise InputError("lqg settings go with base 'lqg' only")
        self.base = base
        self.authority = real_number("authority", authority, low=0.0, high=2.0, low_open=True)
        self.policy: Any = (
            PeriodicLQGPolicy(**(lqg or {})) if base == "lqg" else (NominalPeriodicLQRPolicy())
        )
        self.base_action = 0.0
        self.n_extra: int | None = None
        self.clipped = 0

    def check(self, env: gym.Env) -> None:
        """Refuse a task this base cannot control."""
        need = BASES[self.base]
        got = _observation(env)
        if (got == "sensors") != (need == "sensors"):
            raise InputError(
                f"base {self.base!r} needs a task with observation="
                f"{'sensors' if need == 'sensors' else 'state'!r}, got observation={got!r}"
            )
        if getattr(env.unwrapped, "action_mode", "torque") != "torque":
            raise InputError("a residual policy needs a torque task")

    def reset(self, env: gym.Env) -> None:
        """Design the base for the episode ``env`` was just reset to."""
        self.check(env)
        self.policy.reset(env)
        self.clipped = 0
        n = self.policy.n_x + 1 if self.base == "lqg" else 1
        if self.n_extra is not None and n != self.n_extra:
            raise RuntimeError("the base controller's state size changed between resets")
        self.n_extra = n

    def observation_space(self, inner: gym.Space) -> gym.spaces.Box:
        """The agent's observation space over the task's ``inner`` (after a reset)."""
        if not isinstance(inner, gym.spaces.Box) or len(inner.shape) != 1:
            raise InputError("a residual policy needs a flat Box observation")
        if self.n_extra is None:
            raise RuntimeError("reset the controller on the task first")
        # u_b lies in [-1, 1]; the LQG's scaled estimate is of order one but has no bound.
        extra = np.full(self.n_extra - 1, np.inf)
        return gym.spaces.Box(
            np.concatenate([inner.low, [-1.0], -extra]).astype(np.float32),
            np.concatenate([inner.high, [1.0], extra]).astype(np.float32),
            dtype=np.float32,
        )

    def features(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        """The base's next action from ``obs`` and ``info``, and the agent's observation."""
        u = min(max(float(self.policy.act(obs, info)[0]), -1.0), 1.0)
        self.base_action = u
        if self.base == "lqg":
            lqg = self.policy
            scaled = (lqg.predicted - lqg.lqr.static) / lqg.size[: lqg.n_x]
            return np.concatenate([obs, [u], scaled]).astype(np.float32)
        return np.concatenate([obs, [u]]).astype(np.float32)

    def command(self, action: Any) -> float:
        """The command for the agent's ``action`` (its correction, in [-1, 1]: bounded as
        a task bounds its own, and counted in :attr:`clipped`)."""
        a = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if not np.isfinite(a):
            raise InputError(f"the residual action must be finite, got {action!r}")
        if not -1.0 <= a <= 1.0:
            a = min(max(a, -1.0), 1.0)
            self.clipped += 1
        commanded = float(np.float32(self.base_action + self.authority * a))
        applied = min(max(commanded, -1.0), 1.0)  # what the task applies
        if self.base == "lqg" and applied != self.base_action:
            # (unchanged, the filter keeps its own action: a = 0 is the LQG's closed loop
            # bit for bit)
            self.policy.record_applied(applied)
        return commanded


class Residual(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A task whose action corrects a classical controller's (see the module docstring).

    Parameters
    ----------
    env : gym.Env
        A torque task (sensors for base "lqg", the full state for "nominal-lqr").
    base, authority, lqg
        As :class:`ResidualController`.

    ``info`` gains ``base_action`` (u_b), ``commanded_action`` (u, before the task's
    bound) and ``residual_clipped`` (the agent's actions outside [-1, 1] this episode).
    """

    def __init__(
        self,
        env: gym.Env,
        base: str = "lqg",
        authority: float = DEFAULT_AUTHORITY,
        lqg: dict | None = None,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, base=base, authority=authority, lqg=lqg)
        gym.Wrapper.__init__(self, env)
        self.controller = ResidualController(base, authority, lqg)
        self.controller.check(env)
        # The base's state (the LQG's: the gearbox, the actuator's lag and pending
        # commands) has a size the task fixes, not its context: one design at
        # construction sizes the observation space, as Gymnasium wants it before a reset.
        self.env.reset()
        self.controller.reset(self.env)
        self.observation_space = self.controller.observation_space(env.observation_space)

    def reset(self, **kwargs: Any) -> tuple[NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.controller.reset(self.env)
        return self.controller.features(obs, info), info

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict]:
        c = self.controller
        base = c.base_action
        commanded = c.command(action)
        obs, reward, terminated, truncated, info = self.env.step(
            np.array([commanded], dtype=np.float32)
        )
        aug = c.features(obs, info)
        info = dict(info, base_action=base, commanded_action=commanded, residual_clipped=c.clipped)
        return aug, reward, terminated, truncated, info


def __getattr__(name: str) -> Any:
    """``WRAPPERS`` moved to :mod:`agents.wrappers`, which holds the other wrappers too;
    the old name gives what it held, the residual wrapper (it goes away in 0.3.0)."""
    if name == "WRAPPERS":
        import warnings

        warnings.warn(
            "agents.residual.WRAPPERS is deprecated and goes away in release 0.3.0: use "
            "agents.wrappers.WRAPPERS",
            DeprecationWarning,
            stacklevel=2,
        )
        return {"agents.residual.Residual": Residual}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

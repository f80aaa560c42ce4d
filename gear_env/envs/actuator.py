"""The motor's torque loop between the agent's action and the shaft: lag, delay, rate limit.

An ideal actuator (the default, ``SpurGear-v0``) applies the commanded torque correction
at once and holds it over the control period. A real servo drive closes a current loop
of finite bandwidth, computes the command one or more sample periods before it acts, and
limits how fast the torque may change. :class:`Actuator` describes the three; with it
the plant's per-phase maps are augmented (:func:`augment`) so that a step is still one
exact matrix product:

- **Lag.** The motor torque correction tau obeys tau' = omega_c (c - tau), omega_c = 2 pi
  ``cutoff``, with c the command held over the period. [x; tau] is one LTI system on each
  stiffness piece, discretised exactly (:func:`gear_env.dynamics.propagation.zoh_map` on
  the 13-state system), so the lag is exact, not an approximation of the held input.
- **Delay.** The command that reaches the loop in a step is the action of ``delay`` steps
  before: a shift register of the pending commands is part of the state.
- **Rate limit.** A command may differ from the previous command by at most
  ``rate_limit`` h / max_torque in action units (h the control period): an elementwise
  clip before the product, counted in ``info``.

The augmented state is X = (x (12), tau (1 with a lag), the pending commands (``delay``)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gear_env.dynamics.propagation import period_maps
from gear_env.model.gearbox import N_STATE
from gear_env.support.validation import InputError, integer, mapping, positive_number

__all__ = ["DEFAULT_CUTOFF", "Actuator", "AugmentedSystem", "augment"]

#: Default current-loop bandwidth of the benchmark versions, Hz. Texas Instruments'
#: C2000 motor-control SDK sets the current loop's bandwidth to 1/18 of the sampling
#: frequency by default (application report SPRACO3, 2019): 1.1 kHz at the common
#: 20 kHz PWM rate. 1 kHz is that figure rounded down.
DEFAULT_CUTOFF = 1000.0


@dataclass(frozen=True)
class Actuator:
    """The torque loop of the motor drive.

    Parameters
    ----------
    cutoff : float or None
        -3 dB bandwidth of the first-order current (torque) loop, Hz; None: the torque
        follows the command at once (``SpurGear-v0``).
    delay : int
        Control periods between an action and the moment its command reaches the loop
        (0: the same step, ``SpurGear-v0``; 1: a digital controller's usual one-sample
        computation delay).
    rate_limit : float or None
        Largest change of the command between two steps per unit time, N m/s; None: no
        limit.
    """

    cutoff: float | None = None
    delay: int = 0
    rate_limit: float | None = None

    def __post_init__(self) -> None:
        if self.cutoff is not None:
            object.__setattr__(self, "cutoff", positive_number("actuator cutoff", self.cutoff))
        object.__setattr__(self, "delay", integer("actuator delay", self.delay, low=0, high=64))
        if self.rate_limit is not None:
            value = positive_number("actuator rate_limit", self.rate_limit)
            object.__setattr__(self, "rate_limit", value)

    @classmethod
    def from_value(cls, value: Actuator | dict[str, Any] | None) -> Actuator:
        """An :class:`Actuator`, from itself, a mapping of its fields, or None (ideal)."""
        if value is None:
            return cls()
        if isinstance(value, Actuator):
            return value
        fields = dict(mapping("actuator", value))
        unknown = set(fields) - {"cutoff", "delay", "rate_limit"}
        if unknown:
            raise InputError(
                f"unknown actuator field(s): {', '.join(sorted(unknown))}; known: cutoff, "
                "delay, rate_limit"
            )
        return cls(**fields)

    @property
    def ideal(self) -> bool:
        """True when the actuator changes nothing (``SpurGear-v0``'s)."""
        return self.cutoff is None and self.delay == 0 and self.rate_limit is None

    @property
    def n_lag(self) -> int:
        """States the lag adds (1 or 0)."""
        return 0 if self.cutoff is None else 1

    @property
    def n_states(self) -> int:
        """States the actuator adds to the plant's 12."""
        return self.n_lag + self.delay

    def max_change(self, control_period: float, max_torque: float) -> float:
        """Largest command change per step, action units (inf without a rate limit)."""
        if self.rate_limit is None:
            return math.inf
        return self.rate_limit * control_period / max_torque

    def describe(self) -> dict[str, Any]:
        return {"cutoff": self.cutoff, "delay": self.delay, "rate_limit": self.rate_limit}


@dataclass(frozen=True, eq=False)
class AugmentedSystem:
    """Per-phase maps of the plant with its actuator, X' = Phi X + drift + action a.

    Attributes
    ----------
    step_state : ndarray, shape (n_phases, n, n)
    step_drift : ndarray, shape (n_phases, n)
        The nominal torques' contribution.
    step_action : ndarray, shape (n_phases, n)
        The contribution of action +1 taken in this step.
    n_plant : int
        The plant's states (12), first in X.
    actuator : Actuator
    """

    step_state: NDArray[np.float64]
    step_drift: NDArray[np.float64]
    step_action: NDArray[np.float64]
    n_plant: int
    actuator: Actuator

    @property
    def n_states(self) -> int:
        return self.step_state.shape[1]


def _lag_maps(plant: Any, cutoff: float) -> tuple[NDArray[np.float64], ...]:
    """Exact maps of [x; tau] over each control period: (Phi, drift, command column).

    The period maps with the lag (:func:`gear_env.dynamics.propagation.period_maps` with
    ``lag_rate``): a plant built with this cutoff (:func:`gear_env.envs.plant.plant`)
    was built from the same maps, so they come from the cache.
    """
    point, model, mesh = plant.point, plant.model, plant.mesh
    maps = period_maps(
        model,
        mesh,
        float(point.mesh_frequency),
        plant.samples_per_mesh,
        mesh.default_substeps,
        interpolate=True,
        offset=False,
        lag_rate=2.0 * math.pi * cutoff,
    )
    lag_input = maps.lag_input  # (n_phases, 13, 3): M1, M2 and the command c, per N m
    drift = lag_input[:, :, :2] @ model.nominal_input
    command = lag_input[:, :, 2] * plant.max_torque  # action +1 commands max_torque
    return maps.lag_state, drift, command


def augment(plant: Any, actuator: Actuator) -> AugmentedSystem:
    """The plant's per-phase maps with the actuator's states (see the module docstring).

    Parameters
    ----------
    plant : gear_env.envs.plant.Plant
    actuator : Actuator

    Returns
    -------
    AugmentedSystem
        With an ideal actuator, the plant's own maps.
    """
    if actuator.ideal:
        return AugmentedSystem(
            plant.step_state, plant.step_drift, plant.step_action, N_STATE, actuator
        )
    if actuator.cutoff is None:
        phi_p, drift_p, act_p = plant.step_state, plant.step_drift, plant.step_action
    else:
        phi_p, drift_p, act_p = _lag_maps(plant, actuator.cutoff)
    n_phases, n_p = drift_p.shape
    d = actuator.delay
    n = n_p + d
    phi = np.zeros((n_phases, n, n))
    phi[:, :n_p, :n_p] = phi_p
    action = np.zeros((n_phases, n))
    if d == 0:
        action[:, :n_p] = act_p
    else:
        phi[:, :n_p, n_p] = act_p  # the oldest pending command reaches the loop
        for i in range(d - 1):
            phi[:, n_p + i, n_p + i + 1] = 1.0  # the register shifts by one
        action[:, n - 1] = 1.0  # this step's action joins the register
    drift = np.zeros((n_phases, n))
    drift[:, :n_p] = drift_p
    for arr in (phi, drift, action):
        arr.setflags(write=False)
    return AugmentedSystem(phi, drift, action, N_STATE, actuator)

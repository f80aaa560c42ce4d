"""The vibration-control task: a motor torque correction each control period.

``SpurGear-v0`` (``action_mode="torque"``); the manual is the docstring of
:class:`gear_env.envs.spur_gear.SpurGearEnv`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from gear_env.dynamics.contact import DRIVE, REGIME_NAMES
from gear_env.envs.core import OBSERVATION_BOUND, SpurGearTask
from gear_env.envs.plant import N_LINEAR
from gear_env.envs.sensors import N_RAW, N_SENSORS
from gear_env.envs.spaces import BoundedBox
from gear_env.model.gearbox import N_STATE, TH_B, Y1
from gear_env.support.validation import InputError, real_array

__all__ = ["TorqueControlEnv"]


class TorqueControlEnv(SpurGearTask):
    """Suppress the vibration by a motor torque correction (``action_mode="torque"``).

    See :class:`gear_env.envs.spur_gear.SpurGearEnv` for the spaces, the reward, the
    episode and every argument.
    """

    action_mode = "torque"

    def _init_task(self, contact_ratios: Any, phase_encoding: str) -> None:
        # Accepted as in v0 (checked, unused): the designs of the other task.
        self.contact_ratios = self._design_grid(contact_ratios)
        if phase_encoding not in ("trig", "one_hot"):
            raise InputError(f"phase_encoding must be 'trig' or 'one_hot', got {phase_encoding!r}")
        self.phase_encoding = phase_encoding

    def _init_spaces(self) -> None:
        n = self.samples_per_mesh
        phase_encoding = self.phase_encoding
        phase = np.arange(self.n_phases) / n  # mesh periods
        if phase_encoding == "trig":
            self._trig = np.stack([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], axis=1)
        elif phase_encoding == "one_hot":
            self._trig = np.eye(n)[np.arange(self.n_phases) % n]
        else:
            raise InputError(f"phase_encoding must be 'trig' or 'one_hot', got {phase_encoding!r}")
        if self.n_phases > n:
            # A faulted tooth: the pinion's angle within its revolution is observable too.
            turn = 2 * np.pi * np.arange(self.n_phases) / self.n_phases
            self._trig = np.hstack([self._trig, np.stack([np.sin(turn), np.cos(turn)], 1)])
        self.action_space = BoundedBox(-1.0, 1.0, (1,), np.float32)
        n_obs = self.layout.n_obs
        if self.observation == "sensors":
            n_obs += N_SENSORS - N_RAW  # the two speeds are computed, not in the maps
        #: Where the phase features and the observed contexts sit in the observation.
        self.phase_slice = slice(n_obs, n_obs + self._trig.shape[1])
        self.context_slice = slice(
            self.phase_slice.stop, self.phase_slice.stop + len(self.observed_contexts)
        )
        self.observation_space = spaces.Box(
            -OBSERVATION_BOUND,
            OBSERVATION_BOUND,
            (self.context_slice.stop,),
            np.float32,
        )
        h = 1.0 / (self.nominal.mesh_frequency * self.samples_per_mesh)
        self._max_change = self.actuator.max_change(h, self.max_torque)
        lay = self.layout  # read once: a step uses these on the hot path
        self._slots = (
            lay.z_action,
            lay.z_state,
            lay.y_state,
            lay.y_force,
            lay.y_vibration,
            lay.y_obs,
            lay.n_obs,
        )
        self._obs_size = self.context_slice.stop
        self._sensing_on = self.observation == "sensors"

    # ------------------------------------------------------------------ for the vector env
    @property
    def phase_features(self) -> NDArray[np.float64]:
        """The phase entries of the observation for each control phase, (n_phases, m)."""
        return self._trig

    # ------------------------------------------------------------------ the task
    def _reset(
        self, seed: int | None, options: Mapping[str, Any] | None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        options = self.check_reset(seed, options)
        phase = options.get("phase", 0)
        gym.Env.reset(self, seed=seed)
        self._n_clipped = 0
        self._n_rate_limited = 0
        self._last_action = 0.0
        self._point = self._draw_point(options)
        self._load_plant(self._plant(self._point))
        self._check_envelope()
        self._phase = int(phase)
        self._z[: self.layout.n_state] = 0.0  # the actuator at rest, nothing pending
        self._z[:N_STATE] = self.plant.orbit[self._phase]
        if self._stepper is not None:
            self._regime = self._stepper.regime_of(self._z[:N_STATE], self._phase)
        self._context_obs = self.context_features(self._point)
        h = 1.0 / (self._point.mesh_frequency * self.samples_per_mesh)  # control period
        if self.observation == "sensors":
            p = self.plant
            omega_m = 2.0 * math.pi * self._point.mesh_frequency / self.base_params.pinion_teeth
            speeds = (omega_m, omega_m * float(p.model.rigid_body_mode[TH_B]))
            after, before, zero = self._sensing  # as if measured after the last step
            x = self._z[self.layout.z_state]
            previous = np.zeros_like(x)  # the open loop's state one step before
            previous[:N_STATE] = p.orbit[(self._phase - 1) % self.n_phases]
            raw = after @ x - before @ previous - zero
            self._sensor_state.reset(0, raw, self.np_random, speeds, h)
        if self._max_change != math.inf:
            self._max_change = self.actuator.max_change(h, self.max_torque)
        if self.render_mode is not None:
            self._history = deque(maxlen=4 * self.samples_per_mesh)
            self._figure = None  # new point, new fixed axes
            self._steps, self._return, self._last_reward = 0, 0.0, 0.0
        return self._observe(), self._info()

    def _check_envelope(self) -> None:
        """Refuse a plant whose open-loop orbit leaves a tenth of the observation bound.

        The vibration grows in proportion to the load (and near a resonance): this keeps
        every observation of the open loop, and a decade of control transients above it,
        inside the declared ``observation_space``.
        """
        peak = float(np.abs(self.plant.orbit @ self._rows.T - self._offset).max())
        if not peak <= OBSERVATION_BOUND / 10:
            point = self._point
            raise InputError(
                f"operating point mesh_frequency={point.mesh_frequency:g} Hz, "
                f"load_torque={point.load_torque:g} N m, contact_ratio="
                f"{point.contact_ratio:g}: its open-loop vibration reaches {peak:.3g} in "
                f"observation units, beyond a tenth of the observation bound "
                f"{OBSERVATION_BOUND:g} (observations scale with the load; the nominal point "
                "gives 1): choose a point nearer the nominal one or another nominal point"
            )

    def _rng(self, _: int) -> np.random.Generator:
        return self.np_random

    def _observe(self) -> NDArray[np.float32]:
        obs = np.zeros(self.context_slice.stop, dtype=np.float32)
        if self.observation == "sensors":
            obs[:N_SENSORS] = self._sensor_state._line[0, 0]  # pending commands: 0
        else:
            obs[:N_LINEAR] = self._rows @ self._z[:N_STATE] - self._offset  # actuator: 0
        obs[self.phase_slice] = self._trig[self._phase]
        obs[self.context_slice] = self._context_obs
        return obs

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        a = real_array("action", action)
        if a.shape != (1,):
            raise InputError(f"action must have shape (1,), got shape {a.shape}")
        value = float(a[0])
        if not math.isfinite(value):
            raise InputError(f"action must be finite, got {value!r}")
        clipped = not -1.0 <= value <= 1.0
        if clipped:
            value = min(max(value, -1.0), 1.0)
            self._n_clipped += 1
        rate_limited = False
        if self._max_change != math.inf:
            last, dmax = self._last_action, self._max_change
            rate_limited = not last - dmax <= value <= last + dmax
            if rate_limited:
                value = min(max(value, last - dmax), last + dmax)
                self._n_rate_limited += 1
            self._last_action = value
        j = self._phase
        z = self._z
        z_action, z_state, y_state, y_force, y_vibration, y_obs, n_obs = self._slots
        z[z_action] = value
        y = z @ self._w[j]
        impacts = 0
        if self._stepper is not None:
            impacts = self._contact_step(y, j, value)
        z[z_state] = y[y_state]
        self._phase = j = (j + 1) % self.n_phases
        force = float(y[y_force])
        vibration = float(y[y_vibration]) ** 2
        action_cost = value * value
        reward = -self.vibration_weight * vibration - self.action_weight * action_cost
        if self._stepper is None:
            # A non-finite state makes the force and y1 non-finite too.
            terminated = not (force >= 0.0 and math.isfinite(vibration))
            if terminated:
                reward -= self.separation_penalty
        else:
            # With backlash the teeth separate and impact: priced, not an end.
            reward -= self.impact_penalty * impacts
            terminated = not math.isfinite(vibration)
        if self._history is not None:
            self._history.append((j, float(z[Y1]) - self._y1_static, value * self.max_torque))
            self._steps += 1
            self._last_reward = float(reward)
            self._return += float(reward)
        obs = np.empty(self._obs_size, dtype=np.float32)
        if self._sensing_on:
            raw = y[y_obs]
            obs[:N_SENSORS] = self._sensor_state.step(raw[None, :N_RAW], self._rng)[0]
            obs[N_SENSORS : self.phase_slice.start] = raw[N_RAW:]
        else:
            obs[:n_obs] = y[y_obs]
        obs[self.phase_slice] = self._trig[j]
        if self._context_obs.size:
            obs[self.context_slice] = self._context_obs
        info = self._info(
            vibration=vibration,
            action_cost=action_cost,
            mesh_force=force,
            clipped=clipped,
            tooth_separation=force < 0.0 if self._stepper is None else self._regime != DRIVE,
            cost=float(not force >= self._force_floor or impacts > 0),
        )
        if self._stepper is not None:
            info["impacts"] = impacts
            info["contact"] = REGIME_NAMES[self._regime]
        if self._max_change != math.inf:
            info["rate_limited"] = rate_limited
        return obs, float(reward), terminated, False, info

    def _contact_step(self, y: NDArray[np.float64], j: int, value: float) -> int:
        """Redo the step ``y`` under the contact law when it may leave drive contact.

        ``y`` (the fused linear step, drive-side contact's own) is kept when the step
        stays in drive-side contact (screened on it, without a second step); otherwise
        its state, observation, force and vibration entries are replaced by the exact
        contact step. Returns the impacts of the step.
        """
        p = self.plant
        x = self._z[:N_STATE]
        _, _, y_state, y_force, y_vibration, y_obs, _ = self._slots
        # In drive contact the fused step is the regime's own: screen it, no second step.
        if self._regime == DRIVE and not self._stepper.may_leave(x, y[y_state], DRIVE, j):
            return 0
        u = p.model.nominal_input + np.array([value * self.max_torque, 0.0])
        x1, regime, switches, impacts = self._stepper.step(x, self._regime, j, u)
        if switches == 0 and regime == DRIVE:
            return 0
        self._regime = regime
        nxt = (j + 1) % self.n_phases
        y[y_state] = x1
        y[y_obs] = self._rows @ x1 - self._offset
        y[y_force] = self._stepper.force(x1, regime, float(p.stiffness[nxt]), nxt)
        y[y_vibration] = (x1[Y1] - self._y1_static) / self.y1_rms_ref
        return impacts

    def _frame(self) -> NDArray[np.uint8]:
        from gear_env.envs.rendering import TorqueFrame

        if self._figure is None:
            p = self.plant
            self._figure = TorqueFrame(
                self.samples_per_mesh,
                p.orbit[:, Y1] - p.static[Y1],
                p.stiffness,
                self.max_torque,
                self._title(),
            )
        hist = list(self._history or [])
        return self._figure.draw(
            [h[0] for h in hist] or [self._phase],
            [h[1] for h in hist],
            [h[2] for h in hist],
            self._steps,
            self._last_reward,
            self._return,
        )

"""The vibration-control task: a motor torque correction each control period.

``SpurGear-v0`` and the ids built on it (:mod:`gear_env.envs.registration`); the
arguments are :class:`~gear_env.envs.config.TorqueConfig`'s, the manual is
docs/environment.md.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from gear_env.dynamics.contact import (
    DRIVE,
    REGIME_NAMES,
    ContactLaw,
    ContactProblem,
    ContactStepper,
    period_map,
)
from gear_env.envs.actuator import augment
from gear_env.envs.config import CONTEXTS, TorqueConfig
from gear_env.envs.core import FUSED_CACHE_SIZE, OBSERVATION_BOUND, SpurGearTask
from gear_env.envs.plant import N_LINEAR, Layout, OperatingPoint, Plant, fused_maps
from gear_env.envs.sensors import (
    N_RAW,
    N_SENSORS,
    Sensors,
    SensorState,
    sensor_rows,
    sensor_scales,
)
from gear_env.envs.spaces import BoundedBox
from gear_env.model.gearbox import N_STATE, TH_B, TH_M, Y1
from gear_env.stiffness.transmission_error import TipRelief
from gear_env.support.validation import InputError, real_array

__all__ = ["TorqueTask"]


class TorqueTask(SpurGearTask):
    """Suppress the vibration by a motor torque correction (``SpurGear-v0``).

    Built from a :class:`~gear_env.envs.config.TorqueConfig` and overrides:
    ``TorqueTask(load_torque=20.0)``, ``TorqueTask(TorqueConfig(...), max_torque=10.0)``.
    The spaces, the reward, the episode and every argument: docs/environment.md and
    :class:`~gear_env.envs.config.TorqueConfig`.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import gear_env
    >>> env = gym.make("SpurGear-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (13,)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    >>> TorqueTask(load_torque=20.0).config.load_torque
    20.0
    """

    action_mode = "torque"
    config_type = TorqueConfig

    def _init_task(self, config: TorqueConfig) -> None:
        self.ranges["contact_ratio"] = config.contact_ratio_range
        self.max_torque = config.max_torque
        self.vibration_weight = config.vibration_weight
        self.action_weight = config.action_weight
        self.separation_penalty = config.separation_penalty
        self.cost_fraction = config.cost_fraction
        self.phase_encoding = config.phase_encoding
        self.actuator = config.actuator
        self.observation = config.observation
        self.sensors = Sensors.from_value(config.sensors)
        self.observed_contexts = config.observed_contexts
        self.contact = ContactLaw(config.backlash)
        self.impact_penalty = config.impact_penalty
        self.transmission_error = config.transmission_error
        self._te_plants: dict[OperatingPoint, tuple[Plant, ContactStepper]] = {}
        self._stepper: ContactStepper | None = None
        self._regime = DRIVE
        # observed linear entries: the scaled state and the actuator's states, or the raw
        # measurements and the pending commands (the lag's torque is not measured)
        n_act = self.actuator.n_states
        n_obs = N_LINEAR + n_act if self.observation == "state" else N_RAW + self.actuator.delay
        self.layout = Layout(N_STATE + n_act, n_obs)
        self._n_rate_limited = 0
        self._last_action = 0.0
        self._context_obs = np.zeros(len(self.observed_contexts))

    def _init_spaces(self, reference: Plant) -> None:
        self.sensor_scale = sensor_scales(reference, self.scale)
        # the sensors' noise blocks and delay line (only with observation="sensors")
        self._sensor_state: SensorState | None = None
        if self.observation == "sensors":
            self._sensor_state = SensorState(self.sensors, 1, self.sensor_scale)
        n = self.samples_per_mesh
        phase = np.arange(self.n_phases) / n  # mesh periods
        if self.phase_encoding == "trig":
            self._trig = np.stack([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], axis=1)
        else:
            self._trig = np.eye(n)[np.arange(self.n_phases) % n]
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

    # ------------------------------------------------------------------ plants
    def _plant(self, point: OperatingPoint) -> Plant:
        """The plant of ``point`` with the actuator's lag and the transmission error."""
        p = self._bare_plant(point)
        if self.transmission_error is None:
            return p
        hit = self._te_plants.get(point)
        if hit is None or hit[0].model is not p.model:
            hit = self._te_plant(p)
            self._te_plants[point] = hit
            if len(self._te_plants) > FUSED_CACHE_SIZE:
                self._te_plants.pop(next(iter(self._te_plants)))
        return hit[0]

    def _te_stepper(self, p: Plant) -> ContactStepper | None:
        """The transmission error's maps of a plant made by :meth:`_te_plant`, or None."""
        hit = self._te_plants.get(p.point)
        return hit[1] if hit is not None and hit[0] is p else None

    def _law(self, p: Plant) -> ContactLaw:
        """The contact law at a plant's point (a tip relief follows its contact ratio)."""
        spec = self.transmission_error
        if isinstance(spec, Mapping):  # {"kind": "tip_relief", "amplitude": m, "length": m}
            te = TipRelief.for_params(
                self.base_params, spec["amplitude"], spec["length"], p.point.contact_ratio
            )
        else:
            te = spec
        return ContactLaw(self.contact.backlash, te)

    def _te_plant(self, p: Plant) -> tuple[Plant, ContactStepper]:
        """``p`` with the transmission error's forcing in its drift and its orbit.

        The drive-side maps of the contact law with u = 0 are the error's own drift
        (:class:`ContactStepper`); the orbit is the periodic one under the nominal
        torques and the error.
        """
        from gear_env.dynamics.propagation import periodic_fixed_point

        stepper = self._contact_stepper(p)
        n = p.n_phases
        if stepper.n_phases != n:
            raise InputError(
                f"the transmission error's period ({stepper.n_phases // self.samples_per_mesh} "
                f"mesh periods) must divide the mesh model's ({n // self.samples_per_mesh})"
            )
        drift = p.step_drift + stepper.pieces.step_drift[DRIVE]
        period, offset = period_map(p.step_state, drift)
        rigid = p.model.rigid_body_motion(
            n / (self.samples_per_mesh * p.point.mesh_frequency), p.model.nominal_input
        )
        x = periodic_fixed_point(period, offset, p.model, rigid)
        orbit = np.empty_like(p.orbit)
        for j in range(n):
            orbit[j] = x
            x = p.step_state[j] @ x + drift[j]
        return dataclasses.replace(p, step_drift=drift, orbit=orbit), stepper

    def _build_maps(self, p: Plant) -> tuple[Any, ...]:
        if self.observation == "state" and self.actuator.ideal:
            maps = super()._build_maps(p)
            te_stepper = self._te_stepper(p)
            if te_stepper is None:
                return maps
            # The force of drive contact is k (s + mu s'), s = delta - e.
            lay = self.layout
            nxt = (np.arange(p.n_phases) + 1) % p.n_phases
            k = p.stiffness[nxt]
            mu = p.model.params.mesh_damping_factor
            w = maps[3].copy()
            w[:, lay.z_one, lay.y_force] -= k * (
                te_stepper.te_start[nxt] + mu * te_stepper.rate_start[nxt]
            )
            return (*maps[:3], w, *maps[4:])
        sensing = None
        rows = p.linear_rows / self.scale[:, None]
        offset = rows @ p.static
        system = augment(p, self.actuator)
        lay = self.layout
        if self.observation == "sensors":
            full = np.zeros((lay.n_obs, lay.n_state))
            past = np.zeros((lay.n_obs, lay.n_state))
            full[:N_RAW], past[:N_RAW] = sensor_rows(p, lay.n_state)
            d = self.actuator.delay
            full[N_RAW:, lay.n_state - d :] = np.eye(d)
            # encoders zeroed at the static preload (as the state's deviations are);
            # the accelerometer reads the absolute acceleration
            zero = np.zeros(lay.n_obs)
            zero[:2] = p.static[[TH_M, TH_B]]
            w = fused_maps(p, full, zero, p.static[Y1], self.y1_rms_ref, system, before=past)
            sensing = (full[:N_RAW], past[:N_RAW], zero[:N_RAW])
        else:
            # The actuator's states are observed as they are: the lag's torque over
            # max_torque, the pending commands in action units; their static value is 0.
            full = np.zeros((lay.n_obs, lay.n_state))
            full[:N_LINEAR, :N_STATE] = rows
            full[N_LINEAR:, N_STATE:] = np.eye(self.actuator.n_states)
            if self.actuator.n_lag:
                full[N_LINEAR, N_STATE] = 1.0 / p.max_torque
            pad = np.zeros(lay.n_obs)
            pad[:N_LINEAR] = offset
            w = fused_maps(p, full, pad, p.static[Y1], self.y1_rms_ref, system)
        floor = self.cost_fraction * p.mesh.mean * float(p.force_row @ p.static)
        return (p, rows, offset, w, system, floor, sensing)

    def _plant_loaded(self, p: Plant) -> None:
        if self.contact.backlash > 0.0:
            self._stepper = self._contact_stepper(p)

    def _contact_stepper(self, p: Plant) -> ContactStepper:
        """The contact law's maps at a plant's point (cached with the fused maps)."""
        key = ("contact", p.point)
        stepper = self._fused.get(key)
        if stepper is None or stepper.model is not p.model:
            problem = ContactProblem(
                p.model,
                p.mesh,
                self._law(p),
                p.point.mesh_frequency,
                self.samples_per_mesh,
                p.mesh.default_substeps,
            )
            stepper = ContactStepper(problem)
            self._fused[key] = stepper
            if len(self._fused) > 2 * FUSED_CACHE_SIZE:
                self._fused.popitem(last=False)
        return stepper

    def _y1_reference(self, p: Plant) -> float:
        """The y1 the vibration is measured from: the static preload's, or with a
        transmission error the mean of the open-loop orbit (the error's mean deflection
        is not vibration)."""
        if self._te_stepper(p) is None:
            return float(p.static[Y1])
        return float(p.orbit[:, Y1].mean())

    # ------------------------------------------------------------------ for the vector env
    @property
    def phase_features(self) -> NDArray[np.float64]:
        """The phase entries of the observation for each control phase, (n_phases, m)."""
        return self._trig

    @property
    def context_observation(self) -> NDArray[np.float64]:
        """This episode's observed context entries (empty without observed contexts)."""
        return self._context_obs

    @property
    def max_torque_change(self) -> float:
        """The rate limit's largest change of the torque in one step, N m (inf: none)."""
        return self._max_change

    @property
    def sensor_state(self) -> SensorState | None:
        """The sensors' state of this episode (None on a full-state task)."""
        return self._sensor_state

    @property
    def privileged_contexts(self) -> tuple[str, ...]:
        """The hidden contexts :meth:`privileged_observation` shows: every context drawn
        from a range that the task does not observe, in :data:`CONTEXTS` order."""
        return tuple(
            name
            for name in CONTEXTS
            if name not in self.observed_contexts
            and (rng := self.ranges.get(name)) is not None
            and rng[1] > rng[0]
        )

    @property
    def privileged_size(self) -> int:
        """The entries of :meth:`privileged_observation`."""
        return N_LINEAR + self.actuator.n_states + len(self.privileged_contexts)

    def privileged_observation(self, z: NDArray[np.float64] | None = None) -> NDArray[np.float32]:
        """What the simulator knows of the current step beyond the task's observation:
        the input of an asymmetric actor-critic's critic (:mod:`agents.privileged`).

        The full-state task's linear observation of the current state, whatever this
        task observes: the scaled deviations of the 12 states from the static preload
        (11 entries: the rigid rotation is dropped, as in ``observation="state"``) and the
        actuator's states as that task shows them (the lag's torque over ``max_torque``,
        the pending commands in action units); then the hidden contexts of
        :attr:`privileged_contexts`, each mapped from its range to [-1, 1] as an observed
        context is. Shape (:attr:`privileged_size`,), float32.

        ``z``: the augmented state to read instead of the episode's own (the vector env
        passes its row of an environment reset to this episode).
        """
        point = self._point
        cached = getattr(self, "_privileged_point", None)
        if cached is None or cached[0] is not point:  # once an episode
            hidden = [
                self._context_feature(name, float(getattr(point, name)))
                for name in self.privileged_contexts
            ]
            cached = (point, np.array(hidden), 1.0 / self.plant.max_torque)
            self._privileged_point = cached
        z = self._z if z is None else z
        out = np.empty(N_LINEAR + self.actuator.n_states + cached[1].size, np.float32)
        out[:N_LINEAR] = self._rows @ z[:N_STATE] - self._offset
        n = N_LINEAR + self.actuator.n_states
        out[N_LINEAR:n] = z[N_STATE : self.layout.n_state]
        if self.actuator.n_lag:
            out[N_LINEAR] = z[N_STATE] * cached[2]
        out[n:] = cached[1]
        return out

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

    def _steps_draw(self) -> bool:
        return self.observation == "sensors"  # the sensors' noise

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

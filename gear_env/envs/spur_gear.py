"""``SpurGear-v0``: vibration control of the 6-DOF spur gearbox, a Gymnasium environment."""

from __future__ import annotations

import math
import numbers
from collections import OrderedDict, deque
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from gear_env.envs.plant import (
    N_LINEAR,
    OperatingPoint,
    Plant,
    fused_maps,
    plant,
    reference_scales,
)
from gear_env.envs.registration import CONTACT_RATIO_EPISODE_STEPS, DEFAULT_MAX_EPISODE_STEPS
from gear_env.model.gearbox import Y1
from gear_env.model.geometry import contact_ratio_limit
from gear_env.model.params import GearboxParams
from gear_env.model.seed import CONTACT_RATIOS
from gear_env.stiffness.registry import ToothFault, fault_from_dict
from gear_env.support.plotting import pyplot
from gear_env.support.validation import InputError, integer, mapping, positive_number, real_number

__all__ = ["CONTACT_RATIO_EPISODE_STEPS", "DEFAULT_MAX_EPISODE_STEPS", "SpurGearEnv"]

#: Bound of the torque-mode observation box: an envelope (see the class docstring).
OBSERVATION_BOUND = 1.0e4
#: Operating points whose fused maps an environment keeps.
FUSED_CACHE_SIZE = 16
#: Contact ratio of the reference design that sets the observation and reward scales.
REFERENCE_CONTACT_RATIO = 1.6456
#: Mesh-frequency and load ranges the contact-ratio mode samples by default.
DEFAULT_CR_MODE_FREQUENCIES = (200.0, 2000.0)
DEFAULT_CR_MODE_LOADS = (15.0, 45.0)


#: What a reset changes besides the state vector: restored when a reset fails.
_RESET_STATE = (
    "_np_random",
    "_np_random_seed",
    "_point",
    "plant",
    "_rows",
    "_offset",
    "_w",
    "_y1_static",
    "_phase",
    "_n_clipped",
    "_history",
)


def _range(name: str, value: Any, lower: float) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lower <= lo <= hi):
        raise ValueError(f"{name} must satisfy {lower} <= low <= high (finite), got {value!r}")
    return lo, hi


class SpurGearEnv(gym.Env):
    r"""Suppress the vibration of a one-stage spur gearbox with time-varying mesh stiffness.

    ## Description

    The 6-DOF gearbox of the seed paper (pinion and gear lateral motion y1, y2 and
    rotations, motor and load inertias; ``docs/model.md``) with the rectangular mesh
    stiffness of contact ratio eps switching at the mesh frequency. Each step advances
    the model exactly over one control period (matrix-exponential maps precomputed at
    reset; no ODE solver in the step). Two action modes:

    - ``"torque"`` (default): the agent adds a motor torque correction, held over one
      control period (T_mesh / ``control_periods_per_mesh``, default T_mesh / 32).
    - ``"contact_ratio"``: the agent picks the design contact ratio for the current
      operating point; the step evaluates that design's steady state.

    ## Action Space

    | mode | space | meaning |
    |---|---|---|
    | torque | ``Box(-1, 1, (1,), float32)`` | motor torque correction / ``max_torque`` |
    | contact_ratio | ``Discrete(len(contact_ratios))`` | index into ``contact_ratios`` |

    Torque actions outside [-1, 1] are clipped and counted (``info["clipped"]``,
    ``info["n_clipped"]``); NaN or a wrong shape raises ``ValueError``.

    ## Observation Space

    Torque mode, ``Box(-1e4, 1e4, (13,), float32)`` (an envelope: a sustained full-scale
    torque moves y1 to about 250); deviations are
    from the static preload with the mean stiffness, each linear entry divided by its
    scale. Vibrating entries are scaled by their peak deviation on the open-loop periodic
    orbit of the reference design (eps = 1.6456, nominal mesh frequency and load), so
    open-loop values are of order one; the twists and the motor speed, which barely
    vibrate, by the change a sustained full-scale torque makes to the steady state (the
    twists follow it only on the couplings' 11 s time constant).

    | index | name | quantity | scale |
    |---|---|---|---|
    | 0 | y1 | pinion lateral displacement - static, m | orbit peak |
    | 1 | y2 | gear lateral displacement - static, m | orbit peak |
    | 2 | mesh_deflection | delta = Rb1 th1 - Rb2 th2 - y1 + y2 (DTE) - static, m | orbit peak |
    | 3 | input_twist | theta_m - theta_1 - static, rad | max_torque / k_c |
    | 4 | output_twist | theta_2 - theta_b - static, rad | its full-torque change |
    | 5-9 | ..._rate | rates of entries 0-4, m/s, rad/s | orbit peak |
    | 10 | motor_speed | motor speed deviation from nominal, rad/s | max_torque / (r^T C r) |
    | 11 | sin_mesh_phase | sin(2 pi phase), phase = t f_mesh mod 1 | 1 |
    | 12 | cos_mesh_phase | cos(2 pi phase) | 1 |

    Contact-ratio mode, ``Box(-1, 1, (2,), float32)``: the operating point, mesh
    frequency and load torque mapped linearly from their sampling ranges to [-1, 1]
    (0 for a fixed value).

    ## Rewards

    Torque mode: ``reward = -vibration_weight * (y1_dev / y1_rms_ref)**2 -
    action_weight * a**2`` after the step, where y1_dev = y1 - y1_static and y1_rms_ref
    is the open-loop RMS of y1_dev on the reference orbit (so an uncontrolled step
    averages about -vibration_weight at the reference point) and a the clipped action.
    ``info["vibration"]`` and ``info["action_cost"]`` hold the two terms (unweighted).
    A step that ends the episode (tooth separation) also costs ``separation_penalty``
    (default 1000, about half an episode of open-loop cost), so that ending early never
    pays.

    Contact-ratio mode: ``reward = -y1_rms(chosen eps) / y1_rms(eps = 1.6456)`` at the
    current operating point, both on the periodic steady state (the state the design
    settles in, computed exactly from the one-period map): -1 is the standard design's
    vibration, 0 none. The best choice is computable by brute force, evaluating every
    contact ratio of the grid at the operating point: :meth:`brute_force`.

    ## Starting State

    Torque mode: on the open-loop periodic steady state of the operating point at mesh
    phase ``options["phase"]`` (a control-period index, default 0). The operating point
    is the nominal one, or drawn uniformly from the given ranges (``np_random``), or set
    by ``options`` keys ``mesh_frequency``, ``load_torque``, ``contact_ratio``.
    Contact-ratio mode: an operating point as above; each step draws the next one.

    ## Episode End

    Truncation by ``TimeLimit`` (registered ``max_episode_steps=2048``, 64 mesh periods
    at 32 control periods each). Termination only for a physical end: tooth separation
    (the mesh force k delta + mu k delta' would turn negative, which this linear model
    cannot represent) or a non-finite state.

    ## Speed

    The load torque depends on speed (``load_damping`` c_L, N m s/rad: M2 + c_L
    (omega_b - Omega_b), a fan-like load), so the train's speed stays bounded under any
    admissible action sequence: a sustained correction dM settles at a motor speed
    deviation dM / (c_L (Rb1/Rb2)^2). The mesh keeps switching on the clock (phase
    t f_mesh), as in the seed.

    ## Arguments

    - ``action_mode``: ``"torque"`` or ``"contact_ratio"``.
    - ``params``: a ``GearboxParams`` (default the balanced Table 1); its torques and
      mesh frequency are replaced by the operating point's.
    - ``mesh_frequency`` (Hz, 570), ``load_torque`` (M2, N m, Table 1 balanced: 30.06),
      ``contact_ratio`` (1.6456): the nominal operating point.
    - ``mesh_frequency_range``, ``load_torque_range``, ``contact_ratio_range``: (low,
      high) to draw operating points from at reset (contact-ratio mode: each step; its
      defaults are 200-2000 Hz and 15-45 N m).
    - ``control_periods_per_mesh`` (32), ``max_torque`` (N m of action 1, default 25,
      about 2.1 M1: the periodic optimum of ``baselines`` peaks near 21 N m at the
      nominal point, so the bound is inactive there; random full-scale actions separate
      the teeth within a few steps), ``load_damping`` (N m s/rad, default 5: the speed
      loop's time constant J/(c_L (Rb1/Rb2)^2) is 7 ms), ``vibration_weight`` (1.0),
      ``action_weight`` (0.01), ``separation_penalty`` (1000), ``contact_ratios`` (grid
      of the contact-ratio mode,
      default the seed's nine), ``phase_encoding`` (``"trig"``: entries 11-12 as in the
      table; ``"one_hot"``: entries 11 onwards are a one-hot of the control phase,
      ``control_periods_per_mesh`` of them, for policies that need phase-scheduled
      gains), ``mesh`` (``"rectangular"``, the seed's two-level stiffness, or
      ``"potential_energy"``, the stiffness of the geometry whose equal addenda give the
      contact ratio; docs/environment.md), ``fault`` (a ``RootCrack`` or ``Spall`` of
      pinion tooth 0, or a dict such as ``{"kind": "crack", "depth": 0.002}``; needs the
      potential-energy mesh; the control phases then run over a pinion revolution,
      ``n_phases`` = spm N1, and the observation gains sin and cos of the pinion's angle),
      ``render_mode``.

    ## Version History

    - v0: initial version.

    ## Example

    >>> import gymnasium as gym
    >>> import gear_env
    >>> env = gym.make("SpurGear-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (13,)
    >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(
        self,
        action_mode: str = "torque",
        params: GearboxParams | None = None,
        mesh_frequency: float = 570.0,
        load_torque: float | None = None,
        contact_ratio: float = 1.6456,
        mesh_frequency_range: tuple[float, float] | None = None,
        load_torque_range: tuple[float, float] | None = None,
        contact_ratio_range: tuple[float, float] | None = None,
        control_periods_per_mesh: int = 32,
        max_torque: float = 25.0,
        load_damping: float = 5.0,
        vibration_weight: float = 1.0,
        action_weight: float = 0.01,
        separation_penalty: float = 1000.0,
        contact_ratios: tuple[float, ...] | None = None,
        phase_encoding: str = "trig",
        mesh: str = "rectangular",
        fault: ToothFault | dict[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        if action_mode not in ("torque", "contact_ratio"):
            raise ValueError(
                f"action_mode must be 'torque' or 'contact_ratio', got {action_mode!r}"
            )
        if params is None:
            params = GearboxParams.paper().balanced()
        if not isinstance(params, GearboxParams):
            raise ValueError(f"params must be a GearboxParams, got {type(params).__name__}")
        if isinstance(load_damping, bool) or not isinstance(load_damping, numbers.Real):
            raise ValueError(f"load_damping must be a number, got {load_damping!r}")
        if not (math.isfinite(load_damping) and load_damping >= 0):
            raise ValueError(f"load_damping must be finite and >= 0, got {load_damping!r}")
        spm = control_periods_per_mesh
        if isinstance(spm, bool) or not isinstance(spm, numbers.Integral) or spm < 2:
            raise ValueError(f"control_periods_per_mesh must be an integer >= 2, got {spm!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of human, rgb_array, None, got {render_mode!r}"
            )
        weights = (
            ("vibration_weight", vibration_weight),
            ("action_weight", action_weight),
            ("separation_penalty", separation_penalty),
        )
        for name, w in weights:
            if (
                isinstance(w, bool)
                or not isinstance(w, numbers.Real)
                or not (math.isfinite(w) and w >= 0)
            ):
                raise ValueError(f"{name} must be a finite number >= 0, got {w!r}")
        self.action_mode = action_mode
        self.base_params = params.replace(load_damping=float(load_damping))
        self.samples_per_mesh = int(spm)
        self.max_torque = positive_number("max_torque", max_torque)
        self.vibration_weight = float(vibration_weight)
        self.action_weight = float(action_weight)
        self.separation_penalty = float(separation_penalty)
        ratio = params.base_radius_pinion / params.base_radius_gear
        if load_torque is None:
            load_torque = params.motor_torque / ratio
        self.nominal = OperatingPoint(
            positive_number("mesh_frequency", mesh_frequency),
            positive_number("load_torque", load_torque),
            real_number(
                "contact_ratio",
                contact_ratio,
                low=1.0,
                high=round(contact_ratio_limit(params), 4),
            ),
        )
        if action_mode == "contact_ratio":
            mesh_frequency_range = mesh_frequency_range or DEFAULT_CR_MODE_FREQUENCIES
            load_torque_range = load_torque_range or DEFAULT_CR_MODE_LOADS
            if contact_ratio_range is not None:
                raise ValueError(
                    "contact_ratio_range does not apply to action_mode='contact_ratio'"
                )
        self.ranges = {
            "mesh_frequency": _range("mesh_frequency_range", mesh_frequency_range, 1e-9),
            "load_torque": _range("load_torque_range", load_torque_range, 1e-9),
            "contact_ratio": _range("contact_ratio_range", contact_ratio_range, 1.0),
        }
        if contact_ratios is None:
            grid = CONTACT_RATIOS
            if mesh == "potential_energy":
                # The geometry reaches only the seed's contact ratios below 2.0567.
                from gear_env.model.geometry import max_contact_ratio

                limit = max_contact_ratio(params)[0]
                grid = tuple(c for c in CONTACT_RATIOS if c < limit)
        else:
            grid = tuple(float(c) for c in contact_ratios)
        if len(grid) < 2 or not all(math.isfinite(c) and c >= 1.0 for c in grid):
            raise ValueError(
                f"contact_ratios must hold at least 2 values >= 1, got {contact_ratios!r}"
            )
        self.contact_ratios = grid
        self.render_mode = render_mode
        if mesh not in ("rectangular", "potential_energy"):
            raise ValueError(f"mesh must be 'rectangular' or 'potential_energy', got {mesh!r}")
        if isinstance(fault, dict):
            fault = fault_from_dict(fault)
        if fault is not None and mesh != "potential_energy":
            raise ValueError("a tooth fault needs mesh='potential_energy'")
        self.mesh = mesh
        self.fault = fault
        if mesh == "potential_energy":
            self._check_reachable()

        reference = self._plant(
            OperatingPoint(
                self.nominal.mesh_frequency, self.nominal.load_torque, REFERENCE_CONTACT_RATIO
            )
        )
        self.scale = reference_scales(reference)
        self.y1_rms_ref = reference.y1_rms()
        n = self.samples_per_mesh
        #: Control phases per period of the mesh model (spm, or spm N1 with a fault).
        self.n_phases = reference.n_phases
        phase = np.arange(self.n_phases) / n  # mesh periods
        if phase_encoding == "trig":
            self._trig = np.stack([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], axis=1)
        elif phase_encoding == "one_hot":
            self._trig = np.eye(n)[np.arange(self.n_phases) % n]
        else:
            raise ValueError(f"phase_encoding must be 'trig' or 'one_hot', got {phase_encoding!r}")
        if self.n_phases > n:
            # A faulted tooth: the pinion's angle within its revolution is observable too.
            turn = 2 * np.pi * np.arange(self.n_phases) / self.n_phases
            self._trig = np.hstack([self._trig, np.stack([np.sin(turn), np.cos(turn)], 1)])
        self.phase_encoding = phase_encoding
        if action_mode == "torque":
            self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
            self.observation_space = spaces.Box(
                -OBSERVATION_BOUND,
                OBSERVATION_BOUND,
                (N_LINEAR + self._trig.shape[1],),
                np.float32,
            )
        else:
            self.action_space = spaces.Discrete(len(grid))
            self.observation_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._point = self.nominal
        self._z = np.zeros(14)  # (state, 1, action): see fused_maps
        self._z[12] = 1.0
        self._phase = 0
        self._n_clipped = 0
        self._history: deque[tuple[float, float]] | None = None
        # Fused maps per operating point (reset to a seen point rebuilds nothing).
        self._fused: OrderedDict[OperatingPoint, tuple[Any, ...]] = OrderedDict()
        self._figure = None
        self._load_plant(reference)

    # ------------------------------------------------------------------ helpers
    def _plant(self, point: OperatingPoint) -> Plant:
        return plant(
            self.base_params,
            point,
            self.samples_per_mesh,
            self.max_torque,
            self.mesh,
            self.fault,
        )

    def _check_reachable(self) -> None:
        """Refuse contact ratios the geometry cannot reach (potential-energy mesh)."""
        from gear_env.model.geometry import max_contact_ratio

        limit = max_contact_ratio(self.base_params)[0]
        asked = {"contact_ratio": [self.nominal.contact_ratio]}
        if self.ranges["contact_ratio"] is not None:
            asked["contact_ratio_range"] = [self.ranges["contact_ratio"][1]]
        if self.action_mode == "contact_ratio":
            asked["contact_ratios"] = list(self.contact_ratios)
        for name, values in asked.items():
            bad = [v for v in values if not v < limit]
            if bad:
                raise ValueError(
                    f"{name} {bad} out of reach of the geometry with mesh='potential_energy': "
                    f"tip interference at contact ratio {limit:.4f} (equal addenda)"
                )

    def _load_plant(self, p: Plant) -> None:
        self.plant = p
        cached = self._fused.get(p.point)
        if cached is None or cached[0] is not p:
            rows = p.linear_rows / self.scale[:, None]
            offset = rows @ p.static
            w = fused_maps(p, rows, offset, p.static[Y1], self.y1_rms_ref)
            cached = (p, rows, offset, w)
            self._fused[p.point] = cached
            if len(self._fused) > FUSED_CACHE_SIZE:
                self._fused.popitem(last=False)
        else:
            self._fused.move_to_end(p.point)
        _, self._rows, self._offset, self._w = cached
        self._y1_static = p.static[Y1]

    def _draw_point(self, options: dict[str, Any]) -> OperatingPoint:
        values = {}
        for key in ("mesh_frequency", "load_torque", "contact_ratio"):
            rng = self.ranges[key]
            if key in options:
                if key == "contact_ratio":
                    values[key] = real_number(
                        "reset option contact_ratio",
                        options[key],
                        low=1.0,
                        high=round(contact_ratio_limit(self.base_params), 4),
                    )
                else:
                    values[key] = positive_number(f"reset option {key}", options[key])
                if self.action_mode == "contact_ratio" and rng is not None:
                    # The observation is the point's place in the ranges: stay inside.
                    real_number(f"reset option {key}", values[key], low=rng[0], high=rng[1])
            elif rng is not None:
                values[key] = float(self.np_random.uniform(*rng))
            else:
                values[key] = float(getattr(self.nominal, key))
        return OperatingPoint(**values)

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

    def _observe_point(self) -> NDArray[np.float32]:
        out = np.zeros(2, dtype=np.float32)
        for i, key in enumerate(("mesh_frequency", "load_torque")):
            rng = self.ranges[key]
            if rng is not None and rng[1] > rng[0]:
                value = getattr(self._point, key)
                out[i] = 2.0 * (value - rng[0]) / (rng[1] - rng[0]) - 1.0
        return out

    @property
    def _state(self) -> NDArray[np.float64]:
        return self._z[:12]

    def _observe(self) -> NDArray[np.float32]:
        obs = np.empty(N_LINEAR + self._trig.shape[1], dtype=np.float32)
        obs[:N_LINEAR] = self._rows @ self._z[:12] - self._offset
        obs[N_LINEAR:] = self._trig[self._phase]
        return obs

    def _info(self, **extra: Any) -> dict[str, Any]:
        return {
            "state": self._state.copy(),
            "phase": self._phase,
            "operating_point": self._point,
            "n_clipped": self._n_clipped,
            **extra,
        }

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        # A reset that fails (bad options) leaves the environment as it was.
        saved = {name: getattr(self, name) for name in _RESET_STATE}
        z = self._z.copy()
        try:
            return self._reset(seed, options)
        except BaseException:
            for name, value in saved.items():
                setattr(self, name, value)
            self._z[:] = z
            raise

    def check_reset(self, seed: Any, options: Any) -> dict[str, Any]:
        """Check the arguments of :meth:`reset` without changing anything.

        Returns the options as a dict; raises :class:`~gear_env.support.validation.InputError`
        naming what is wrong (a seed < 0, options that are not a mapping, an unknown
        key, a non-numeric or out-of-range value).
        """
        if seed is not None:
            integer("seed", seed, low=0)
        options = dict(mapping("reset options", {} if options is None else options))
        unknown = set(options) - {"mesh_frequency", "load_torque", "contact_ratio", "phase"}
        if unknown:
            raise InputError(f"unknown reset option(s): {', '.join(sorted(unknown))}")
        if self.action_mode == "contact_ratio":
            if "contact_ratio" in options or "phase" in options:
                raise InputError(
                    "contact_ratio mode takes only mesh_frequency and load_torque options"
                )
        phase = options.get("phase", 0)
        if (
            isinstance(phase, bool)
            or not isinstance(phase, numbers.Integral)
            or not 0 <= phase < self.n_phases
        ):
            raise InputError(f"phase must be an integer in [0, {self.n_phases}), got {phase!r}")
        for key in ("mesh_frequency", "load_torque", "contact_ratio"):
            if key in options:
                if key == "contact_ratio":
                    real_number(
                        "reset option contact_ratio",
                        options[key],
                        low=1.0,
                        high=round(contact_ratio_limit(self.base_params), 4),
                    )
                else:
                    positive_number(f"reset option {key}", options[key])
        return options

    def _reset(
        self, seed: int | None, options: Mapping[str, Any] | None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        options = self.check_reset(seed, options)
        if self.action_mode == "contact_ratio":
            super().reset(seed=seed)
            self._n_clipped = 0
            self._point = self._draw_point(options | {"contact_ratio": REFERENCE_CONTACT_RATIO})
            return self._observe_point(), self._info()
        phase = options.get("phase", 0)
        super().reset(seed=seed)
        self._n_clipped = 0
        self._point = self._draw_point(options)
        self._load_plant(self._plant(self._point))
        self._check_envelope()
        self._phase = int(phase)
        self._z[:12] = self.plant.orbit[self._phase]
        if self.render_mode is not None:
            self._history = deque(maxlen=4 * self.samples_per_mesh)
        return self._observe(), self._info()

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self.action_mode == "contact_ratio":
            return self._step_contact_ratio(action)
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (1,):
            raise ValueError(f"action must have shape (1,), got shape {a.shape}")
        value = float(a[0])
        if not math.isfinite(value):
            raise ValueError(f"action must be finite, got {value!r}")
        clipped = not -1.0 <= value <= 1.0
        if clipped:
            value = min(max(value, -1.0), 1.0)
            self._n_clipped += 1
        j = self._phase
        z = self._z
        z[13] = value
        y = z @ self._w[j]
        z[:12] = y[:12]
        self._phase = j = (j + 1) % self.n_phases
        force = float(y[23])
        vibration = float(y[24]) ** 2
        action_cost = value * value
        reward = -self.vibration_weight * vibration - self.action_weight * action_cost
        # A non-finite state makes the force and y1 non-finite too.
        terminated = not (force >= 0.0 and math.isfinite(vibration))
        if terminated:
            reward -= self.separation_penalty
        if self._history is not None:
            self._history.append((float(z[Y1]), float(self.plant.stiffness[j])))
        obs = np.empty(N_LINEAR + self._trig.shape[1], dtype=np.float32)
        obs[:N_LINEAR] = y[12:23]
        obs[N_LINEAR:] = self._trig[j]
        info = self._info(
            vibration=vibration,
            action_cost=action_cost,
            mesh_force=force,
            clipped=clipped,
            tooth_separation=force < 0.0,
        )
        return obs, float(reward), terminated, False, info
        return self._observe(), float(reward), terminated, False, info

    # ------------------------------------------------------------------ CR mode
    def design_vibration(self, point: OperatingPoint) -> float:
        """Steady-state y1 RMS (m) of a design: ``point.contact_ratio`` at its frequency/load."""
        return self._plant(point).y1_rms()

    def brute_force(self, point: OperatingPoint | None = None) -> dict[str, Any]:
        """Evaluate every contact ratio of the grid at an operating point (default current).

        Returns
        -------
        dict
            ``rewards`` (one per action), ``best_action``, ``best_reward``.
        """
        point = self._point if point is None else point
        ref = self.design_vibration(
            OperatingPoint(point.mesh_frequency, point.load_torque, REFERENCE_CONTACT_RATIO)
        )
        rewards = [
            -self.design_vibration(OperatingPoint(point.mesh_frequency, point.load_torque, c))
            / ref
            for c in self.contact_ratios
        ]
        best = int(np.argmax(rewards))
        return {"rewards": rewards, "best_action": best, "best_reward": rewards[best]}

    def _step_contact_ratio(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action)
        if a.shape not in ((), (1,)) or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"action must be an integer index, got {action!r}")
        index = int(a.reshape(()))
        if not 0 <= index < len(self.contact_ratios):
            raise ValueError(f"action must be in [0, {len(self.contact_ratios)}), got {index}")
        point = self._point
        eps = self.contact_ratios[index]
        vib = self.design_vibration(OperatingPoint(point.mesh_frequency, point.load_torque, eps))
        ref = self.design_vibration(
            OperatingPoint(point.mesh_frequency, point.load_torque, REFERENCE_CONTACT_RATIO)
        )
        reward = -vib / ref
        info = self._info(contact_ratio=eps, y1_rms=vib, y1_rms_reference=ref)
        self._point = self._draw_point({"contact_ratio": REFERENCE_CONTACT_RATIO})
        return self._observe_point(), float(reward), False, False, info

    # ------------------------------------------------------------------ rendering
    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        if self.render_mode == "rgb_array":
            plt = pyplot()
        else:  # "human": the user's interactive backend
            import matplotlib.pyplot as plt

        if self._figure is None:
            self._figure = plt.figure(figsize=(6, 4), dpi=80)
        fig = self._figure
        fig.clf()
        ax1, ax2 = fig.subplots(2, 1, sharex=True)
        hist = list(self._history or [])
        if self.action_mode == "torque" and hist:
            y1, k = np.array(hist).T
            steps = np.arange(-len(hist) + 1, 1) / self.samples_per_mesh
            ax1.plot(steps, (y1 - self._y1_static) * 1e9)
            ax2.step(steps, k / 1e8, where="post")
        ax1.set_ylabel("y1 - static [nm]")
        ax2.set_ylabel("k [1e8 N/m]")
        ax2.set_xlabel("mesh periods before now")
        ax1.set_title(
            f"SpurGear-v0: {self._point.mesh_frequency:g} Hz, "
            f"eps = {self._point.contact_ratio:.4f}"
        )
        fig.canvas.draw()
        if self.render_mode == "human":
            plt.pause(1.0 / self.metadata["render_fps"])
            return None
        return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_figure"] = None
        return state

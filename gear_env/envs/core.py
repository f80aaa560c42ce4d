"""The plant core every ``SpurGear`` task shares: operating points, the plant's maps, resets.

A task (:mod:`gear_env.envs.torque`, :mod:`gear_env.envs.design`) is a subclass of
:class:`SpurGearTask` that adds its action, observation and reward; the physics of a step
is the plant's (:mod:`gear_env.envs.plant`).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import numbers
from collections import OrderedDict, deque
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from gear_env.dynamics.contact import DRIVE, ContactLaw, ContactStepper, period_map
from gear_env.dynamics.simulation import simulation_memory
from gear_env.envs.actuator import Actuator, AugmentedSystem, augment
from gear_env.envs.plant import (
    N_LINEAR,
    SCALES,
    Layout,
    OperatingPoint,
    Plant,
    fused_maps,
    plant,
    reference_scales,
)
from gear_env.envs.sensors import N_RAW, Sensors, SensorState, sensor_rows, sensor_scales
from gear_env.model.gearbox import N_STATE, TH_B, TH_M, Y1
from gear_env.model.geometry import check_contact_ratio
from gear_env.model.params import GearboxParams
from gear_env.model.seed import CONTACT_RATIOS
from gear_env.stiffness.registry import ToothFault, fault_from_dict, is_geometric, mesh_names
from gear_env.stiffness.transmission_error import TipRelief, TransmissionError
from gear_env.stiffness.transmission_error import transmission_error as as_transmission_error
from gear_env.support.blas import single_thread
from gear_env.support.memory import check_memory
from gear_env.support.validation import InputError, integer, mapping, positive_number, real_number

__all__ = ["CONTEXTS", "OBSERVATION_BOUND", "RESET_OPTIONS", "UNCERTAINTIES", "SpurGearTask"]

#: Bound of the torque-mode observation box: an envelope (see the class docstring).
OBSERVATION_BOUND = 1.0e4
#: Operating points whose fused maps an environment keeps.
FUSED_CACHE_SIZE = 16
#: Contact ratio of the reference design that sets the observation and reward scales.
REFERENCE_CONTACT_RATIO = 1.6456
#: Mesh-frequency and load ranges the contact-ratio mode samples by default.
DEFAULT_CR_MODE_FREQUENCIES = (200.0, 2000.0)
DEFAULT_CR_MODE_LOADS = (15.0, 45.0)


#: The contexts of an episode: the operating point and the model-uncertainty scales
#: (:class:`gear_env.envs.plant.OperatingPoint`), in the observation's order.
CONTEXTS = ("mesh_frequency", "load_torque", "contact_ratio", *SCALES, "fault_size")
#: ``model_uncertainty`` keys and the context each spreads.
UNCERTAINTIES = {
    "mesh_stiffness": "mesh_stiffness_scale",
    "damping": "damping_scale",
    "bearing_stiffness": "bearing_stiffness_scale",
}
#: The keys ``reset(options=...)`` knows (a task may refuse some of them).
#: The context that names the episode's fault among the environment's (a string, hidden).
FAULT_KIND = "fault_kind"
RESET_OPTIONS = (*CONTEXTS, FAULT_KIND, "phase")
#: Default fraction of the static mesh force below which a step costs 1 (``info["cost"]``).
DEFAULT_COST_FRACTION = 0.25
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
    "_n_rate_limited",
    "_last_action",
    "_context_obs",
    "_force_floor",
    "_history",
    "_sensor_state",
    "_sensing",
    "_stepper",
    "_regime",
)


def _te_spec(value: Any) -> Any:
    """A transmission error argument: None, a TransmissionError, samples (m), or
    ``{"kind": "tip_relief", "amplitude": m, "length": m}`` (built at each point's
    contact ratio)."""
    if value is None or isinstance(value, TransmissionError):
        return value
    if isinstance(value, Mapping):
        data = dict(value)
        if data.get("kind") != "tip_relief" or set(data) != {"kind", "amplitude", "length"}:
            raise InputError(
                "transmission_error as a mapping is {'kind': 'tip_relief', 'amplitude': m, "
                f"'length': m}}, got {value!r}"
            )
        for key in ("amplitude", "length"):
            real_number(f"transmission_error {key}", data[key], low=0.0)
        return data
    return as_transmission_error(value)


def _range(name: str, value: Any, lower: float) -> tuple[float, float] | None:
    if value is None:
        return None
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a (low, high) pair, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lower <= lo <= hi):
        raise InputError(f"{name} must satisfy {lower} <= low <= high (finite), got {value!r}")
    return lo, hi


def _faults(value: Any) -> tuple[ToothFault, ...]:
    """The environment's faults from its ``fault`` argument: none, one (a fault or a
    dict), or several of distinct kinds (a list or tuple), one of which each episode
    has."""
    if value is None:
        return ()
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    if not items:
        raise InputError("fault must be a fault, a dict or a non-empty list of them, got []")
    faults = []
    for item in items:
        f = fault_from_dict(item) if isinstance(item, Mapping) else item
        if not isinstance(f, ToothFault):
            raise InputError(
                f"fault must be a ToothFault (RootCrack, Spall), a dict or a list of them, "
                f"got {type(f).__name__}"
            )
        faults.append(f)
    kinds = [f.kind for f in faults]
    if len(set(kinds)) != len(kinds):
        raise InputError(f"the faults drawn per episode must be of distinct kinds, got {kinds}")
    return tuple(faults)


#: Constant pieces per control period at most (the registry's models: 1, 8 or 16).
_MAX_SUBSTEPS = 16


def _check_map_memory(samples_per_mesh: int, periods: int) -> None:
    """Refuse a task whose one-period maps cannot fit, before a reset builds them."""
    samples = samples_per_mesh * periods
    check_memory(
        simulation_memory(0, samples, substeps=_MAX_SUBSTEPS),
        f"control_periods_per_mesh={samples_per_mesh} ({samples} maps per period)",
        "lower control_periods_per_mesh (the registered ids use 64)",
    )


class SpurGearTask(gym.Env):
    """Base of the two tasks: the plant core, operating points, atomic resets.

    Holds what both tasks share: the gearbox parameters and nominal operating point, the
    sampling ranges, the mesh model and fault, the reference plant that sets the
    scales, the plant of the current point with its fused maps, the drawing and checking
    of operating points, and :meth:`reset`'s guarantee that a failed reset changes
    nothing. Its arguments are documented on :class:`gear_env.envs.spur_gear.SpurGearEnv`.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    #: The task's action mode (each task class sets its own).
    action_mode = ""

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
        fault_size_range: tuple[float, float] | None = None,
        control_periods_per_mesh: int = 32,
        max_torque: float = 25.0,
        load_damping: float = 5.0,
        vibration_weight: float = 1.0,
        action_weight: float = 0.01,
        separation_penalty: float = 1000.0,
        contact_ratios: tuple[float, ...] | None = None,
        phase_encoding: str = "trig",
        mesh: str = "rectangular",
        fault: ToothFault | dict[str, Any] | list[Any] | tuple[Any, ...] | None = None,
        actuator: Actuator | dict[str, Any] | None = None,
        observation: str = "state",
        sensors: Sensors | dict[str, Any] | None = None,
        model_uncertainty: Mapping[str, float] | None = None,
        observed_contexts: tuple[str, ...] | list[str] = (),
        cost_fraction: float = DEFAULT_COST_FRACTION,
        design_space: str = "grid",
        design_bounds: tuple[float, float] | None = None,
        loss_weight: float = 0.0,
        backlash: float = 0.0,
        impact_penalty: float = 1.0,
        transmission_error: Any = None,
        render_mode: str | None = None,
    ) -> None:
        if action_mode != self.action_mode:
            raise InputError(
                f"{type(self).__name__} is the {self.action_mode!r} task, got "
                f"action_mode={action_mode!r}"
            )
        if params is None:
            params = GearboxParams.paper().balanced()
        if not isinstance(params, GearboxParams):
            raise InputError(f"params must be a GearboxParams, got {type(params).__name__}")
        if isinstance(load_damping, bool) or not isinstance(load_damping, numbers.Real):
            raise InputError(f"load_damping must be a number, got {load_damping!r}")
        if not (math.isfinite(load_damping) and load_damping >= 0):
            raise InputError(f"load_damping must be finite and >= 0, got {load_damping!r}")
        spm = control_periods_per_mesh
        integer("control_periods_per_mesh", spm, low=2)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(
                f"render_mode must be one of human, rgb_array, None, got {render_mode!r}"
            )
        weights = (
            ("vibration_weight", vibration_weight),
            ("action_weight", action_weight),
            ("separation_penalty", separation_penalty),
        )
        for name, w in weights:
            real_number(name, w, low=0.0)
        self.base_params = params.replace(load_damping=float(load_damping))
        self.samples_per_mesh = int(spm)
        self.max_torque = positive_number("max_torque", max_torque)
        self.vibration_weight = float(vibration_weight)
        self.action_weight = float(action_weight)
        self.separation_penalty = float(separation_penalty)
        self.cost_fraction = real_number("cost_fraction", cost_fraction, low=0.0, high=1.0)
        self.actuator = Actuator.from_value(actuator)
        if not self.actuator.ideal and self.action_mode != "torque":
            raise InputError("actuator applies to action_mode='torque' only")
        if observation not in ("state", "sensors"):
            raise InputError(f"observation must be 'state' or 'sensors', got {observation!r}")
        if observation == "sensors" and self.action_mode != "torque":
            raise InputError("observation='sensors' applies to action_mode='torque' only")
        if sensors is not None and observation != "sensors":
            raise InputError("sensors needs observation='sensors'")
        self.observation = observation
        self.sensors = Sensors.from_value(sensors)
        n_act = self.actuator.n_states
        # observed linear entries: the scaled state and the actuator's states, or the raw
        # measurements and the pending commands (the lag's torque is not measured)
        if observation == "state":
            n_obs = N_LINEAR + n_act
        else:
            n_obs = N_RAW + self.actuator.delay
        #: Where each quantity sits in a step's input and output rows.
        self.layout = Layout(N_STATE + n_act, n_obs)
        if load_torque is None:
            load_torque = params.balanced_load_torque()
        self.nominal = OperatingPoint(
            positive_number("mesh_frequency", mesh_frequency),
            positive_number("load_torque", load_torque),
            check_contact_ratio(params, contact_ratio),
        )
        mesh_frequency_range, load_torque_range = self._default_ranges(
            mesh_frequency_range, load_torque_range, contact_ratio_range
        )
        self.ranges = {
            "mesh_frequency": _range("mesh_frequency_range", mesh_frequency_range, 1e-9),
            "load_torque": _range("load_torque_range", load_torque_range, 1e-9),
            "contact_ratio": _range("contact_ratio_range", contact_ratio_range, 1.0),
            **self._uncertainty_ranges(model_uncertainty),
            "fault_size": _range("fault_size_range", fault_size_range, 1e-9),
        }
        self.observed_contexts = self._observed(observed_contexts)
        self.render_mode = render_mode
        if mesh not in mesh_names():
            raise InputError(f"mesh must be one of {', '.join(mesh_names())}, got {mesh!r}")
        faults = _faults(fault)
        fault = faults[0] if faults else None
        if fault is not None and mesh not in mesh_names(fault=True):
            raise InputError(
                f"a tooth fault needs mesh={' or '.join(map(repr, mesh_names(fault=True)))}"
            )
        self.mesh = mesh
        _check_map_memory(self.samples_per_mesh, params.pinion_teeth if faults else 1)
        #: The first (or only) fault: the nominal point's.
        self.fault = fault
        #: The faults one of which each episode has, by kind (drawn uniformly when several).
        self.faults: dict[str, ToothFault] = {f.kind: f for f in faults}
        if fault is None and self.ranges["fault_size"] is not None:
            raise InputError("fault_size_range needs a fault (its kind: crack or spall)")
        if fault is None and "fault_size" in self.observed_contexts:
            raise InputError("observed_contexts: fault_size needs a fault")
        if fault is not None:
            # the nominal point carries the fault's own size (a context like the others)
            self.nominal = dataclasses.replace(self.nominal, fault_size=fault.size)
        if (design_space, design_bounds) != ("grid", None) and self.action_mode != "contact_ratio":
            raise InputError("design_space and design_bounds apply to action_mode='contact_ratio'")
        self.design_space = design_space
        self._design_bounds = design_bounds
        self.loss_weight = real_number("loss_weight", loss_weight, low=0.0)
        if self.loss_weight > 0.0 and self.action_mode != "contact_ratio":
            raise InputError("loss_weight applies to action_mode='contact_ratio'")
        if self.loss_weight > 0.0 and not is_geometric(mesh):
            raise InputError(
                "loss_weight needs a geometric mesh (the losses come from the teeth): "
                f"mesh={' or '.join(map(repr, mesh_names(fault=True)))}"
            )
        self.contact = ContactLaw(real_number("backlash", backlash, low=0.0))
        self.impact_penalty = real_number("impact_penalty", impact_penalty, low=0.0)
        self.transmission_error = _te_spec(transmission_error)
        self._te_plants: dict[OperatingPoint, tuple[Plant, ContactStepper]] = {}
        if self.contact.backlash > 0.0 or self.transmission_error is not None:
            why = None
            if self.action_mode != "torque":
                why = "action_mode='torque'"
            elif not self.actuator.ideal:
                why = "the ideal actuator (actuator=None)"
            elif observation != "state":
                why = "observation='state'"
            if why is not None:
                raise InputError(
                    f"backlash > 0 or a transmission_error needs {why} in this version"
                )
        self._stepper: ContactStepper | None = None
        self._regime = DRIVE
        self._init_task(contact_ratios=contact_ratios, phase_encoding=phase_encoding)
        if is_geometric(mesh):
            self._check_reachable()

        reference = self._plant(
            OperatingPoint(
                self.nominal.mesh_frequency, self.nominal.load_torque, REFERENCE_CONTACT_RATIO
            ),
            transmission_error=False,  # the scales are v0's, with or without an error
            lag=False,  # and with or without an actuator
        )
        self.scale = reference_scales(reference)
        self.y1_rms_ref = reference.y1_rms()
        self.sensor_scale = sensor_scales(reference, self.scale)
        # the sensors' noise blocks and delay line (only with observation="sensors")
        self._sensor_state: SensorState | None = None
        if observation == "sensors":
            self._sensor_state = SensorState(self.sensors, 1, self.sensor_scale)
        #: Control phases per period of the mesh model (spm, or spm N1 with a fault).
        self.n_phases = reference.n_phases
        self._init_spaces()
        self._point = self.nominal
        self._z = np.zeros(self.layout.z_size)  # (state, 1, action): see fused_maps
        self._z[self.layout.z_one] = 1.0
        self._phase = 0
        self._n_clipped = 0
        self._n_rate_limited = 0
        self._last_action = 0.0
        self._context_obs = np.zeros(len(self.observed_contexts))
        self._force_floor = 0.0
        self._history: deque[tuple[int, float, float]] | None = None
        # Fused maps per operating point (reset to a seen point rebuilds nothing).
        self._fused: OrderedDict[OperatingPoint, tuple[Any, ...]] = OrderedDict()
        self._figure: Any = None  # the task's frame drawer (gear_env.envs.rendering)
        self._window: Any = None  # the "human" mode's window
        self._steps = 0
        self._return = 0.0
        self._last_reward = 0.0
        self._load_plant(reference)

    # ------------------------------------------------------------------ task hooks
    #: Reset options this task refuses.
    refused_options: tuple[str, ...] = ()
    #: Whether reset options must lie inside the sampling ranges.
    options_inside_ranges = False

    def _default_ranges(
        self, frequencies: Any, loads: Any, contact_ratios: Any
    ) -> tuple[Any, Any]:
        return frequencies, loads

    @staticmethod
    def _uncertainty_ranges(spreads: Mapping[str, float] | None) -> dict[str, Any]:
        """Ranges of the scale contexts: 1 -+ the relative spread of each uncertainty."""
        ranges: dict[str, Any] = {name: None for name in SCALES}
        if spreads is None:
            return ranges
        spreads = mapping("model_uncertainty", spreads)
        unknown = set(spreads) - set(UNCERTAINTIES)
        if unknown:
            raise InputError(
                f"unknown model_uncertainty key(s): {', '.join(sorted(unknown))}; known: "
                + ", ".join(UNCERTAINTIES)
            )
        for key, spread in spreads.items():
            value = real_number(f"model_uncertainty {key}", spread, low=0.0)
            if not value < 1.0:
                raise InputError(
                    f"model_uncertainty {key} is a relative spread below 1 (a scale must "
                    f"stay positive), got {spread!r}"
                )
            if value > 0.0:
                ranges[UNCERTAINTIES[key]] = (1.0 - value, 1.0 + value)
        return ranges

    def _observed(self, names: Any) -> tuple[str, ...]:
        if isinstance(names, str) or not all(isinstance(n, str) for n in names):
            raise InputError(f"observed_contexts must be a list of context names, got {names!r}")
        if FAULT_KIND in names:
            raise InputError(
                "observed_contexts: fault_kind is a hidden context in this version (a name, "
                "not a number to scale); show fault_size, or leave the kind to be inferred"
            )
        unknown = [n for n in names if n not in CONTEXTS]
        if unknown:
            raise InputError(
                f"unknown observed context(s): {', '.join(unknown)}; known: " + ", ".join(CONTEXTS)
            )
        if len(set(names)) != len(names):
            raise InputError(f"observed_contexts repeats a name: {list(names)}")
        return tuple(names)

    def context_features(self, point: OperatingPoint) -> NDArray[np.float64]:
        """The observed contexts of ``point``: each mapped from its range to [-1, 1].

        A context drawn from (low, high) shows 2 (v - low) / (high - low) - 1, beyond +-1
        for a point set outside the range by ``reset(options=...)``; a fixed context
        shows (v - nominal) / nominal, 0 at its value.
        """
        out = np.empty(len(self.observed_contexts))
        for i, name in enumerate(self.observed_contexts):
            out[i] = self._context_feature(name, float(getattr(point, name)))
        return out

    def _context_feature(self, name: str, value: float) -> float:
        rng = self.ranges[name]
        if rng is not None and rng[1] > rng[0]:
            return 2.0 * (value - rng[0]) / (rng[1] - rng[0]) - 1.0
        ref = float(getattr(self.nominal, name))
        return (value - ref) / ref

    def known_point(self) -> OperatingPoint:
        """The current point as a controller can know it: the observed contexts at their
        values, the hidden ones at their nominal values (Table 1's gearbox, the nominal
        operating point)."""
        values = {
            name: getattr(self._point if name in self.observed_contexts else self.nominal, name)
            for name in CONTEXTS
        }
        return OperatingPoint(**values)

    def fault_of(self, point: OperatingPoint) -> ToothFault | None:
        """The fault of ``point``: the environment's fault of its ``fault_kind`` (None: the
        first), before ``fault_size`` replaces its size."""
        if point.fault_kind is None:
            return self.fault
        return self.faults[point.fault_kind]

    def model_plant(self, point: OperatingPoint) -> Plant:
        """The plant of ``point`` with this environment's gearbox, mesh model and fault."""
        return self._plant(point)

    def _init_task(self, contact_ratios: Any, phase_encoding: str) -> None:
        """Task-specific arguments (checked before any plant is built)."""

    def _init_spaces(self) -> None:
        raise NotImplementedError

    def _design_grid(self, contact_ratios: Any) -> tuple[float, ...]:
        """The contact ratios of the design task (default the seed's reachable ones)."""
        if contact_ratios is None:
            grid = CONTACT_RATIOS
            if is_geometric(self.mesh):
                # The geometry reaches only the seed's contact ratios below its limit.
                from gear_env.stiffness.potential_energy import reachable_contact_ratio

                limit = reachable_contact_ratio(self.base_params, self.mesh)
                grid = tuple(c for c in CONTACT_RATIOS if c < limit)
        else:
            grid = tuple(float(c) for c in contact_ratios)
        if len(grid) < 2 or not all(math.isfinite(c) and c >= 1.0 for c in grid):
            raise InputError(
                f"contact_ratios must hold at least 2 values >= 1, got {contact_ratios!r}"
            )
        return grid

    def _asked_contact_ratios(self) -> dict[str, list[float]]:
        return {}

    def _reset(
        self, seed: int | None, options: Mapping[str, Any] | None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        raise NotImplementedError

    # ------------------------------------------------------------------ public state
    @property
    def phase(self) -> int:
        """Control phase of the next step, in [0, n_phases)."""
        return self._phase

    @property
    def state(self) -> NDArray[np.float64]:
        """The plant state (12, in :data:`gear_env.model.gearbox.STATE_NAMES` order), a copy."""
        return self._z[:N_STATE].copy()

    @property
    def augmented_state(self) -> NDArray[np.float64]:
        """The plant and actuator state X (:mod:`gear_env.envs.actuator`), a copy."""
        return self._z[self.layout.z_state].copy()

    @property
    def fused(self) -> NDArray[np.float64]:
        """The fused per-phase maps of the current plant, (n_phases, z_size, y_size), read
        only; (n_phases, 14, 25) with the ideal actuator. Layout: :attr:`layout`."""
        return self._w

    @property
    def system(self) -> AugmentedSystem:
        """The per-phase maps of the plant with its actuator (the plant's own if ideal)."""
        return self._system

    # ------------------------------------------------------------------ helpers
    def _plant(
        self, point: OperatingPoint, transmission_error: bool = True, lag: bool = True
    ) -> Plant:
        """The plant of ``point``, built with the actuator's lag (``lag=False``: without
        it, as the observation scales' reference is) and the transmission error."""
        p = plant(
            self.base_params,
            point,
            self.samples_per_mesh,
            self.max_torque,
            self.mesh,
            self.fault_of(point),
            self.actuator.cutoff if lag else None,
        )
        if not transmission_error or self.transmission_error is None:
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

    def _check_reachable(self) -> None:
        """Refuse contact ratios the geometry cannot reach (potential-energy mesh)."""
        from gear_env.stiffness.potential_energy import reachable_contact_ratio

        limit = reachable_contact_ratio(self.base_params, self.mesh)
        asked = {"contact_ratio": [self.nominal.contact_ratio]}
        if self.ranges["contact_ratio"] is not None:
            asked["contact_ratio_range"] = [self.ranges["contact_ratio"][1]]
        asked.update(self._asked_contact_ratios())
        for name, values in asked.items():
            bad = [v for v in values if not v < limit]
            if bad:
                raise InputError(
                    f"{name} {bad} out of reach of the geometry with mesh={self.mesh!r}: "
                    f"interference from contact ratio {limit:.4f} (equal addenda; "
                    "gear_env.stiffness.potential_energy.reachable_contact_ratio)"
                )

    def _load_plant(self, p: Plant) -> None:
        cached = self._fused.get(p.point)
        if cached is None or cached[0] is not p:
            # Building: small matrices, where BLAS threads only cost (plant.plant). A
            # cache hit skips the block (entering it costs about 20 us).
            with single_thread():
                self._load_plant_maps(p, None)
        else:
            self._load_plant_maps(p, cached)

    def _load_plant_maps(self, p: Plant, cached: tuple[Any, ...] | None) -> None:
        self.plant = p
        if cached is None:
            sensing = None
            rows = p.linear_rows / self.scale[:, None]
            offset = rows @ p.static
            system = augment(p, self.actuator)
            if self.observation == "sensors":
                lay = self.layout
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
            elif self.actuator.ideal:
                w = fused_maps(p, rows, offset, self._y1_reference(p), self.y1_rms_ref)
                te_stepper = self._te_stepper(p)
                if te_stepper is not None:
                    # The force of drive contact is k (s + mu s'), s = delta - e.
                    lay = self.layout
                    nxt = (np.arange(p.n_phases) + 1) % p.n_phases
                    k = p.stiffness[nxt]
                    mu = p.model.params.mesh_damping_factor
                    w = w.copy()
                    w[:, lay.z_one, lay.y_force] -= k * (
                        te_stepper.te_start[nxt] + mu * te_stepper.rate_start[nxt]
                    )
            else:
                # The actuator's states are observed as they are: the lag's torque over
                # max_torque, the pending commands in action units; their static value is 0.
                lay = self.layout
                full = np.zeros((lay.n_obs, lay.n_state))
                full[:N_LINEAR, :N_STATE] = rows
                full[N_LINEAR:, N_STATE:] = np.eye(self.actuator.n_states)
                if self.actuator.n_lag:
                    full[N_LINEAR, N_STATE] = 1.0 / p.max_torque
                pad = np.zeros(lay.n_obs)
                pad[:N_LINEAR] = offset
                w = fused_maps(p, full, pad, p.static[Y1], self.y1_rms_ref, system)
            floor = self.cost_fraction * p.mesh.mean * float(p.force_row @ p.static)
            cached = (p, rows, offset, w, system, floor, sensing)
            self._fused[p.point] = cached
            if len(self._fused) > FUSED_CACHE_SIZE:
                self._fused.popitem(last=False)
        else:
            self._fused.move_to_end(p.point)
        _, self._rows, self._offset, self._w, self._system, self._force_floor, sensing = cached
        self._sensing = sensing
        self._y1_static = self._y1_reference(p)
        if self.contact.backlash > 0.0:
            stepper = self._contact_stepper(p)
            self._stepper = stepper

    def _contact_stepper(self, p: Plant) -> ContactStepper:
        """The contact law's maps at a plant's point (cached with the fused maps)."""
        key = ("contact", p.point)
        stepper = self._fused.get(key)
        if stepper is None or stepper.model is not p.model:
            stepper = ContactStepper(
                p.model,
                p.mesh,
                self._law(p),
                p.point.mesh_frequency,
                self.samples_per_mesh,
                p.mesh.default_substeps,
            )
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

    def _draw_point(self, options: dict[str, Any]) -> OperatingPoint:
        """The operating point: the (checked) options, else drawn from the ranges, else nominal."""
        values = {}
        for key in CONTEXTS:
            rng = self.ranges[key]
            if key in options:  # checked by check_reset
                values[key] = float(options[key])
            elif rng is not None:
                values[key] = float(self.np_random.uniform(*rng))
            else:
                values[key] = getattr(self.nominal, key)  # fault_size may be None
        if FAULT_KIND in options:
            values[FAULT_KIND] = options[FAULT_KIND]
        elif len(self.faults) > 1:  # drawn last: one-fault streams are v0's
            kinds = tuple(self.faults)
            values[FAULT_KIND] = kinds[int(self.np_random.integers(len(kinds)))]
        return OperatingPoint(**values)

    @property
    def _state(self) -> NDArray[np.float64]:
        return self._z[:N_STATE]

    @property
    def operating_point(self) -> OperatingPoint:
        """The episode's operating point: every context, hidden ones included."""
        return self._point

    def _point_numbers(self) -> tuple[NDArray[np.float64], int]:
        """The episode's point as ``info`` carries it (made once per point, read-only)."""
        point = self._point
        cached = getattr(self, "_numbers", None)
        if cached is None or cached[0] is not point:
            values = np.array([float(getattr(point, k) or 0.0) for k in CONTEXTS])
            values.flags.writeable = False
            cached = self._numbers = (point, values, self._fault_index(point))
        return cached[1], cached[2]

    def _info(self, **extra: Any) -> dict[str, Any]:
        # Numbers only (vectorising libraries stack info entries): the contexts in CONTEXTS
        # order, 0 for the size of no fault; the fault's kind as its index among the
        # environment's faults (-1: none). The object: operating_point.
        values, fault_kind = self._point_numbers()
        info = {
            "state": self._z[:N_STATE].copy(),
            "phase": self._phase,
            "operating_point": values,
            "fault_kind": fault_kind,
            "n_clipped": self._n_clipped,
        }
        if not self.actuator.ideal:
            info.update(self._actuator_info())
        info.update(extra)
        return info

    def point_from_info(self, info: Mapping[str, Any]) -> OperatingPoint:
        """The :class:`OperatingPoint` an ``info`` of this environment describes (its
        ``operating_point`` array and ``fault_kind`` index)."""
        values = dict(zip(CONTEXTS, (float(v) for v in info["operating_point"]), strict=True))
        if not self.faults:
            values["fault_size"] = None
        index = int(info["fault_kind"])
        kind = tuple(self.faults)[index] if len(self.faults) > 1 else None
        return OperatingPoint(**values, fault_kind=kind if index >= 0 else None)

    def _fault_index(self, point: OperatingPoint) -> int:
        if not self.faults:
            return -1
        kinds = tuple(self.faults)
        return 0 if point.fault_kind is None else kinds.index(point.fault_kind)

    def _actuator_info(self) -> dict[str, Any]:
        return {
            "augmented_state": self._z[self.layout.z_state].copy(),
            "n_rate_limited": self._n_rate_limited,
        }

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        # A reset that fails (bad options) leaves the environment as it was.
        saved = {name: getattr(self, name) for name in _RESET_STATE}
        if self._sensor_state is not None:  # changed in place by a reset
            saved["_sensor_state"] = copy.deepcopy(self._sensor_state)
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
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise InputError(f"unknown reset option(s): {', '.join(sorted(unknown))}")
        refused = set(options) & set(self.refused_options)
        if refused:
            raise InputError(
                f"{self.action_mode} mode takes no {', '.join(sorted(refused))} option; its "
                "options: " + ", ".join(k for k in RESET_OPTIONS if k not in self.refused_options)
            )
        integer("phase", options.get("phase", 0), low=0, below=self.n_phases)
        kind = options.get(FAULT_KIND)
        if FAULT_KIND in options and not (isinstance(kind, str) and kind in self.faults):
            raise InputError(
                f"reset option fault_kind must be one of the environment's faults "
                f"({', '.join(map(repr, self.faults)) or 'none'}), got {options[FAULT_KIND]!r}"
            )
        for key in CONTEXTS:
            if key not in options:
                continue
            what = f"reset option {key}"
            if key == "fault_size" and self.fault is None:
                raise InputError("reset option fault_size needs an environment with a fault")
            if key == "contact_ratio":
                options[key] = check_contact_ratio(self.base_params, options[key], what)
            else:
                options[key] = positive_number(what, options[key])
            rng = self.ranges[key]
            if self.options_inside_ranges and rng is not None:
                # The observation is the point's place in the ranges: stay inside.
                real_number(what, options[key], low=rng[0], high=rng[1])
            if key in self.observed_contexts:
                feature = self._context_feature(key, options[key])
                if not abs(feature) <= OBSERVATION_BOUND:
                    raise InputError(
                        f"{what} = {options[key]:g} is observed as {feature:.3g}, outside the "
                        f"observation bound {OBSERVATION_BOUND:g}: it lies too far from the "
                        "task's range"
                    )
        return options

    def render(self) -> NDArray[np.uint8] | None:
        """The current frame (``rgb_array``: an (480, 640, 3) uint8 array), or shown in a
        window (``human``, with the user's own matplotlib backend)."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        frame = self._frame()
        if self.render_mode == "rgb_array":
            return frame
        import matplotlib.pyplot as plt  # the user's interactive backend, not switched

        if self._window is None:
            fig, ax = plt.subplots(figsize=(frame.shape[1] / 80, frame.shape[0] / 80), dpi=80)
            ax.set_axis_off()
            fig.subplots_adjust(0, 0, 1, 1)
            self._window = (fig, ax.imshow(frame))
        self._window[1].set_data(frame)
        plt.pause(1.0 / self.metadata["render_fps"])
        return None

    def _frame(self) -> NDArray[np.uint8]:
        raise NotImplementedError

    def _title(self) -> str:
        p = self._point
        return (
            f"{type(self).__name__}: {p.mesh_frequency:g} Hz, {p.load_torque:.3g} N m, "
            f"eps = {p.contact_ratio:.4f}"
        )

    def close(self) -> None:
        self._figure = None
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_figure"] = None
        state["_window"] = None
        return state

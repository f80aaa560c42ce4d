"""The plant core every ``SpurGear`` task shares: operating points, the plant's maps, resets.

A task (:mod:`gear_env.envs.torque`, :mod:`gear_env.envs.design`) is a subclass of
:class:`SpurGearTask` built from its config (:mod:`gear_env.envs.config`) that adds its
action, observation and reward; the physics of a step is the plant's
(:mod:`gear_env.envs.plant`).
"""

from __future__ import annotations

import copy
import dataclasses
from collections import OrderedDict, deque
from collections.abc import Hashable, Mapping
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from gear_env.dynamics.contact import ContactLaw
from gear_env.dynamics.simulation import simulation_memory
from gear_env.envs.actuator import Actuator, AugmentedSystem, augment
from gear_env.envs.config import (
    CONTEXTS,
    DEFAULT_COST_FRACTION,
    DEFAULT_MAX_TORQUE,
    FAULT_KIND,
    UNCERTAINTIES,
    TaskConfig,
)
from gear_env.envs.plant import (
    N_LINEAR,
    Layout,
    OperatingPoint,
    Plant,
    fused_maps,
    plant,
    reference_scales,
)
from gear_env.model.gearbox import N_STATE, Y1
from gear_env.model.geometry import check_contact_ratio
from gear_env.model.params import GearboxParams
from gear_env.stiffness.registry import ToothFault, is_geometric
from gear_env.support.blas import single_thread
from gear_env.support.memory import check_memory
from gear_env.support.validation import InputError, integer, mapping, positive_number, real_number

__all__ = [
    "CONTEXTS",
    "DEFAULT_COST_FRACTION",
    "OBSERVATION_BOUND",
    "RESET_OPTIONS",
    "UNCERTAINTIES",
    "SpurGearTask",
]

#: Bound of the torque-mode observation box: an envelope (see the class docstring).
OBSERVATION_BOUND = 1.0e4
#: Operating points whose fused maps an environment keeps.
FUSED_CACHE_SIZE = 16
#: Contact ratio of the reference design that sets the observation and reward scales.
REFERENCE_CONTACT_RATIO = 1.6456
#: The keys ``reset(options=...)`` knows (a task may refuse some of them).
RESET_OPTIONS = (*CONTEXTS, FAULT_KIND, "phase")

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
    nothing. A task is built from its config (:attr:`config_type`) and overrides:
    ``Task(config=None, *, render_mode=None, **overrides)``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}
    #: The task's action mode (each task class sets its own).
    action_mode = ""
    #: The config class of the task's arguments.
    config_type: ClassVar[type[TaskConfig]] = TaskConfig
    # What a task without these arguments has (the torque task sets its own): the ideal
    # actuator, the full state, no contact law, no observed context.
    actuator = Actuator()
    observation = "state"
    transmission_error: Any = None
    contact = ContactLaw()
    cost_fraction = DEFAULT_COST_FRACTION
    observed_contexts: tuple[str, ...] = ()
    max_torque = DEFAULT_MAX_TORQUE

    def __init__(
        self,
        config: TaskConfig | None = None,
        *,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        cfg = self.config_type.build(config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(
                f"render_mode must be one of human, rgb_array, None, got {render_mode!r}"
            )
        #: The task's arguments (frozen; ``dataclasses.replace`` for a variant).
        self.config = cfg
        self.render_mode = render_mode
        params = cfg.params if cfg.params is not None else GearboxParams.paper().balanced()
        self.base_params = params.replace(load_damping=float(cfg.load_damping))
        self.samples_per_mesh = int(cfg.control_periods_per_mesh)
        load = params.balanced_load_torque() if cfg.load_torque is None else cfg.load_torque
        self.nominal = OperatingPoint(
            cfg.mesh_frequency,
            positive_number("load_torque", load),
            check_contact_ratio(params, cfg.contact_ratio),
        )
        self.ranges = cfg.context_ranges()
        self.mesh = cfg.mesh
        faults = cfg.fault
        _check_map_memory(self.samples_per_mesh, params.pinion_teeth if faults else 1)
        #: The first (or only) fault: the nominal point's.
        self.fault: ToothFault | None = faults[0] if faults else None
        #: The faults one of which each episode has, by kind (drawn uniformly when several).
        self.faults: dict[str, ToothFault] = {f.kind: f for f in faults}
        if self.fault is not None:
            # the nominal point carries the fault's own size (a context like the others)
            self.nominal = dataclasses.replace(self.nominal, fault_size=self.fault.size)
        #: Where each quantity sits in a step's input and output rows.
        self.layout = Layout(N_STATE, N_LINEAR)
        self._init_task(cfg)
        if is_geometric(self.mesh):
            self._check_reachable()
        reference = self._bare_plant(
            OperatingPoint(
                self.nominal.mesh_frequency, self.nominal.load_torque, REFERENCE_CONTACT_RATIO
            ),
            lag=False,  # the scales are v0's, with or without an actuator or an error
        )
        self.scale = reference_scales(reference)
        self.y1_rms_ref = reference.y1_rms()
        #: Control phases per period of the mesh model (spm, or spm N1 with a fault).
        self.n_phases = reference.n_phases
        self._init_spaces(reference)
        self._point = self.nominal
        self._z = np.zeros(self.layout.z_size)  # (state, 1, action): see fused_maps
        self._z[self.layout.z_one] = 1.0
        self._phase = 0
        self._n_clipped = 0
        self._history: deque[tuple[int, float, float]] | None = None
        # Fused maps per operating point (reset to a seen point rebuilds nothing).
        self._fused: OrderedDict[Any, Any] = OrderedDict()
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

    def _init_task(self, config: Any) -> None:
        """The task's own arguments, from its config (before any plant is built)."""

    def _init_spaces(self, reference: Plant) -> None:
        """The spaces (and what the task derives from the reference plant)."""
        raise NotImplementedError

    def _asked_contact_ratios(self) -> dict[str, list[float]]:
        """The task's contact ratios besides the nominal one and its range, by argument."""
        return {}

    def _reset(
        self, seed: int | None, options: Mapping[str, Any] | None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        raise NotImplementedError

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
    def force_floor(self) -> float:
        """The mesh force below which a torque step costs (``info["cost"]``), N: the
        task's ``cost_fraction`` of the episode's static mesh force."""
        return float(self._force_floor)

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

    # ------------------------------------------------------------------ plants
    def _bare_plant(self, point: OperatingPoint, lag: bool = True) -> Plant:
        """The plant of ``point``, with the actuator's lag (``lag=False``: without it, as
        the observation scales' reference is)."""
        return plant(
            self.base_params,
            point,
            self.samples_per_mesh,
            self.max_torque,
            self.mesh,
            self.fault_of(point),
            self.actuator.cutoff if lag else None,
        )

    def _plant(self, point: OperatingPoint) -> Plant:
        """The plant of ``point`` a step runs on (the torque task adds its error)."""
        return self._bare_plant(point)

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
                cached = self._build_maps(p)
            self._fused[p.point] = cached
            if len(self._fused) > FUSED_CACHE_SIZE:
                self._fused.popitem(last=False)
        else:
            self._fused.move_to_end(p.point)
        self.plant = p
        _, self._rows, self._offset, self._w, self._system, self._force_floor, sensing = cached
        self._sensing = sensing
        self._y1_static = self._y1_reference(p)
        self._plant_loaded(p)

    def _build_maps(self, p: Plant) -> tuple[Any, ...]:
        """What a step at ``p`` reads: (plant, observation rows, offset, fused maps,
        system, force floor, sensing); the full state with the ideal actuator here."""
        rows = p.linear_rows / self.scale[:, None]
        offset = rows @ p.static
        w = fused_maps(p, rows, offset, self._y1_reference(p), self.y1_rms_ref)
        floor = self.cost_fraction * p.mesh.mean * float(p.force_row @ p.static)
        return (p, rows, offset, w, augment(p, self.actuator), floor, None)

    def _plant_loaded(self, p: Plant) -> None:
        """A task's own work once ``p`` is the current plant."""

    def _y1_reference(self, p: Plant) -> float:
        """The y1 the vibration is measured from: the static preload's."""
        return float(p.static[Y1])

    def episode_key(self, seed: int | None, options: Mapping[str, Any] | None) -> Hashable:
        """What decides the episode that ``reset(seed=seed, options=options)`` starts.

        Two resets with equal keys start the same episode, which the same actions then
        repeat step for step: the options always count, the seed only where the task
        draws from it (a context with a range that the options do not set, the fault's
        kind among several, a step's noise: :meth:`_steps_draw`). An evaluation runs
        each key once (:func:`baselines.scores.run_episodes`).
        """
        opts = dict(options or {})
        drawn = (
            self._steps_draw()
            or any(self.ranges.get(k) is not None and k not in opts for k in CONTEXTS)
            or (len(self.faults) > 1 and FAULT_KIND not in opts)
        )
        try:
            settled = tuple(sorted(opts.items()))
            hash(settled)
        except TypeError:  # (an option reset would refuse: no two such alike)
            return object()
        if not drawn:
            return (None, settled)
        return object() if seed is None else (int(seed), settled)

    def _steps_draw(self) -> bool:
        """Whether a step draws from the episode's generator (none here)."""
        return False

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
        # A reset that fails (bad options) leaves the environment as it was: its
        # attributes are restored as a whole, with copies of what a reset changes in
        # place (the state vector, the sensors' noise, the generator's position).
        saved = self.__dict__.copy()
        z = self._z.copy()
        sensors = getattr(self, "_sensor_state", None)
        sensors = copy.deepcopy(sensors) if sensors is not None else None
        rng = self._np_random
        rng_state = rng.bit_generator.state if rng is not None else None
        try:
            return self._reset(seed, options)
        except BaseException:
            self.__dict__.clear()
            self.__dict__.update(saved)
            self._z[:] = z
            if sensors is not None:
                self._sensor_state = sensors
            if rng is not None:
                rng.bit_generator.state = rng_state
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

"""The arguments of the two tasks: one frozen, documented config dataclass per task.

A task is built from its config and keyword overrides: ``TorqueTask(TorqueConfig(...))``,
``TorqueTask(load_torque=20.0)`` and ``gym.make("SpurGear-v0", load_torque=20.0)`` all go
through :meth:`TaskConfig.build`. Each config checks its own fields when it is made
(``dataclasses.replace`` checks again), so a task receives only values that are valid on
their own; what needs the gearbox (the contact ratios its geometry reaches, the balanced
load) the task checks when it builds its plants.

:class:`TaskConfig` holds what both tasks share (the gearbox, the operating point and
its sampling, the mesh model and fault); :class:`TorqueConfig` adds the torque task's
reward, actuator, observation and contact law; :class:`DesignConfig` the design task's
design space and objective. An argument of the other task is refused by name.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from typing import Any, ClassVar, TypeVar

from gear_env.envs.actuator import Actuator
from gear_env.envs.plant import SCALES
from gear_env.envs.sensors import Sensors
from gear_env.model.params import GearboxParams
from gear_env.stiffness.registry import ToothFault, fault_from_dict, is_geometric, mesh_names
from gear_env.stiffness.transmission_error import TransmissionError
from gear_env.stiffness.transmission_error import transmission_error as as_transmission_error
from gear_env.support.validation import InputError, integer, mapping, positive_number, real_number

__all__ = [
    "CONTEXTS",
    "DEFAULT_COST_FRACTION",
    "DEFAULT_MAX_TORQUE",
    "DESIGN_FREQUENCIES",
    "DESIGN_LOADS",
    "FAULT_KIND",
    "UNCERTAINTIES",
    "DesignConfig",
    "TaskConfig",
    "TorqueConfig",
    "UnknownArgumentError",
]

#: The contexts of an episode: the operating point and the model-uncertainty scales
#: (:class:`gear_env.envs.plant.OperatingPoint`), in the observation's order.
CONTEXTS = ("mesh_frequency", "load_torque", "contact_ratio", *SCALES, "fault_size")
#: The context that names the episode's fault among the environment's (a string, hidden).
FAULT_KIND = "fault_kind"
#: ``model_uncertainty`` keys and the context each spreads.
UNCERTAINTIES = {
    "mesh_stiffness": "mesh_stiffness_scale",
    "damping": "damping_scale",
    "bearing_stiffness": "bearing_stiffness_scale",
}
#: Default fraction of the static mesh force below which a step costs 1 (``info["cost"]``).
DEFAULT_COST_FRACTION = 0.25
#: Motor torque of action 1, N m (the torque task's default ``max_torque``).
DEFAULT_MAX_TORQUE = 25.0
#: Mesh-frequency (Hz) and load (N m) ranges the design task samples by default.
DESIGN_FREQUENCIES = (200.0, 2000.0)
DESIGN_LOADS = (15.0, 45.0)

C = TypeVar("C", bound="TaskConfig")


class UnknownArgumentError(InputError, TypeError):
    """An argument the task does not take: an :class:`InputError` (a user's mistake) and
    a ``TypeError``, as Python's own unknown keyword is."""


def _range(name: str, value: Any, lower: float) -> tuple[float, float] | None:
    """A (low, high) sampling range with ``lower <= low <= high``, finite, or None."""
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
    """The faults of a ``fault`` argument: none, one (a fault or a dict), or several of
    distinct kinds (a list or tuple), one of which each episode has."""
    if value is None:
        return ()
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    if not items and not isinstance(value, tuple):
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


def _uncertainty(spreads: Any) -> dict[str, float] | None:
    """``model_uncertainty`` checked: known keys, relative spreads in [0, 1)."""
    if spreads is None:
        return None
    spreads = mapping("model_uncertainty", spreads)
    unknown = set(spreads) - set(UNCERTAINTIES)
    if unknown:
        raise InputError(
            f"unknown model_uncertainty key(s): {', '.join(sorted(unknown))}; known: "
            + ", ".join(UNCERTAINTIES)
        )
    out = {}
    for key, spread in spreads.items():
        value = real_number(f"model_uncertainty {key}", spread, low=0.0)
        if not value < 1.0:
            raise InputError(
                f"model_uncertainty {key} is a relative spread below 1 (a scale must "
                f"stay positive), got {spread!r}"
            )
        out[key] = value
    return out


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


def _set(config: Any, name: str, value: Any) -> None:
    object.__setattr__(config, name, value)


@dataclasses.dataclass(frozen=True, kw_only=True)
class TaskConfig:
    """What both tasks share: the gearbox, the operating point and its sampling, the mesh.

    Attributes
    ----------
    params : GearboxParams or None
        The gearbox (default None: Table 1 of the paper, balanced); its torques and mesh
        frequency are replaced by each episode's operating point.
    mesh_frequency : float
        Nominal mesh frequency, Hz (570).
    load_torque : float or None
        Nominal load torque M2, N m (None: Table 1's balanced load, 30.06).
    contact_ratio : float
        Nominal contact ratio (1.6456).
    mesh_frequency_range, load_torque_range : (float, float) or None
        (low, high) each episode's value is drawn from, uniformly; None: the nominal value.
    fault_size_range : (float, float) or None
        (low, high) of the fault's size (m) drawn per episode; needs a ``fault``.
    model_uncertainty : dict or None
        ``{"mesh_stiffness": s, "damping": s, "bearing_stiffness": s}``: the scale of each
        is drawn in 1 -+ s per episode (hidden unless observed), 0 <= s < 1.
    control_periods_per_mesh : int
        Control periods (steps, maps) per mesh period, >= 2 (32).
    load_damping : float
        Speed dependence c_L of the load, N m s/rad (5): the load torque is M2 + c_L
        (omega_b - Omega_b), so the train's speed stays bounded under any action.
    mesh : str
        Mesh-stiffness model, a name of :func:`gear_env.stiffness.registry.mesh_names`
        (``"rectangular"``, the paper's two-level stiffness; ``"potential_energy"``, the
        stiffness of the geometry whose equal addenda give the contact ratio).
    fault : ToothFault, dict, list or None
        A ``RootCrack`` or ``Spall`` of pinion tooth 0, a dict such as ``{"kind": "crack",
        "depth": 0.002}``, or several faults of distinct kinds, one drawn per episode (the
        hidden context ``fault_kind``); needs a mesh of ``mesh_names(fault=True)``. Kept as
        a tuple of faults (empty: none).
    """

    #: The task a config is for (``TorqueTask.action_mode``); set by each subclass.
    action_mode: ClassVar[str] = ""

    params: GearboxParams | None = None
    mesh_frequency: float = 570.0
    load_torque: float | None = None
    contact_ratio: float = 1.6456
    mesh_frequency_range: tuple[float, float] | None = None
    load_torque_range: tuple[float, float] | None = None
    fault_size_range: tuple[float, float] | None = None
    model_uncertainty: Mapping[str, float] | None = None
    control_periods_per_mesh: int = 32
    load_damping: float = 5.0
    mesh: str = "rectangular"
    fault: Any = None

    def __post_init__(self) -> None:
        if self.params is not None and not isinstance(self.params, GearboxParams):
            raise InputError(f"params must be a GearboxParams, got {type(self.params).__name__}")
        damping = self.load_damping
        if isinstance(damping, bool) or not isinstance(damping, numbers.Real):
            raise InputError(f"load_damping must be a number, got {damping!r}")
        if not (math.isfinite(damping) and damping >= 0):
            raise InputError(f"load_damping must be finite and >= 0, got {damping!r}")
        integer("control_periods_per_mesh", self.control_periods_per_mesh, low=2)
        _set(self, "mesh_frequency", positive_number("mesh_frequency", self.mesh_frequency))
        if self.load_torque is not None:
            _set(self, "load_torque", positive_number("load_torque", self.load_torque))
        _set(self, "contact_ratio", real_number("contact_ratio", self.contact_ratio))
        for name in ("mesh_frequency_range", "load_torque_range", "fault_size_range"):
            _set(self, name, _range(name, getattr(self, name), 1e-9))
        _set(self, "model_uncertainty", _uncertainty(self.model_uncertainty))
        if self.mesh not in mesh_names():
            raise InputError(f"mesh must be one of {', '.join(mesh_names())}, got {self.mesh!r}")
        _set(self, "fault", _faults(self.fault))
        if self.fault and self.mesh not in mesh_names(fault=True):
            raise InputError(
                f"a tooth fault needs mesh={' or '.join(map(repr, mesh_names(fault=True)))}"
            )
        if not self.fault and self.fault_size_range is not None:
            raise InputError("fault_size_range needs a fault (its kind: crack or spall)")

    # ------------------------------------------------------------------ building
    @classmethod
    def build(cls: type[C], config: Any = None, overrides: Mapping[str, Any] | None = None) -> C:
        """The config of this task from a config (default all defaults) and overrides.

        Raises
        ------
        InputError
            ``config`` is not this task's config, or an override is not one of its
            fields (the message says when it is the other task's).
        """
        overrides = dict(overrides or {})
        if config is None:
            config = cls()
        elif not isinstance(config, cls):
            raise InputError(
                f"config must be a {cls.__name__} (the {cls.action_mode} task's), got "
                f"{type(config).__name__}"
            )
        names = cls.names()
        unknown = [key for key in overrides if key not in names]
        if unknown:
            raise UnknownArgumentError(cls._unknown_message(unknown))
        return dataclasses.replace(config, **overrides) if overrides else config

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The arguments of this task, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def _unknown_message(cls, unknown: list[str]) -> str:
        # Python's own wording for an unknown keyword, which tools that probe a
        # constructor's keywords (TorchRL's GymEnv) recognise.
        other = {c.action_mode: c for c in (TorqueConfig, DesignConfig) if c is not cls}
        parts = []
        for key in unknown:
            owner = [mode for mode, c in other.items() if key in c.names()]
            text = f"{cls.__name__} got an unexpected keyword argument {key!r}"
            if key == "action_mode":
                text += (
                    " (each task is its own class and id: the torque task is TorqueTask, "
                    "SpurGear-v0; the design task DesignTask, SpurGearContactRatio-v0)"
                )
            elif owner:
                mode = owner[0]
                text += f": {key} applies to action_mode={mode!r} only ({other[mode].__name__})"
            parts.append(text)
        return "; ".join(parts) + "; the arguments: " + ", ".join(cls.names())

    def overrides(self) -> dict[str, Any]:
        """The fields that differ from the defaults, as given (for messages and records)."""
        default = type(self)()
        return {
            name: getattr(self, name)
            for name in self.names()
            if getattr(self, name) != getattr(default, name)
        }

    # ------------------------------------------------------------------ derived
    def context_ranges(self) -> dict[str, tuple[float, float] | None]:
        """The sampling range of each context of :data:`CONTEXTS` (None: fixed)."""
        ranges: dict[str, tuple[float, float] | None] = {
            "mesh_frequency": self.mesh_frequency_range,
            "load_torque": self.load_torque_range,
            "contact_ratio": None,
        }
        ranges.update({name: None for name in SCALES})
        for key, spread in (self.model_uncertainty or {}).items():
            if spread > 0.0:
                ranges[UNCERTAINTIES[key]] = (1.0 - spread, 1.0 + spread)
        ranges["fault_size"] = self.fault_size_range
        return ranges


@dataclasses.dataclass(frozen=True, kw_only=True)
class TorqueConfig(TaskConfig):
    """The torque task's arguments (``SpurGear-v0`` and the ids built on it).

    Attributes
    ----------
    contact_ratio_range : (float, float) or None
        (low, high) of the contact ratio drawn per episode (>= 1); None: the nominal one.
    max_torque : float
        Motor torque of action 1, N m (25, about 2.1 M1: the periodic optimum peaks near
        21 N m at the nominal point, so the bound is inactive there).
    vibration_weight, action_weight : float
        Weights of (y1_dev / y1_rms_ref)^2 and a^2 in the reward (1, 0.01), >= 0.
    separation_penalty : float
        Cost of the step that ends an episode by tooth separation (1000), >= 0.
    phase_encoding : {"trig", "one_hot"}
        The phase entries: sin and cos of the mesh phase, or a one-hot of the control
        phase (``control_periods_per_mesh`` entries).
    actuator : Actuator, dict or None
        The motor drive (``{"cutoff": Hz, "delay": periods, "rate_limit": N m/s}``); None:
        ideal, the torque follows the action at once. Kept as an :class:`Actuator`.
    observation : {"state", "sensors"}
        The scaled state, or two shaft encoders and a bearing accelerometer.
    sensors : Sensors, dict or None
        The sensors' errors and delay (needs ``observation="sensors"``). Kept as a
        :class:`Sensors`.
    observed_contexts : tuple of str
        Contexts (names of :data:`CONTEXTS`) shown at the end of the observation, in
        [-1, 1] over their ranges.
    cost_fraction : float
        ``info["cost"]`` is 1 when the mesh force falls below this fraction of the static
        force (0.25), in [0, 1].
    backlash : float
        Total backlash, m (0: the teeth never separate; a separation ends the episode).
    impact_penalty : float
        Cost of each impact with backlash (1), >= 0.
    transmission_error : TransmissionError, array, dict or None
        The static transmission error of the mesh (samples in m over a mesh period, or
        ``{"kind": "tip_relief", "amplitude": m, "length": m}`` built at each episode's
        contact ratio).
    """

    action_mode: ClassVar[str] = "torque"

    contact_ratio_range: tuple[float, float] | None = None
    max_torque: float = DEFAULT_MAX_TORQUE
    vibration_weight: float = 1.0
    action_weight: float = 0.01
    separation_penalty: float = 1000.0
    phase_encoding: str = "trig"
    actuator: Any = None
    observation: str = "state"
    sensors: Any = None
    observed_contexts: tuple[str, ...] = ()
    cost_fraction: float = DEFAULT_COST_FRACTION
    backlash: float = 0.0
    impact_penalty: float = 1.0
    transmission_error: Any = None

    def __post_init__(self) -> None:
        super().__post_init__()
        _set(
            self,
            "contact_ratio_range",
            _range("contact_ratio_range", self.contact_ratio_range, 1.0),
        )
        _set(self, "max_torque", positive_number("max_torque", self.max_torque))
        for name in ("vibration_weight", "action_weight", "separation_penalty"):
            _set(self, name, real_number(name, getattr(self, name), low=0.0))
        if self.phase_encoding not in ("trig", "one_hot"):
            raise InputError(
                f"phase_encoding must be 'trig' or 'one_hot', got {self.phase_encoding!r}"
            )
        _set(self, "actuator", Actuator.from_value(self.actuator))
        if self.observation not in ("state", "sensors"):
            raise InputError(f"observation must be 'state' or 'sensors', got {self.observation!r}")
        if self.sensors is not None and self.observation != "sensors":
            raise InputError("sensors needs observation='sensors'")
        _set(self, "sensors", None if self.sensors is None else Sensors.from_value(self.sensors))
        _set(self, "observed_contexts", _observed(self.observed_contexts))
        if not self.fault and "fault_size" in self.observed_contexts:
            raise InputError("observed_contexts: fault_size needs a fault")
        _set(
            self,
            "cost_fraction",
            real_number("cost_fraction", self.cost_fraction, low=0.0, high=1.0),
        )
        _set(self, "backlash", real_number("backlash", self.backlash, low=0.0))
        _set(self, "impact_penalty", real_number("impact_penalty", self.impact_penalty, low=0.0))
        _set(self, "transmission_error", _te_spec(self.transmission_error))
        if self.backlash > 0.0 or self.transmission_error is not None:
            why = None
            if not self.actuator.ideal:
                why = "the ideal actuator (actuator=None)"
            elif self.observation != "state":
                why = "observation='state'"
            if why is not None:
                raise InputError(
                    f"backlash > 0 or a transmission_error needs {why} in this version"
                )

    def context_ranges(self) -> dict[str, tuple[float, float] | None]:
        ranges = super().context_ranges()
        ranges["contact_ratio"] = self.contact_ratio_range
        return ranges


def _observed(names: Any) -> tuple[str, ...]:
    """``observed_contexts`` checked: a list of distinct names of :data:`CONTEXTS`."""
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


@dataclasses.dataclass(frozen=True, kw_only=True)
class DesignConfig(TaskConfig):
    """The design task's arguments (``SpurGearContactRatio-v0`` and the design ids).

    Attributes
    ----------
    mesh_frequency_range, load_torque_range : (float, float)
        As the shared ones, with the design task's defaults 200-2000 Hz and 15-45 N m
        (None also means these: each step draws a new point).
    contact_ratios : tuple of float or None
        The designs of the grid space, at least 2 values >= 1 (None: the paper's nine,
        those the geometry reaches with a geometric mesh).
    design_space : {"grid", "continuous"}
        A ``Discrete`` choice among ``contact_ratios``, or a ``Box`` over ``design_bounds``.
    design_bounds : (float, float) or None
        The continuous space's contact ratios (None: 1.2 to 2.05, cut below the
        geometry's tip interference with a geometric mesh); needs ``"continuous"``.
    loss_weight : float
        Weight of the mesh's sliding losses in the reward (0), >= 0; > 0 needs a
        geometric mesh (the losses come from the teeth).
    """

    action_mode: ClassVar[str] = "contact_ratio"

    mesh_frequency_range: tuple[float, float] | None = DESIGN_FREQUENCIES
    load_torque_range: tuple[float, float] | None = DESIGN_LOADS
    contact_ratios: tuple[float, ...] | None = None
    design_space: str = "grid"
    design_bounds: tuple[float, float] | None = None
    loss_weight: float = 0.0

    def __post_init__(self) -> None:
        if self.mesh_frequency_range is None:
            _set(self, "mesh_frequency_range", DESIGN_FREQUENCIES)
        if self.load_torque_range is None:
            _set(self, "load_torque_range", DESIGN_LOADS)
        super().__post_init__()
        if self.design_space not in ("grid", "continuous"):
            raise InputError(
                f"design_space must be 'grid' or 'continuous', got {self.design_space!r}"
            )
        if self.design_space == "grid" and self.design_bounds is not None:
            raise InputError("design_bounds needs design_space='continuous'")
        if self.design_space == "continuous" and self.contact_ratios is not None:
            raise InputError("contact_ratios is the grid design space's; use design_bounds")
        if self.contact_ratios is not None:
            _set(self, "contact_ratios", _grid(self.contact_ratios))
        _set(self, "loss_weight", real_number("loss_weight", self.loss_weight, low=0.0))
        if self.loss_weight > 0.0 and not is_geometric(self.mesh):
            raise InputError(
                "loss_weight needs a geometric mesh (the losses come from the teeth): "
                f"mesh={' or '.join(map(repr, mesh_names(fault=True)))}"
            )


def _grid(values: Any) -> tuple[float, ...]:
    """A design grid: at least 2 finite values >= 1."""
    try:
        grid = tuple(float(c) for c in values)
    except (TypeError, ValueError):
        grid = ()
    if len(grid) < 2 or not all(math.isfinite(c) and c >= 1.0 for c in grid):
        raise InputError(f"contact_ratios must hold at least 2 values >= 1, got {values!r}")
    return grid

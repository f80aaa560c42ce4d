"""Design-space sweeps: which points, and what one point computes.

A sweep is a :class:`SweepSpec`: named axes over the model's parameters and contexts, a
design (a full ``grid`` of the axes' values, or ``random`` points drawn uniformly in
their ranges), and a mode (``steady``: the exact periodic orbit; ``transient``: the
paper's protocol from the static state). Its points are numbered 0 .. n-1 and never
materialised: point i of a grid is the multi-index ``unravel_index(i, shape)``, point i
of a random design is drawn from its own stream ``default_rng((seed, i))``. Points are
evaluated in batches (:func:`evaluate_batch`): a batch is the spec and a range of point
numbers, so a task sent to a worker is a few hundred bytes whatever the sweep's size,
and a point's result depends neither on the batch size nor on where it ran.

Axes (:data:`AXES` and every float field of
:class:`~gear_env.model.params.GearboxParams`):

``contact_ratio``
    eps of the stiffness model; with a geometric mesh (``potential_energy``,
    ``potential_energy_radial``) the equal addenda that
    give it (:func:`gear_env.model.geometry.equal_addenda`).
``mesh_frequency``
    Hz.
``load_torque``
    Load torque M2, N m, with the motor torque that balances it
    (:meth:`GearboxParams.at_load`).
``fault_kind``
    ``none`` or a name of :data:`gear_env.stiffness.registry.FAULTS` (``crack``,
    ``spall``) on pinion tooth 0; needs a geometric mesh.
``fault_size``
    The fault's size, m (crack depth, spall length; :attr:`ToothFault.size_field`).
``mesh``
    A name of :func:`gear_env.stiffness.registry.mesh_names` (``rectangular``,
    ``fourier``, ``potential_energy``, ``potential_energy_radial``).
``backlash``
    Total backlash along the line of action, m (:mod:`gear_env.dynamics.contact`).
``tip_relief``
    Amplitude of a linear tip relief on both gears, m, over ``tip_relief_length`` base
    pitches (the spec's, default 0.8): the static transmission error of
    :class:`~gear_env.stiffness.transmission_error.TipRelief` at the point's contact
    ratio.
any GearboxParams float field
    ``face_width``, ``mesh_damping_factor``, ``pinion_addendum_coefficient``, ... (SI,
    as the field's docstring says), replaced as given.

A point that the model refuses (an unreachable contact ratio, an undercut tooth) is
kept: its metrics are NaN and its ``error`` column says why. Any other exception ends
the sweep.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gear_env.dynamics.simulation import simulate
from gear_env.model.geometry import equal_addenda
from gear_env.model.params import GearboxParams
from gear_env.stiffness.registry import FAULTS, fault_from_dict, is_geometric, mesh_names
from gear_env.stiffness.transmission_error import TipRelief
from gear_env.study.paper_runs import PRESETS, preset
from gear_env.support.validation import InputError, mapping, positive_number, real_number

__all__ = [
    "AXES",
    "CATEGORICAL",
    "DESIGNS",
    "METRICS",
    "MODES",
    "Axis",
    "Batch",
    "SweepSpec",
    "axis_names",
    "evaluate_batch",
    "parse_axis",
]

#: Axes that are not GearboxParams fields (see the module docstring).
AXES = (
    "contact_ratio",
    "mesh_frequency",
    "load_torque",
    "fault_kind",
    "fault_size",
    "mesh",
    "backlash",
    "tip_relief",
)
#: Axes whose values are names, not numbers.
CATEGORICAL = ("fault_kind", "mesh")
DESIGNS = ("grid", "random")
MODES = ("steady", "transient")
#: Columns of every point's result (:meth:`Simulation.metrics` with 5 harmonics).
METRICS = (
    "contact_ratio",
    "mesh_frequency",
    "settle_time",
    *(f"{s}_{m}" for s in ("y1", "y2", "dte", "mesh_force") for m in ("mean", "rms", "ptp")),
    "static_mesh_force",
    "dynamic_factor",
    *(f"y1_h{i}" for i in range(1, 6)),
    "impacts_per_mesh",
    "gap_fraction",
    "back_fraction",
)
#: Contact metrics of a run without backlash (the linear mesh never leaves contact).
NO_CONTACT = {"impacts_per_mesh": 0.0, "gap_fraction": 0.0, "back_fraction": 0.0}
#: Mesh periods a steady point with backlash or a relief settles, then is measured.
NONLINEAR_SETTLE, NONLINEAR_MEASURE = 150, 50
#: Largest number of points a sweep may have (the point number is an int64).
MAX_POINTS = 2**53
#: Largest number of values of one axis.
MAX_AXIS_VALUES = 10_000_000
#: Fixed fault settings a sweep may set (``fault.*`` in the spec), SI.
FAULT_DEFAULTS = {"crack": {"angle_deg": 45.0}, "spall": {"width": 0.004}}
#: Points per batch when the spec does not say: about 1 s of work on one core.
DEFAULT_BATCH = {"steady": 256, "transient": 16}


def _param_fields() -> tuple[str, ...]:
    return tuple(
        f.name
        for f in dataclasses.fields(GearboxParams)
        if f.type in ("float", float)
        and f.name not in ("load_torque", "motor_torque", "mesh_frequency")
    )


def axis_names() -> tuple[str, ...]:
    """Every name an axis may have: :data:`AXES`, then the GearboxParams float fields."""
    return AXES + _param_fields()


@dataclass(frozen=True)
class Axis:
    """One swept quantity.

    Either ``values`` (a grid uses them as they are; a random design picks among them
    with equal chances) or ``low``, ``high`` and, for a grid, ``num`` (``num`` evenly
    spaced values including both ends; a random design draws uniformly in [low, high]).
    """

    name: str
    values: tuple[Any, ...] = ()
    low: float | None = None
    high: float | None = None
    num: int | None = None
    _values: tuple[Any, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.name not in axis_names():
            raise InputError(
                f"unknown sweep axis {self.name!r}; axes are {', '.join(axis_names())}"
            )
        ranged = self.low is not None or self.high is not None
        if bool(self.values) == ranged:
            raise InputError(f"axis {self.name}: give either values or low and high")
        if self.name in CATEGORICAL:
            if ranged:
                raise InputError(f"axis {self.name} takes names, not a range")
            allowed = ("none", *FAULTS) if self.name == "fault_kind" else mesh_names()
            for v in self.values:
                if v not in allowed:
                    raise InputError(f"axis {self.name}: {v!r} is not one of {', '.join(allowed)}")
        elif self.values:
            object.__setattr__(self, "values", tuple(_finite(self.name, v) for v in self.values))
        else:
            if self.low is None or self.high is None:
                raise InputError(f"axis {self.name}: a range needs both low and high")
            low, high = _finite(self.name, self.low), _finite(self.name, self.high)
            if not low <= high:
                raise InputError(f"axis {self.name}: low {low} is above high {high}")
            object.__setattr__(self, "low", low)
            object.__setattr__(self, "high", high)
            if self.num is not None:
                if isinstance(self.num, bool) or not isinstance(self.num, int) or self.num < 1:
                    raise InputError(f"axis {self.name}: num must be an integer >= 1")
                if self.num > MAX_AXIS_VALUES:
                    raise InputError(
                        f"axis {self.name}: num {self.num} is above {MAX_AXIS_VALUES} values"
                    )
                if self.num == 1 and low != high:
                    raise InputError(f"axis {self.name}: num 1 needs low == high")
        if len(set(self.values)) != len(self.values):
            raise InputError(f"axis {self.name}: values repeat")
        if self.values:
            grid: tuple[Any, ...] = self.values
        elif self.num is not None:
            grid = tuple(float(x) for x in np.linspace(self.low, self.high, self.num))
        else:
            grid = ()
        object.__setattr__(self, "_values", grid)

    def __reduce__(self) -> tuple[Any, ...]:
        # Pickled without the cached grid (a task sent to a worker stays small whatever
        # the axis's length); the grid is rebuilt on arrival.
        return (Axis, (self.name, self.values, self.low, self.high, self.num))

    def grid(self) -> tuple[Any, ...]:
        """The axis's values in a grid design."""
        if not self._values:
            raise InputError(f"axis {self.name}: a grid needs num (LOW:HIGH:NUM)")
        return self._values

    def draw(self, rng: np.random.Generator) -> Any:
        """One value of a random design."""
        if self.values:
            return self.values[int(rng.integers(len(self.values)))]
        return float(rng.uniform(self.low, self.high))

    def to_dict(self) -> Any:
        """The spec file's form: a list of values, or ``{low, high[, num]}``."""
        if self.values:
            return list(self.values)
        out: dict[str, Any] = {"low": self.low, "high": self.high}
        if self.num is not None:
            out["num"] = self.num
        return out


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"axis {name}: {value!r} is not a number")
    if not math.isfinite(value):
        raise InputError(f"axis {name}: {value!r} is not finite")
    return float(value)


def parse_axis(text: str) -> Axis:
    """An axis from the command line: ``NAME=LOW:HIGH:NUM``, ``NAME=LOW:HIGH``, ``NAME=A,B``."""
    name, sep, rhs = text.partition("=")
    name = name.strip()
    if not sep or not rhs.strip():
        raise InputError(f"an axis is NAME=LOW:HIGH[:NUM] or NAME=A,B,..., got {text!r}")
    if ":" in rhs:
        parts = rhs.split(":")
        if len(parts) not in (2, 3):
            raise InputError(f"axis {name}: a range is LOW:HIGH or LOW:HIGH:NUM, got {rhs!r}")
        try:
            low, high = float(parts[0]), float(parts[1])
            num = int(parts[2]) if len(parts) == 3 else None
        except ValueError:
            raise InputError(f"axis {name}: not numbers in {rhs!r}") from None
        return Axis(name, low=low, high=high, num=num)
    items = [v.strip() for v in rhs.split(",")]
    if name in CATEGORICAL:
        return Axis(name, values=tuple(items))
    try:
        numbers = tuple(float(v) for v in items)
    except ValueError:
        raise InputError(f"axis {name}: not numbers in {rhs!r}") from None
    return Axis(name, values=numbers)


@dataclass(frozen=True)
class SweepSpec:
    """A whole sweep: axes, design, mode and the fixed settings of every point.

    Parameters
    ----------
    axes : sequence of Axis
        At least one; names unique.
    design : {"grid", "random"}
    points : int, optional
        Number of points of a random design (>= 1); a grid has the product of its axes'
        lengths and takes no ``points``.
    seed : int
        Seed of a random design, >= 0.
    mode : {"steady", "transient"}
        ``steady``: the periodic orbit over two periods of k (one revolution of the
        pinion with a fault); ``transient``: ``duration`` s from the static state, the
        last half measured (the paper's protocol).
    duration : float
        Transient runs, s.
    preset : {"paper", "balanced"}
    mesh : str
        Stiffness model when ``mesh`` is not an axis.
    samples_per_mesh : int
        Samples per mesh period of each run.
    fault : mapping
        Fixed settings of the faults (:data:`FAULT_DEFAULTS`: the crack's angle in deg,
        the spall's width in m), by kind.
    batch_size : int, optional
        Points per task; default :data:`DEFAULT_BATCH` of the mode.
    """

    axes: tuple[Axis, ...]
    design: str = "grid"
    points: int | None = None
    seed: int = 0
    mode: str = "steady"
    duration: float = 1.0
    preset: str = "balanced"
    mesh: str = "rectangular"
    samples_per_mesh: int = 64
    fault: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    batch_size: int | None = None
    tip_relief_length: float = 0.8

    def __post_init__(self) -> None:
        axes = tuple(self.axes)
        object.__setattr__(self, "axes", axes)
        if not axes or not all(isinstance(a, Axis) for a in axes):
            raise InputError("a sweep needs at least one axis")
        names = [a.name for a in axes]
        if len(set(names)) != len(names):
            raise InputError(f"sweep axes repeat: {names}")
        _choice("design", self.design, DESIGNS)
        _choice("mode", self.mode, MODES)
        _choice("preset", self.preset, PRESETS)
        _choice("mesh", self.mesh, mesh_names())
        if self.design == "grid":
            if self.points is not None:
                raise InputError("a grid's size is its axes' product: do not give points")
            for a in axes:
                a.grid()
        elif not _whole(self.points, 1):
            raise InputError(f"a random design needs points >= 1, got {self.points!r}")
        if not _whole(self.seed, 0):
            raise InputError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not _whole(self.samples_per_mesh, 2):
            raise InputError(
                f"samples_per_mesh must be an integer >= 2, got {self.samples_per_mesh!r}"
            )
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration)):
            raise InputError(f"duration must be a number, got {self.duration!r}")
        if not self.duration > 0:
            raise InputError(f"duration must be positive, got {self.duration!r}")
        length = self.tip_relief_length
        if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
            raise InputError(f"tip_relief_length must be a positive number, got {length!r}")
        if self.batch_size is not None and not _whole(self.batch_size, 1):
            raise InputError(f"batch_size must be an integer >= 1, got {self.batch_size!r}")
        fault = {}
        for kind, settings in mapping("fault", self.fault).items():
            settings = mapping(f"fault.{kind}", settings)
            if kind not in FAULT_DEFAULTS:
                raise InputError(
                    f"fault settings are for {', '.join(FAULT_DEFAULTS)}, got {kind!r}"
                )
            extra = set(settings) - set(FAULT_DEFAULTS[kind])
            if extra:
                raise InputError(
                    f"fault.{kind} takes {', '.join(FAULT_DEFAULTS[kind])}, got {sorted(extra)}"
                )
            fault[kind] = {k: _finite(f"fault.{kind}.{k}", v) for k, v in settings.items()}
        object.__setattr__(self, "fault", fault)
        if ("fault_kind" in names) != ("fault_size" in names):
            raise InputError("fault_kind and fault_size are swept together (give both axes)")
        if "fault_kind" in names and "mesh" not in names and not is_geometric(self.mesh):
            raise InputError(f"tooth faults need mesh = {' or '.join(mesh_names(fault=True))}")
        if self.size > MAX_POINTS:
            raise InputError(f"the sweep has {self.size:.3g} points, more than {MAX_POINTS:.3g}")

    # ------------------------------------------------------------- the points
    @property
    def names(self) -> tuple[str, ...]:
        """Axis names, in order (the first columns of the results after ``point``)."""
        return tuple(a.name for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        """A grid's lengths per axis."""
        return tuple(len(a.grid()) for a in self.axes)

    @property
    def size(self) -> int:
        """Number of points."""
        if self.design == "random":
            return int(self.points)  # type: ignore[arg-type]
        return math.prod(self.shape)

    @property
    def batch(self) -> int:
        """Points per task."""
        return self.batch_size or DEFAULT_BATCH[self.mode]

    @property
    def n_batches(self) -> int:
        """Tasks of the sweep."""
        return -(-self.size // self.batch)

    def batch_range(self, index: int) -> range:
        """Point numbers of batch ``index``."""
        return range(index * self.batch, min((index + 1) * self.batch, self.size))

    def point(self, i: int) -> dict[str, Any]:
        """The axes' values at point ``i`` (0 <= i < :attr:`size`)."""
        if not 0 <= i < self.size:
            raise IndexError(f"point {i} is outside 0..{self.size - 1}")
        if self.design == "grid":
            idx = np.unravel_index(i, self.shape)
            return {a.name: a.grid()[int(j)] for a, j in zip(self.axes, idx, strict=True)}
        rng = np.random.default_rng((self.seed, i))
        return {a.name: a.draw(rng) for a in self.axes}

    # ------------------------------------------------------------ (de)serialise
    def to_dict(self) -> dict[str, Any]:
        """The spec as TOML-ready data (the manifest of a sweep directory)."""
        out: dict[str, Any] = {
            "design": self.design,
            "mode": self.mode,
            "preset": self.preset,
            "mesh": self.mesh,
            "samples_per_mesh": self.samples_per_mesh,
            "batch_size": self.batch,
        }
        if self.design == "random":
            out["points"] = self.points
            out["seed"] = self.seed
        if self.mode == "transient":
            out["duration"] = float(self.duration)
        if self.fault:
            out["fault"] = {k: dict(v) for k, v in self.fault.items()}
        if "tip_relief" in self.names:
            out["tip_relief_length"] = float(self.tip_relief_length)
        # An array of tables: TOML writers put plain values before sub-tables, which
        # would reorder a mapping's axes (and so the grid's point numbers).
        out["axes"] = [_axis_table(a) for a in self.axes]
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "the sweep spec") -> SweepSpec:
        """A spec from data (a TOML file's tables; never evaluated as code)."""
        if not isinstance(data, Mapping):
            raise InputError(f"{where}: expected a table, got {type(data).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        extra = set(data) - known
        if extra:
            raise InputError(f"{where}: unknown keys {sorted(extra)}; known: {sorted(known)}")
        raw_axes = data.get("axes")
        if isinstance(raw_axes, list) and all(isinstance(a, Mapping) for a in raw_axes):
            raw_axes = _axes_from_tables(raw_axes, where)
        if not isinstance(raw_axes, Mapping) or not raw_axes:
            raise InputError(
                f"{where}: needs an [axes] table (or [[axes]] entries) with at least one axis"
            )
        axes = []
        for name, value in raw_axes.items():
            if isinstance(value, list):
                axes.append(Axis(name, values=tuple(value)))
            elif isinstance(value, Mapping):
                bad = set(value) - {"low", "high", "num"}
                if bad:
                    raise InputError(
                        f"{where}: axis {name} takes low, high, num; got {sorted(bad)}"
                    )
                axes.append(
                    Axis(name, low=value.get("low"), high=value.get("high"), num=value.get("num"))
                )
            else:
                raise InputError(f"{where}: axis {name} must be a list or {{low, high, num}}")
        kwargs = {k: v for k, v in data.items() if k != "axes"}
        try:
            return cls(axes=tuple(axes), **kwargs)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None


def _axis_table(axis: Axis) -> dict[str, Any]:
    body = axis.to_dict()
    return {"name": axis.name, **({"values": body} if isinstance(body, list) else body)}


def _axes_from_tables(tables: Sequence[Mapping[str, Any]], where: str) -> dict[str, Any]:
    """``[[axes]]`` entries (name and values, or name, low, high, num) as a mapping."""
    out: dict[str, Any] = {}
    for table in tables:
        name = table.get("name")
        if not isinstance(name, str):
            raise InputError(f"{where}: every [[axes]] entry needs a name")
        if name in out:
            raise InputError(f"{where}: axis {name} is given twice")
        rest = {k: v for k, v in table.items() if k != "name"}
        out[name] = rest["values"] if set(rest) == {"values"} else rest
    return out


def _choice(name: str, value: Any, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise InputError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")


def _whole(value: Any, low: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= low


@dataclass(frozen=True)
class Batch:
    """One task: a spec and the index of its batch of points."""

    spec: SweepSpec
    index: int


def evaluate_point(spec: SweepSpec, values: Mapping[str, Any]) -> dict[str, float]:
    """Metrics of one point (:data:`METRICS`); raises InputError/ValueError if refused."""
    base = preset(spec.preset)
    mesh = values.get("mesh", spec.mesh)
    fields = {k: float(v) for k, v in values.items() if k in _param_fields()}
    if fields:
        base = base.replace(**fields)
    if "load_torque" in values:
        base = base.at_load(values["load_torque"])
    eps = values.get("contact_ratio")
    kind = values.get("fault_kind", "none")
    fault = None
    if kind != "none":
        if not is_geometric(mesh):
            raise InputError(
                f"a {kind} needs mesh = {' or '.join(mesh_names(fault=True))}, not {mesh}"
            )
        settings = {**FAULT_DEFAULTS[kind], **spec.fault.get(kind, {})}
        size_field = FAULTS[kind].size_field
        fault = fault_from_dict(
            {"kind": kind, size_field: float(values["fault_size"]), **settings}
        )
    if is_geometric(mesh) and eps is not None:
        base = equal_addenda(base, float(eps))
        eps = None
    f = positive_number("mesh_frequency", values.get("mesh_frequency", base.mesh_frequency))
    periods = base.pinion_teeth if fault is not None else 1
    backlash = real_number("backlash", values.get("backlash", 0.0), low=0.0)
    relief = real_number("tip_relief", values.get("tip_relief", 0.0), low=0.0)
    te = None
    if relief > 0.0:
        pb = math.pi * base.module * math.cos(math.radians(base.pressure_angle_deg))
        te = TipRelief.for_params(base, relief, spec.tip_relief_length * pb, eps)
    nonlinear = backlash > 0.0 or te is not None
    settle = None
    if spec.mode == "steady" and nonlinear:
        # The drive-side orbit may separate: settle, then measure whole periods.
        n_settle = NONLINEAR_SETTLE * periods
        duration = (n_settle + NONLINEAR_MEASURE * periods) / f
        start, settle = "periodic", n_settle / f
    elif spec.mode == "steady":
        duration, start = 2.0 * periods / f, "periodic"
    else:
        duration, start = spec.duration, "static"
    sim = simulate(
        base,
        contact_ratio=eps,
        mesh_frequency=f,
        duration=duration,
        samples_per_mesh=spec.samples_per_mesh,
        mesh=mesh,
        fault=fault,
        initial_state=start,
        settle_time=settle,
        backlash=backlash,
        transmission_error=te,
    )
    m = sim.metrics()
    m.update(sim.contact_summary() if sim.contact is not None else NO_CONTACT)
    out = {k: m[k] for k in METRICS}
    bad = [k for k, v in out.items() if not math.isfinite(v)]
    if bad:
        raise InputError(f"the model gives non-finite {', '.join(bad)} at this point")
    return out


def evaluate_batch(batch: Batch) -> dict[str, list[Any]]:
    """The results of one batch as columns: ``point``, the axes, :data:`METRICS`, ``error``.

    Axis columns hold the requested values; ``contact_ratio`` and ``mesh_frequency``
    among the metrics are the realised ones (for the geometric stiffness, the contact
    ratio of the teeth built; equal to the request within 1e-9), named ``*_realised``
    when they are also axes.
    """
    spec = batch.spec
    cols: dict[str, list[Any]] = {"point": [], **{n: [] for n in spec.names}}
    metric_cols = [_metric_column(spec, k) for k in METRICS]
    for c in metric_cols:
        cols[c] = []
    cols["error"] = []
    for i in spec.batch_range(batch.index):
        values = spec.point(i)
        try:
            m = evaluate_point(spec, values)
            error = ""
        except (InputError, ValueError) as exc:
            m = dict.fromkeys(METRICS, math.nan)
            error = str(exc)
        cols["point"].append(i)
        for n in spec.names:
            cols[n].append(values[n])
        for c, k in zip(metric_cols, METRICS, strict=True):
            cols[c].append(m[k])
        cols["error"].append(error)
    return cols


def _metric_column(spec: SweepSpec, name: str) -> str:
    return f"{name}_realised" if name in spec.names else name

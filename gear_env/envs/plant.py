"""The controlled gearbox behind ``SpurGear-v0``: operating points, maps, observation.

Pure numpy (no gymnasium): everything a step needs, precomputed per operating point from
the same model and exact maps the simulator uses. The single and the vector
environments both step with these arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from gear_env.dynamics.propagation import period_maps, periodic_state, propagate
from gear_env.model.gearbox import N_DOF, N_STATE, TH_1, TH_2, TH_B, TH_M, Y1, Y2, GearboxModel
from gear_env.model.params import GearboxParams
from gear_env.stiffness.base import MeshStiffness
from gear_env.stiffness.faults import ToothFault
from gear_env.stiffness.registry import mesh_stiffness_model
from gear_env.support.blas import single_thread
from gear_env.support.validation import InputError

if TYPE_CHECKING:
    from gear_env.envs.actuator import AugmentedSystem

__all__ = [
    "LAYOUT",
    "N_LINEAR",
    "OBSERVATION_NAMES",
    "SCALES",
    "Y_FORCE",
    "Y_OBS",
    "Y_SIZE",
    "Y_STATE",
    "Y_VIBRATION",
    "Z_ACTION",
    "Z_ONE",
    "Z_SIZE",
    "Z_STATE",
    "Layout",
    "OperatingPoint",
    "Plant",
    "fused_maps",
    "plant",
    "reference_scales",
]

#: Entries of the torque task's observation with the trig phase encoding, in order.
OBSERVATION_NAMES = (
    "y1",
    "y2",
    "mesh_deflection",
    "input_twist",
    "output_twist",
    "y1_rate",
    "y2_rate",
    "mesh_deflection_rate",
    "input_twist_rate",
    "output_twist_rate",
    "motor_speed",
    "sin_mesh_phase",
    "cos_mesh_phase",
)
#: Entries of the observation that are linear in the state (the rest are phase features).
N_LINEAR = OBSERVATION_NAMES.index("sin_mesh_phase")


@dataclass(frozen=True)
class Layout:
    """Where each quantity sits in a step's input row z and output row y = z @ W[j].

    z = (X, 1, a): the state X (the plant's 12, then an actuator's states), a constant
    one (drift and offsets) and the action. y = (X', the scaled observation entries
    linear in X, the mesh force after the step, (y1 - y1_static) / y1_rms_ref).

    Parameters
    ----------
    n_state : int
        Length of X.
    n_obs : int
        Observation entries linear in X.
    """

    n_state: int = N_STATE
    n_obs: int = N_LINEAR

    @property
    def z_state(self) -> slice:
        return slice(0, self.n_state)

    @property
    def z_one(self) -> int:
        return self.n_state

    @property
    def z_action(self) -> int:
        return self.n_state + 1

    @property
    def z_size(self) -> int:
        return self.n_state + 2

    @property
    def y_state(self) -> slice:
        return slice(0, self.n_state)

    @property
    def y_obs(self) -> slice:
        return slice(self.n_state, self.n_state + self.n_obs)

    @property
    def y_force(self) -> int:
        return self.n_state + self.n_obs

    @property
    def y_vibration(self) -> int:
        return self.y_force + 1

    @property
    def y_size(self) -> int:
        return self.y_force + 2


#: The layout of ``SpurGear-v0`` (the plant alone): the constants below are its fields.
LAYOUT = Layout()
#: Input: the state.
Z_STATE = LAYOUT.z_state
#: Input: the constant one (drift and offsets).
Z_ONE = LAYOUT.z_one
#: Input: the action (normalised motor torque correction).
Z_ACTION = LAYOUT.z_action
#: Length of the input row.
Z_SIZE = LAYOUT.z_size
#: Output: the new state.
Y_STATE = LAYOUT.y_state
#: Output: the scaled linear observation entries.
Y_OBS = LAYOUT.y_obs
#: Output: the mesh force after the step (the next phase's stiffness), N.
Y_FORCE = LAYOUT.y_force
#: Output: (y1 - y1_static) / y1_rms_ref, whose square is the vibration cost.
Y_VIBRATION = LAYOUT.y_vibration
#: Length of the output row.
Y_SIZE = LAYOUT.y_size


#: The model-uncertainty fields of :class:`OperatingPoint`.
SCALES = ("mesh_stiffness_scale", "damping_scale", "bearing_stiffness_scale")


@dataclass(frozen=True)
class OperatingPoint:
    """Where the gearbox runs, and how far the gearbox is from its nominal parameters.

    Mesh frequency (Hz), load torque M2 (N m), contact ratio; the motor torque is the one
    that balances the load, M1 = M2 Rb1/Rb2. The three scales are the model-uncertainty
    contexts (1 = the nominal gearbox): ``mesh_stiffness_scale`` multiplies the mesh
    stiffness (through Young's modulus, to which both mesh models are proportional),
    ``damping_scale`` every damping of the gearbox (bearings, couplings, the mesh factor;
    not the load's ``load_damping``), ``bearing_stiffness_scale`` the bearing stiffness.
    ``fault_size`` replaces the size of the environment's tooth fault, and ``fault_kind``
    picks one of its faults when it has several (drawn per episode).
    """

    mesh_frequency: float
    load_torque: float
    contact_ratio: float
    mesh_stiffness_scale: float = 1.0
    damping_scale: float = 1.0
    bearing_stiffness_scale: float = 1.0
    #: Size of the environment's tooth fault, m (crack depth, spall length); None: the
    #: fault as the environment was given it (or no fault).
    fault_size: float | None = None
    #: Which of the environment's faults (its ``kind``: ``"crack"``, ``"spall"``) when it
    #: draws one per episode; None: its first (or only) fault.
    fault_kind: str | None = None

    def __post_init__(self) -> None:
        if self.fault_kind is not None and not isinstance(self.fault_kind, str):
            raise InputError(f"fault_kind must be a fault kind name, got {self.fault_kind!r}")
        if self.fault_size is not None:
            v = self.fault_size
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"fault_size must be a positive finite number, got {v!r}")
        for name in ("mesh_frequency", "load_torque", *SCALES):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a positive finite number, got {value!r}")
        eps = self.contact_ratio
        if not (isinstance(eps, (int, float)) and math.isfinite(eps) and eps >= 1.0):
            raise InputError(f"contact_ratio must be a finite number >= 1, got {eps!r}")

    def params(self, base: GearboxParams) -> GearboxParams:
        """``base`` at this operating point (balanced torques: :meth:`GearboxParams.at_load`).

        One :meth:`GearboxParams.replace` (one validation, a tenth of a reset's time each)
        with the values :meth:`GearboxParams.at_load` and the scales give.
        """
        load = float(self.load_torque)
        changes: dict[str, float] = {
            "load_torque": load,
            "motor_torque": load / base.gear_ratio,
            "mesh_frequency": float(self.mesh_frequency),
        }
        c = self.damping_scale
        if (self.mesh_stiffness_scale, c, self.bearing_stiffness_scale) != (1.0, 1.0, 1.0):
            changes.update(
                youngs_modulus=base.youngs_modulus * self.mesh_stiffness_scale,
                bearing_stiffness=base.bearing_stiffness * self.bearing_stiffness_scale,
                bearing_damping=base.bearing_damping * c,
                coupling_damping=base.coupling_damping * c,
                mesh_damping_factor=base.mesh_damping_factor * c,
            )
        return base.replace(**changes)


def _linear_observation(model: GearboxModel) -> NDArray[np.float64]:
    """Rows of the 11 state-linear observation entries, unscaled, shape (11, 12)."""
    o = np.zeros((N_LINEAR, N_STATE))
    e = model.mesh_vector
    for base, offset in ((0, 0), (5, N_DOF)):
        o[base + 0, offset + Y1] = 1.0
        o[base + 1, offset + Y2] = 1.0
        o[base + 2, offset : offset + N_DOF] = e
        o[base + 3, offset + TH_M], o[base + 3, offset + TH_1] = 1.0, -1.0
        o[base + 4, offset + TH_2], o[base + 4, offset + TH_B] = 1.0, -1.0
    o[10, N_DOF + TH_M] = 1.0
    return o


@dataclass(frozen=True, eq=False)
class Plant:
    """Exact per-phase maps and observation arrays of one operating point.

    The control phases j = 0..n_phases - 1 cover one period of the mesh model: one mesh
    period (n_phases = spm), or a pinion revolution with a faulted tooth (spm N1).

    Attributes
    ----------
    mesh : MeshStiffness
        The mesh-stiffness model of the point.
    step_state : ndarray, shape (n_phases, 12, 12)
        Phi_j: state map over control period j (phase j / spm to (j + 1) / spm).
    step_drift : ndarray, shape (n_phases, 12)
        Gamma_j u0: the nominal torques' contribution.
    step_action : ndarray, shape (n_phases, 12)
        Gamma_j's motor column times ``max_torque``: the contribution of action +1.
    orbit : ndarray, shape (n_phases, 12)
        Open-loop periodic steady state at each control phase.
    static : ndarray, shape (12,)
        Static preload with the mean stiffness (the reference of the deviations).
    stiffness : ndarray, shape (n_phases,)
        Mesh stiffness at the start of each control period, N/m.
    force_row : ndarray, shape (12,)
        (e, mu e): mesh force = k (force_row . x).
    sample_group : ndarray of int, shape (n_phases,)
        Groups of identical control periods (the same pieces of stiffness: their maps
        are equal), numbered in order of first appearance (:attr:`PeriodMaps.sample_group
        <gear_env.dynamics.propagation.PeriodMaps>`); all distinct over one mesh period.
    """

    point: OperatingPoint
    samples_per_mesh: int
    max_torque: float
    model: GearboxModel
    mesh: MeshStiffness
    step_state: NDArray[np.float64]
    step_drift: NDArray[np.float64]
    step_action: NDArray[np.float64]
    orbit: NDArray[np.float64]
    static: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    force_row: NDArray[np.float64]
    sample_group: NDArray[np.int64]

    @property
    def n_phases(self) -> int:
        """Control periods in one period of the mesh model."""
        return self.step_state.shape[0]

    @cached_property
    def linear_rows(self) -> NDArray[np.float64]:
        """Unscaled state-linear observation rows, shape (11, 12)."""
        return _linear_observation(self.model)

    def y1_rms(self) -> float:
        """RMS of the open-loop dynamic y1 (y1 minus the static y1) on the orbit, m."""
        dev = self.orbit[:, Y1] - self.static[Y1]
        return float(np.sqrt(np.mean(dev**2)))


@lru_cache(maxsize=64)
def plant(
    base: GearboxParams,
    point: OperatingPoint,
    samples_per_mesh: int,
    max_torque: float,
    mesh: str = "rectangular",
    fault: ToothFault | None = None,
    cutoff: float | None = None,
) -> Plant:
    """Build (and cache) the :class:`Plant` of an operating point.

    Parameters
    ----------
    base : GearboxParams
        The gearbox (its torques and mesh frequency are replaced by the point's).
    point : OperatingPoint
    samples_per_mesh : int
        Control periods per mesh period.
    max_torque : float
        Motor torque correction of action +1, N m.
    mesh : str
        A model of :mod:`gear_env.stiffness.registry` at the point's contact ratio: the
        paper's two-level stiffness (``"rectangular"``, k_min, k_max of ``base``), or the
        stiffness of the teeth with that contact ratio (``"potential_energy"``: the
        base's own within 1e-4, else equal addenda with dedendum h_a + 0.25).
    fault : RootCrack or Spall, optional
        Pinion tooth fault (``mesh="potential_energy"`` only).
    cutoff : float, optional
        Cut-off (Hz) of the motor drive's current loop (:class:`~gear_env.envs.actuator.
        Actuator`): the maps are built with the lag (``period_maps(lag_rate=)``), whose
        blocks are the plant's, so the lag's maps (:func:`~gear_env.envs.actuator.augment`)
        cost no exponential of their own. The plant's maps equal those built without it
        to the exponential's rounding.
    """
    # The maps are 12 x 12 to 16 x 16 products: BLAS threads only cost here (a faulted
    # reset took twice as long with two), so one thread (gear_env.support.blas).
    with single_thread():
        return _build_plant(base, point, samples_per_mesh, max_torque, mesh, fault, cutoff)


def _build_plant(
    base: GearboxParams,
    point: OperatingPoint,
    samples_per_mesh: int,
    max_torque: float,
    mesh: str,
    fault: ToothFault | None,
    cutoff: float | None = None,
) -> Plant:
    params = point.params(base)
    model = GearboxModel(params)
    if point.fault_size is not None and fault is not None:
        fault = fault.with_size(point.fault_size)
    k = mesh_stiffness_model(params, point.contact_ratio, mesh, fault=fault)
    # No offset maps: the environments propagate without an offset (and the actuator's
    # lag maps ask for these maps with the same arguments, from the cache).
    maps = period_maps(
        model,
        k,
        float(point.mesh_frequency),
        samples_per_mesh,
        k.default_substeps,
        interpolate=True,
        offset=False,
        lag_rate=None if cutoff is None else 2.0 * math.pi * cutoff,
    )
    n = maps.samples_per_period
    u0 = model.nominal_input
    x0 = periodic_state(maps, model, u0)
    orbit = propagate(maps, x0, n - 1, u0)
    first = np.searchsorted(maps.piece_sample, np.arange(n))
    mu = params.mesh_damping_factor
    arrays = dict(
        step_state=np.ascontiguousarray(maps.step_state),
        step_drift=maps.step_input @ u0,
        step_action=maps.step_input[:, :, 0] * max_torque,
        orbit=orbit,
        static=model.static_state(k.mean),
        stiffness=maps.levels[first],
        force_row=np.concatenate([model.mesh_vector, mu * model.mesh_vector]),
        sample_group=np.array(maps.sample_group),
    )
    for arr in arrays.values():
        arr.setflags(write=False)
    return Plant(
        point=point,
        samples_per_mesh=samples_per_mesh,
        max_torque=float(max_torque),
        model=model,
        mesh=k,
        **arrays,
    )


def reference_scales(reference: Plant) -> NDArray[np.float64]:
    """Scales of the 11 linear observation entries, from a reference plant.

    Lateral displacements, mesh deflection and all rates: their largest deviation from
    the static value over the open-loop periodic orbit (the vibration, order one in open
    loop). Twists and motor speed barely vibrate in open loop (the coupling is rigid in
    velocity): they are scaled by what a full-scale torque correction does to them, the
    change of the steady state under M1 + max_torque (twist max_torque / k_c on the input
    side; the motor speed max_torque / r^T C r with load damping, else the speed it
    adds in one mesh period).
    """
    rows = reference.linear_rows
    dev = (reference.orbit - reference.static) @ rows.T
    scale = np.abs(dev).max(axis=0)
    model = reference.model
    k_m = reference.stiffness.mean()
    torques = model.nominal_input + np.array([reference.max_torque, 0.0])
    shift = np.abs(rows @ (model.static_state(k_m, torques) - model.static_state(k_m)))
    r = model.rigid_body_mode
    if model.params.load_damping == 0.0:
        period = 1.0 / reference.point.mesh_frequency
        shift[10] = reference.max_torque * period / float(r @ model.mass_matrix @ r)
    for i in (3, 4, 10):
        scale[i] = shift[i]
    if not np.all(scale > 0):
        raise InputError(
            "the reference operating point has no open-loop vibration to scale by "
            f"(contact ratio {reference.point.contact_ratio}); pick a non-integer one"
        )
    return scale


def fused_maps(
    p: Plant,
    rows: NDArray[np.float64],
    offset: NDArray[np.float64],
    y1_static: float,
    y1_rms_ref: float,
    system: AugmentedSystem | None = None,
    before: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Per-phase maps that give a step's every output in one product, (n_phases, z, y).

    With z = (X, 1, a) (:class:`Layout`), ``z @ W[j]`` is the new state X', the scaled
    observation entries ``rows X - offset``, the mesh force after the step with the next
    phase's stiffness and (y1 - y1_static) / y1_rms_ref. X is the plant state, (n_phases,
    14, 25) for ``SpurGear-v0``, or the plant and actuator state of ``system``
    (:func:`gear_env.envs.actuator.augment`); ``rows`` has one column per entry of X,
    and ``before`` (n_obs, n_x), if given, is subtracted on the state before the step
    (the sensors' mean acceleration is a difference of two states).
    """
    if system is None:
        step_state, step_drift, step_action = p.step_state, p.step_drift, p.step_action
    else:
        step_state, step_drift, step_action = (
            system.step_state,
            system.step_drift,
            system.step_action,
        )
    n = p.n_phases
    next_stiffness = p.stiffness[(np.arange(n) + 1) % n]
    # A phase's map depends on its own period's maps and the next period's stiffness:
    # phases whose groups (p.sample_group) agree in both have equal maps. A faulted
    # revolution (608 phases at 570 Hz) has about 90 such pairs: compute those and copy
    # them (the same products of the same numbers, so the same bits; a test).
    group = p.sample_group
    n_groups = int(group.max()) + 1  # groups are numbered 0, 1, ... in order of appearance
    inverse = None
    if n_groups < n:
        pair = group * n_groups + np.roll(group, -1)
        _, first, inverse = np.unique(pair, return_index=True, return_inverse=True)
        step_state, step_drift, step_action = (
            step_state[first],
            step_drift[first],
            step_action[first],
        )
        next_stiffness = next_stiffness[first]
    lay = Layout(step_state.shape[1], rows.shape[-2])
    force_row = np.zeros(lay.n_state)
    force_row[:N_STATE] = p.force_row
    m = step_state.shape[0]
    step = np.zeros((m, lay.n_state, lay.z_size))  # new state = step[j] @ z
    step[:, :, lay.z_state] = step_state
    step[:, :, lay.z_one] = step_drift
    step[:, :, lay.z_action] = step_action
    out = np.zeros((m, lay.y_size, lay.z_size))
    out[:, lay.y_state] = step
    out[:, lay.y_obs] = rows @ step
    out[:, lay.y_obs, lay.z_one] -= offset
    if before is not None:
        out[:, lay.y_obs, lay.z_state] -= before
    out[:, lay.y_force] = next_stiffness[:, None] * (force_row @ step)
    out[:, lay.y_vibration] = step[:, Y1] / y1_rms_ref
    out[:, lay.y_vibration, lay.z_one] -= y1_static / y1_rms_ref
    fused = np.ascontiguousarray(out.transpose(0, 2, 1))
    return fused if inverse is None else fused[inverse.ravel()]

"""The nonlinear mesh: backlash and static transmission error, propagated exactly.

With s = delta - e(t) the load-carrying deflection (delta the mesh deflection, e the
static transmission error, :mod:`gear_env.stiffness.transmission_error`) and B = 2b the
total backlash along the line of action, the mesh force is

    F = k(t) s + c s'              drive-side contact, s >= 0
    F = 0                          in the gap, -B < s < 0
    F = k(t) (s + B) + c s'        back-side contact, s <= -B

with c = mu k(t), the model's mesh damping, acting whenever the teeth touch (so the force
jumps by c s' at contact entry and exit: the Kelvin-Voigt contact of Kahraman and Singh,
1990; the state itself is continuous, there is no restitution law). B = 0 and e = 0 is
the linear model.

Each regime is linear time-invariant on every piece of the piecewise-constant k, with e
linear on the piece: the piece grid is the samples, the substeps, the stiffness switches
and e's kinks (:meth:`~gear_env.stiffness.transmission_error.TransmissionError.kinks`),
so a piecewise-linear e enters exactly. In elastic coordinates z = x - x_r(t) (x_r the
rigid rotation, which no regime's mesh force sees) a piece of duration h obeys

    z' = A_R z + g0 + g1 tau,    z(h) = Phi z(0) + W1 g0 + W2 g1,

A_R = A(k) in contact and A(0) in the gap, g0 = B u - c_r + m_e (k (e0 - B [back]) +
c e'), g1 = m_e k e', m_e = (0, M^-1 e_mesh). Phi, W1, W2 come from one matrix
exponential of [[A h, I h, 0], [0, 0, I h], [0, 0, 0]] per distinct (regime, k, h).

Events: over every sample interval the guard s (or s + B) is checked at both ends and
between them by its cubic Hermite interpolant (values and slopes are exact); a sample
interval that may cross is redone piece by piece, and the crossing instant is found by a
safeguarded Newton iteration on the exact solution of the regime (one 14 x 14
exponential per iterate), to :data:`EVENT_TOLERANCE` of a sample interval. The regime
switches there and the piece continues from the exact state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from gear_env.dynamics.propagation import balanced_expm, compose_pieces, periodic_fixed_point
from gear_env.model.gearbox import N_DOF, N_STATE, GearboxModel
from gear_env.stiffness.base import PHASE_TOLERANCE, MeshStiffness
from gear_env.stiffness.transmission_error import TransmissionError
from gear_env.support.validation import InputError

__all__ = [
    "BACK",
    "DRIVE",
    "EVENT_TOLERANCE",
    "GAP",
    "REGIME_NAMES",
    "ContactLaw",
    "ContactProblem",
    "ContactRun",
    "ContactStepper",
    "contact_force",
    "period_map",
    "propagate_contact",
]

DRIVE, GAP, BACK = 0, 1, 2
REGIME_NAMES = ("drive", "gap", "back")
#: Event instants are located to this fraction of a sample interval.
EVENT_TOLERANCE = 1e-10
#: A return across the level just crossed sooner than this fraction of a sample interval
#: is taken for a graze and not switched (it would take the regime there and back).
MIN_STAY = 1e-9
#: Switches in one sample interval beyond which the contact is refused as chattering.
MAX_SWITCHES = 64


@dataclass(frozen=True)
class ContactLaw:
    """Backlash and static transmission error of the mesh.

    Parameters
    ----------
    backlash : float
        Total backlash B = 2b along the line of action, m, >= 0.
    transmission_error : TransmissionError, optional
        The static transmission error e(phase); None for e = 0.
    """

    backlash: float = 0.0
    transmission_error: TransmissionError | None = None

    def __post_init__(self) -> None:
        b = self.backlash
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b):
            raise InputError(f"backlash must be a finite number of metres, got {b!r}")
        if b < 0:
            raise InputError(f"backlash must be >= 0 (the total gap, m), got {b!r}")
        te = self.transmission_error
        if te is not None and not isinstance(te, TransmissionError):
            raise InputError(f"transmission_error must be a TransmissionError, got {te!r}")
        object.__setattr__(self, "backlash", float(b))

    @property
    def is_linear(self) -> bool:
        """True for the linear mesh (no backlash and no transmission error)."""
        return self.backlash == 0.0 and self.transmission_error is None

    def te_kinks(self, period: int) -> NDArray[np.float64]:
        """Phases in [0, ``period``) where e is not smooth (its kinks, every period of e)."""
        te = self.transmission_error
        if te is None:
            return np.zeros(0)
        one = np.asarray(te.kinks(), dtype=float)
        reps = period // int(te.period)
        return (one[None, :] + te.period * np.arange(reps)[:, None]).ravel()

    def te(self, phase: NDArray[np.float64]) -> NDArray[np.float64]:
        """e at mesh phases, m (zeros without a transmission error)."""
        if self.transmission_error is None:
            return np.zeros(np.shape(phase))
        return self.transmission_error.at_phase(phase)


@dataclass(frozen=True)
class ContactProblem:
    """What every contact propagator takes: the gearbox, its mesh, the contact law and the
    time grid.

    Parameters
    ----------
    model : GearboxModel
    mesh : MeshStiffness
        The mesh-stiffness model (its piecewise levels set the piece grid).
    law : ContactLaw
    mesh_frequency : float
        Hz.
    samples_per_mesh : int
        Samples (control periods) per mesh period.
    substeps : int
        Constant pieces per sample of a smooth stiffness (1 for a piecewise-constant one).
    """

    model: GearboxModel
    mesh: MeshStiffness
    law: ContactLaw
    mesh_frequency: float
    samples_per_mesh: int
    substeps: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "mesh_frequency", float(self.mesh_frequency))
        object.__setattr__(self, "samples_per_mesh", int(self.samples_per_mesh))
        object.__setattr__(self, "substeps", int(self.substeps))

    @property
    def sample_period(self) -> float:
        """One sample interval, s."""
        return 1.0 / (self.mesh_frequency * self.samples_per_mesh)


@dataclass(frozen=True)
class _Guards:
    """What locating an event needs, built once per run: the state matrix parts, the
    guard's rows (the deflection and its rate), the backlash and the sample interval."""

    a0: NDArray[np.float64]
    a1: NDArray[np.float64]
    e_vec: NDArray[np.float64]
    e_rate: NDArray[np.float64]
    backlash: float
    h_sample: float

    @classmethod
    def of(cls, problem: ContactProblem) -> _Guards:
        a0, a1 = problem.model.state_matrix_parts
        e_vec, e_rate = _guard_rows(problem.model)
        return cls(a0, a1, e_vec, e_rate, problem.law.backlash, problem.sample_period)


@dataclass
class _Events:
    """The switches a run collects: their instants and (from, to) regimes."""

    times: list[float] = field(default_factory=list)
    regimes: list[tuple[int, int]] = field(default_factory=list)


def contact_force(
    law: ContactLaw,
    deflection: NDArray[np.float64],
    rate: NDArray[np.float64],
    te: NDArray[np.float64],
    te_rate: NDArray[np.float64],
    k: NDArray[np.float64],
    mu: float,
) -> NDArray[np.float64]:
    """The mesh force of the law for deflection delta, its rate, e, e' and k, N."""
    s = deflection - te
    ds = rate - te_rate
    drive = k * s + mu * k * ds
    back = k * (s + law.backlash) + mu * k * ds
    if law.backlash == 0.0:
        return drive
    return np.where(s >= 0.0, drive, np.where(s <= -law.backlash, back, 0.0))


@dataclass
class ContactRun:
    """What :func:`propagate_contact` returns.

    Attributes
    ----------
    states : ndarray, shape (n + 1, 12)
        Elastic states at the samples.
    regimes : ndarray of int8, shape (n + 1,)
        Regime at each sample (:data:`DRIVE`, :data:`GAP`, :data:`BACK`).
    event_times : ndarray, shape (m,)
        Instants of the regime switches, s.
    event_regimes : ndarray of int8, shape (m, 2)
        (from, to) of each switch.
    """

    states: NDArray[np.float64]
    regimes: NDArray[np.int8]
    event_times: NDArray[np.float64]
    event_regimes: NDArray[np.int8]

    @classmethod
    def of(
        cls, states: NDArray[np.float64], regimes: NDArray[np.int8], events: _Events
    ) -> ContactRun:
        """The run from its arrays and the events the propagators collect."""
        return cls(
            states,
            regimes,
            np.asarray(events.times, dtype=float),
            np.asarray(events.regimes, dtype=np.int8).reshape(-1, 2),
        )

    @property
    def impacts(self) -> int:
        """Switches from the gap into contact (either flank)."""
        return int(np.count_nonzero(self.event_regimes[:, 0] == GAP))


@dataclass
class _Pieces:
    """The piece grid of one period of k and e, and the maps per regime."""

    durations: NDArray[np.float64]
    levels: NDArray[np.float64]
    sample: NDArray[np.int64]
    te0: NDArray[np.float64]
    te_rate: NDArray[np.float64]
    first: NDArray[np.int64]  # first piece of each sample interval
    n_samples: int
    g0: NDArray[np.float64] = field(repr=False)  # (3, n_pieces, 12)
    g1: NDArray[np.float64] = field(repr=False)
    phi: NDArray[np.float64] = field(repr=False)  # (3, n_pieces, 12, 12)
    drift: NDArray[np.float64] = field(repr=False)  # (3, n_pieces, 12)
    step_phi: NDArray[np.float64] = field(repr=False)  # (3, n_samples, 12, 12)
    step_drift: NDArray[np.float64] = field(repr=False)  # (3, n_samples, 12)
    # With an input matrix b_in: the maps of inputs u added to the baked ones.
    b_in: NDArray[np.float64] | None = field(default=None, repr=False)  # (12, m)
    piece_in: NDArray[np.float64] | None = field(default=None, repr=False)  # (3, n, 12, m)
    step_in: NDArray[np.float64] | None = field(default=None, repr=False)  # (3, ns, 12, m)


def _maps_3(a: NDArray[np.float64], h: float) -> tuple[NDArray[np.float64], ...]:
    """(Phi, W1, W2) of z' = A z + g0 + g1 tau over h (see the module docstring)."""
    n = a.shape[0]
    big = np.zeros((3 * n, 3 * n))
    big[:n, :n] = a * h
    big[:n, n : 2 * n] = np.eye(n) * h
    big[n : 2 * n, 2 * n :] = np.eye(n) * h
    e = balanced_expm(big)
    return e[:n, :n], e[:n, n : 2 * n], e[:n, 2 * n :]


def _evaluate(
    a: NDArray[np.float64],
    g0: NDArray[np.float64],
    g1: NDArray[np.float64],
    z0: NDArray[np.float64],
    tau: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """z(tau) and z'(tau) of z' = A z + g0 + g1 t from z0 (one 14 x 14 exponential)."""
    n = a.shape[0]
    aug = np.zeros((n + 2, n + 2))
    aug[:n, :n] = a * tau
    aug[:n, n] = g0 * tau
    aug[:n, n + 1] = g1 * tau
    aug[n + 1, n] = tau
    e = balanced_expm(aug)
    z = e[:n, :n] @ z0 + e[:n, n]
    return z, a @ z + g0 + g1 * tau


def _build(
    problem: ContactProblem, u: NDArray[np.float64], b_in: NDArray[np.float64] | None = None
) -> _Pieces:
    model, mesh, law = problem.model, problem.mesh, problem.law
    f, spm, substeps = problem.mesh_frequency, problem.samples_per_mesh, problem.substeps
    te_period = 1 if law.transmission_error is None else law.transmission_error.period
    period = math.lcm(int(mesh.period), int(te_period))
    breaks, levels = mesh.piecewise_levels(spm, substeps)
    tiles = period // int(mesh.period)
    if tiles > 1:
        offs = np.arange(tiles)[:, None] * mesh.period
        breaks = np.concatenate([(breaks[:-1] + offs).ravel(), [float(period)]])
        levels = np.tile(levels, tiles)
    kinks = law.te_kinks(period)
    if kinks.size:
        # e's kinks become piece boundaries (e is then linear on every piece, exact);
        # a kink within the phase tolerance of a boundary is that boundary.
        near = np.abs(kinks[:, None] - breaks[None, :]).min(axis=1)
        new = kinks[near > PHASE_TOLERANCE]
        if new.size:
            merged = np.union1d(breaks, new)
            owner = np.searchsorted(breaks, 0.5 * (merged[:-1] + merged[1:])) - 1
            breaks, levels = merged, levels[owner]
    n_samples = spm * period
    mids = 0.5 * (breaks[:-1] + breaks[1:])
    sample = np.minimum((mids * spm).astype(np.int64), n_samples - 1)
    durations = np.diff(breaks) / f
    te_b = law.te(breaks)
    te0 = te_b[:-1]
    te_rate = np.diff(te_b) / durations
    first = np.searchsorted(sample, np.arange(n_samples))
    a0, a1 = model.state_matrix_parts
    minv_e = model.mesh_vector / np.diag(model.mass_matrix)
    m_e = np.concatenate([np.zeros(N_DOF), minv_e])
    c_u = model.input_matrix @ u - model.rigid_body_forcing(u)
    mu = model.params.mesh_damping_factor
    n = levels.size
    g0 = np.empty((3, n, N_STATE))
    g1 = np.empty((3, n, N_STATE))
    g0[DRIVE] = c_u + m_e[None] * (levels * te0 + mu * levels * te_rate)[:, None]
    g0[BACK] = c_u + m_e[None] * (levels * (te0 - law.backlash) + mu * levels * te_rate)[:, None]
    g0[GAP] = c_u
    g1[DRIVE] = g1[BACK] = m_e[None] * (levels * te_rate)[:, None]
    g1[GAP] = 0.0
    phi = np.empty((3, n, N_STATE, N_STATE))
    drift = np.empty((3, n, N_STATE))
    m_in = 0 if b_in is None else b_in.shape[1]
    piece_in = np.empty((3, n, N_STATE, m_in))
    lengths = np.round(np.diff(breaks) * 1e12).astype(np.int64)
    cache: dict[tuple[int, float, int], tuple[NDArray[np.float64], ...]] = {}
    for r in (DRIVE, GAP, BACK):
        for i in range(n):
            k = 0.0 if r == GAP else float(levels[i])
            key = (int(r == GAP), k, int(lengths[i]))
            if key not in cache:
                cache[key] = _maps_3(a0 + k * a1, float(durations[i]))
            p, w1, w2 = cache[key]
            phi[r, i] = p
            drift[r, i] = w1 @ g0[r, i] + w2 @ g1[r, i]
            if b_in is not None:
                piece_in[r, i] = w1 @ b_in
    step_phi = np.empty((3, n_samples, N_STATE, N_STATE))
    step_drift = np.empty((3, n_samples, N_STATE))
    step_in = np.empty((3, n_samples, N_STATE, m_in))
    for r in (DRIVE, GAP, BACK):
        # The drift and the input maps compose alike: one input block [drift, piece_in].
        inputs = np.concatenate([drift[r][:, :, None], piece_in[r]], axis=2)
        step_phi[r], composed = compose_pieces(phi[r], inputs, sample, n_samples)
        step_drift[r], step_in[r] = composed[:, :, 0], composed[:, :, 1:]
    return _Pieces(
        durations,
        levels,
        sample,
        te0,
        te_rate,
        first,
        n_samples,
        g0,
        g1,
        phi,
        drift,
        step_phi,
        step_drift,
        b_in,
        piece_in if b_in is not None else None,
        step_in if b_in is not None else None,
    )


def _regime_of(s: float, backlash: float) -> int:
    """The regime of a load-carrying deflection s (drive at s = 0 and without backlash)."""
    return DRIVE if s >= 0 or backlash == 0.0 else (BACK if s <= -backlash else GAP)


def _guard_rows(model: GearboxModel) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rows giving delta and delta' of a state (the guards' deflection and its rate)."""
    zero = np.zeros(N_DOF)
    return (
        np.concatenate([model.mesh_vector, zero]),
        np.concatenate([zero, model.mesh_vector]),
    )


def period_map(
    step_phi: NDArray[np.float64], step_drift: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(P, p) of x(T) = P x(0) + p over all the steps of a period, in order."""
    n = step_phi.shape[0]
    p, d = compose_pieces(step_phi, step_drift[:, :, None], np.zeros(n, dtype=np.int64), 1)
    return p[0], d[0, :, 0]


def _thresholds(regime: int, backlash: float) -> tuple[tuple[float, int, int], ...]:
    """(level, direction, next regime) of the guards of a regime: s - level crossing."""
    if backlash == 0.0:
        return ()
    if regime == DRIVE:
        return ((0.0, -1, GAP),)
    if regime == BACK:
        return ((-backlash, +1, GAP),)
    return ((0.0, +1, DRIVE), (-backlash, -1, BACK))


def _may_cross(g0: float, d0: float, g1: float, d1: float, h: float) -> float | None:
    """A point in (0, 1] where the cubic Hermite of (g0, d0) -> (g1, d1) over h may
    reach the opposite sign of g0, or None (the guard stays on its side)."""
    if g1 == 0.0 or (g0 > 0) != (g1 > 0):
        return 1.0
    m0, m1 = d0 * h, d1 * h
    # p(t) = g0 h00 + m0 h10 + g1 h01 + m1 h11; p'(t) = a t^2 + b t + c.
    a = 6 * g0 + 3 * m0 - 6 * g1 + 3 * m1
    b = -6 * g0 - 4 * m0 + 6 * g1 - 2 * m1
    c = m0
    roots = []
    if abs(a) > 1e-300:
        disc = b * b - 4 * a * c
        if disc >= 0:
            sq = math.sqrt(disc)
            roots = [(-b - sq) / (2 * a), (-b + sq) / (2 * a)]
    elif abs(b) > 1e-300:
        roots = [-c / b]
    for t in roots:
        if 0.0 < t < 1.0:
            t2, t3 = t * t, t * t * t
            p = (
                g0 * (2 * t3 - 3 * t2 + 1)
                + m0 * (t3 - 2 * t2 + t)
                + g1 * (-2 * t3 + 3 * t2)
                + m1 * (t3 - t2)
            )
            if p == 0.0 or (p > 0) != (g0 > 0):
                return t
    return None


def propagate_contact(
    problem: ContactProblem, x0: NDArray[np.float64], n_steps: int, u: NDArray[np.float64]
) -> ContactRun:
    """States at samples 0..n_steps under the contact law, from elastic state ``x0``, the
    inputs ``u`` (M1, M2) held.

    The regime at the start is the one the initial deflection is in (drive at s = 0).
    """
    pieces = _pieces(problem, u)
    guards = _Guards.of(problem)
    e_vec, e_rate, backlash, h_sample = (
        guards.e_vec,
        guards.e_rate,
        guards.backlash,
        guards.h_sample,
    )
    n_per = pieces.n_samples
    n_pieces = pieces.levels.size
    states, regimes, z, regime = _start(problem, pieces, x0, n_steps)
    events = _Events()
    te0, te_rate = pieces.te0, pieces.te_rate
    for n in range(n_steps):
        j = n % n_per
        lo = pieces.first[j]
        hi = pieces.first[j + 1] if j + 1 < n_per else n_pieces
        thresholds = _thresholds(regime, backlash)
        z1 = pieces.step_phi[regime, j] @ z + pieces.step_drift[regime, j]
        crossing = False
        if thresholds:
            s_a = float(e_vec @ z) - te0[lo]
            ds_a = float(e_rate @ z) - te_rate[lo]
            end_phase_te = te0[hi - 1] + te_rate[hi - 1] * pieces.durations[hi - 1]
            s_b = float(e_vec @ z1) - end_phase_te
            ds_b = float(e_rate @ z1) - te_rate[hi - 1]
            for level, _direction, _nxt in thresholds:
                if _may_cross(s_a - level, ds_a, s_b - level, ds_b, h_sample) is not None:
                    crossing = True
                    break
        if crossing:
            z, regime = _piecewise(pieces, lo, hi, z, regime, n * h_sample, guards, events)
        else:
            z = z1
        states[n + 1], regimes[n + 1] = z, regime
    return ContactRun.of(states, regimes, events)


def _piecewise(
    pieces: _Pieces,
    lo: int,
    hi: int,
    z: NDArray[np.float64],
    regime: int,
    t_start: float,
    guards: _Guards,
    events: _Events,
    u: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], int]:
    """One sample interval (pieces ``lo`` to ``hi``) piece by piece from ``z`` at
    ``t_start``, switching regime at every crossing; the switches join ``events``.

    ``u``: inputs through the pieces' ``b_in`` on top of the baked forcing (the
    environment's torques), or None.
    """
    a0, a1, e_vec, e_rate = guards.a0, guards.a1, guards.e_vec, guards.e_rate
    backlash, h_sample = guards.backlash, guards.h_sample
    events_t, events_r = events.times, events.regimes
    t = t_start
    tol = EVENT_TOLERANCE * h_sample
    n_before = len(events_r)
    for i in range(lo, hi):
        h = float(pieces.durations[i])
        te0, rho = float(pieces.te0[i]), float(pieces.te_rate[i])
        done = 0.0  # time into the piece
        crossed: float | None = None  # the level just crossed: the guard sits on it
        while True:
            rest = h - done
            k = 0.0 if regime == GAP else float(pieces.levels[i])
            a = a0 + k * a1
            g0, g1 = _forcing(pieces, i, regime, done)
            if u is not None:
                g0 = g0 + pieces.b_in @ u
            if done == 0.0:
                z_end = pieces.phi[regime, i] @ z + pieces.drift[regime, i]
                if u is not None:
                    z_end = z_end + pieces.piece_in[regime, i] @ u
            else:
                z_end, _ = _evaluate(a, g0, g1, z, rest)
            found = None
            for level, direction, nxt in _thresholds(regime, backlash):

                def guard(
                    zz: NDArray[np.float64],
                    tau: float,
                    level: float = level,
                    te0: float = te0,
                    rho: float = rho,
                    done: float = done,
                ) -> float:
                    return float(e_vec @ zz) - (te0 + rho * (done + tau)) - level

                def slope(zz: NDArray[np.float64], rho: float = rho) -> float:
                    return float(e_rate @ zz) - rho

                g_a, d_a = guard(z, 0.0), slope(z)
                if crossed == level:
                    # On the level just crossed: on this regime's side of it (a crossing
                    # leaves in ``direction``), whatever the rounding says.
                    g_a = -direction * 1e-300
                g_b, d_b = guard(z_end, rest), slope(z_end)
                if g_a == 0.0:
                    continue
                hint = _may_cross(g_a, d_a, g_b, d_b, rest)
                if hint is None:
                    continue
                tau = _locate(a, g0, g1, z, rest, hint, guard, slope, g_a, g_b, tol)
                if tau is not None and crossed == level and tau <= MIN_STAY * h_sample:
                    continue  # back across at once: a graze, shorter than we resolve
                if tau is not None and (found is None or tau < found[0]):
                    found = (tau, nxt)
            if found is None:
                z = z_end
                break
            tau, nxt = found
            if len(events_r) - n_before >= MAX_SWITCHES:
                raise RuntimeError(
                    f"more than {MAX_SWITCHES} contact switches in one sample interval at "
                    f"t = {t + done:.9g} s (chattering contact): lower the sample interval"
                )
            z, _ = _evaluate(a, g0, g1, z, tau)
            events_t.append(t + done + tau)
            events_r.append((regime, nxt))
            crossed = next(lv for lv, _, r in _thresholds(regime, backlash) if r == nxt)
            regime = nxt
            done += tau
            if h - done <= tol:
                break
        t += h
    return z, regime


def _forcing(pieces: _Pieces, i: int, regime: int, done: float) -> tuple[NDArray, NDArray]:
    """g0, g1 of piece i in a regime, re-origined ``done`` seconds into the piece."""
    g0, g1 = pieces.g0[regime, i], pieces.g1[regime, i]
    if done == 0.0:
        return g0, g1
    return g0 + g1 * done, g1


def _locate(a, g0, g1, z0, rest, hint, guard, slope, g_a, g_b, tol) -> float | None:
    """The first instant in (0, rest] where the guard reaches 0, or None.

    Safeguarded Newton on the exact solution, started at the Hermite hint. Without a sign
    change at the ends the hint (the cubic's extremum) is checked exactly first: if the
    guard does not change sign there, there is no crossing (a graze).
    """
    lo, hi = 0.0, rest
    if (g_b > 0) == (g_a > 0) and g_b != 0.0:
        t_e = hint * rest
        z_e, _ = _evaluate(a, g0, g1, z0, t_e)
        g_e = guard(z_e, t_e)
        if g_e != 0.0 and (g_e > 0) == (g_a > 0):
            return None
        hi = t_e
    if hint >= 1.0:  # a sign change: start from the chord's root
        tau = rest * g_a / (g_a - g_b) if g_a != g_b else 0.5 * rest
    else:
        tau = min(hint * rest, hi)
    for _ in range(60):
        z, _ = _evaluate(a, g0, g1, z0, tau)
        g, d = guard(z, tau), slope(z)
        if g == 0.0:
            return tau
        if (g > 0) == (g_a > 0):
            lo = tau
        else:
            hi = tau
        step = tau - g / d if d != 0.0 else 0.5 * (lo + hi)
        if not lo < step < hi:
            step = 0.5 * (lo + hi)
        if abs(step - tau) <= tol:
            return step  # Newton has converged: within tol of the root
        if hi - lo <= tol:
            return 0.5 * (lo + hi)
        tau = step
    return 0.5 * (lo + hi)


@lru_cache(maxsize=16)
def _pieces_cached(problem: ContactProblem, u: tuple[float, ...]) -> _Pieces:
    return _build(problem, np.asarray(u, dtype=float))


def _pieces(problem: ContactProblem, u: NDArray[np.float64]) -> _Pieces:
    """The cached pieces of ``problem`` with the inputs ``u`` baked in."""
    key = tuple(np.asarray(u, float))
    try:
        return _pieces_cached(problem, key)
    except TypeError:  # an unhashable mesh model
        return _build(problem, np.asarray(u, dtype=float))


def _start(
    problem: ContactProblem, pieces: _Pieces, x0: NDArray[np.float64], n_steps: int
) -> tuple[NDArray[np.float64], NDArray[np.int8], NDArray[np.float64], int]:
    """What both propagators start from: the state and regime arrays with sample 0
    filled, the state and its regime (the one its deflection is in)."""
    law = problem.law
    e_vec, _ = _guard_rows(problem.model)
    states = np.empty((n_steps + 1, N_STATE))
    regimes = np.empty(n_steps + 1, dtype=np.int8)
    z = np.array(x0, dtype=float)
    regime = _regime_of(float(e_vec @ z - pieces.te0[0]), law.backlash)
    states[0], regimes[0] = z, regime
    return states, regimes, z, regime


def piece_te(
    law: ContactLaw, phase: NDArray[np.float64], mesh_frequency: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """e and its right derivative de/dt (m, m/s) at mesh phases."""
    phase = np.asarray(phase, dtype=float)
    if law.transmission_error is None:
        zero = np.zeros(phase.shape)
        return zero, zero
    d = 1e-7
    te = law.te(phase)
    return te, (law.te(phase + d) - te) * (mesh_frequency / d)


def contact_periodic_state(problem: ContactProblem, u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Elastic state at phase 0 on the periodic orbit of drive-side contact, the inputs
    ``u`` held.

    The orbit of the linear mesh with the transmission error's forcing: the orbit of
    the contact law too if it never leaves drive-side contact.
    """
    pieces = _pieces(problem, u)
    p, d = period_map(pieces.step_phi[DRIVE], pieces.step_drift[DRIVE])
    return periodic_fixed_point(p, d, problem.model, np.zeros(N_STATE))


def solve_contact_scipy(
    problem: ContactProblem,
    x0: NDArray[np.float64],
    n_steps: int,
    u: NDArray[np.float64],
    *,
    method: str,
    rtol: float,
    atol: float | NDArray[np.float64],
) -> ContactRun:
    """The reference: scipy ``solve_ivp`` over every piece, stopped by terminal events.

    The same piece grid, k and interpolated e as :func:`propagate_contact`; the guards
    are event functions with their crossing direction, so a restart on a level does not
    fire again; each switch restarts the integration from the event's state.
    """
    from scipy.integrate import solve_ivp

    pieces = _pieces(problem, u)
    e_vec, _ = _guard_rows(problem.model)
    a0, a1 = problem.model.state_matrix_parts
    backlash = problem.law.backlash
    h_sample = problem.sample_period
    states, regimes, z, regime = _start(problem, pieces, x0, n_steps)
    switches = _Events()
    events_t, events_r = switches.times, switches.regimes
    n_pieces = pieces.levels.size
    period_time = pieces.n_samples * h_sample
    n_periods = -(-n_steps // pieces.n_samples)
    starts = np.concatenate([[0.0], np.cumsum(pieces.durations)[:-1]])
    # The last piece of each sample interval: its end is sample (sample index + 1).
    last = np.r_[pieces.sample[1:] != pieces.sample[:-1], True]
    for m in range(n_periods):
        for i in range(n_pieces):
            n_end = m * pieces.n_samples + int(pieces.sample[i]) + 1
            if n_end > n_steps:
                break
            t_a = m * period_time + starts[i]
            t_end = t_a + pieces.durations[i]
            te0, rho = float(pieces.te0[i]), float(pieces.te_rate[i])
            cur = t_a
            while True:
                k = 0.0 if regime == GAP else float(pieces.levels[i])
                a = a0 + k * a1
                g0, g1 = pieces.g0[regime, i], pieces.g1[regime, i]
                events = []
                targets = []
                for level, direction, nxt in _thresholds(regime, backlash):

                    def ev(tt, y, level=level, te0=te0, rho=rho, t_a=t_a):
                        return float(e_vec @ y) - (te0 + rho * (tt - t_a)) - level

                    ev.terminal = True
                    ev.direction = direction
                    events.append(ev)
                    targets.append(nxt)

                def fun(tt, y, a=a, g0=g0, g1=g1, t_a=t_a):
                    return a @ y + g0 + g1 * (tt - t_a)

                sol = solve_ivp(
                    fun,
                    (cur, t_end),
                    z,
                    method=method,
                    events=events or None,
                    rtol=rtol,
                    atol=atol,
                    jac=lambda tt, y, a=a: a,
                )
                if not sol.success:
                    raise RuntimeError(f"solve_ivp ({method}) failed at {cur} s: {sol.message}")
                fired = [(float(te[0]), q) for q, te in enumerate(sol.t_events or []) if te.size]
                if not fired or min(fired)[0] >= t_end:
                    z = sol.y[:, -1]
                    break
                t_ev, q = min(fired)
                z = sol.y_events[q][0]
                events_t.append(t_ev)
                events_r.append((regime, targets[q]))
                regime = targets[q]
                cur = t_ev
            if last[i]:
                states[n_end], regimes[n_end] = z, regime
    return ContactRun.of(states, regimes, switches)


class ContactStepper:
    """One control period at a time under the contact law, with inputs chosen per step.

    For the environments: the full state (no rigid-motion offset) on the control grid of
    ``samples_per_mesh`` periods per mesh period, the torques u = (M1, M2) given at each
    step. A step that stays in drive-side contact costs one 12 x 12 product and the
    guard's screening; one that may cross is propagated piece by piece with its events
    located, as in :func:`propagate_contact`.
    """

    def __init__(self, problem: ContactProblem):
        self.problem = problem
        self.law = problem.law
        self.model = model = problem.model
        self.mesh_frequency = problem.mesh_frequency
        self.h = problem.sample_period
        self.pieces = _build(problem, np.zeros(2), b_in=model.input_matrix)
        self._guards = _Guards.of(problem)
        self._e, self._e_rate = self._guards.e_vec, self._guards.e_rate
        self._a0, self._a1 = model.state_matrix_parts
        p = self.pieces
        last = np.r_[p.first[1:] - 1, p.levels.size - 1]
        self.te_start = p.te0[p.first]
        self.rate_start = p.te_rate[p.first]
        self._te_end = p.te0[last] + p.te_rate[last] * p.durations[last]
        self._rate_end = p.te_rate[last]

    @property
    def n_phases(self) -> int:
        """Control periods in one period of the maps."""
        return self.pieces.n_samples

    def deflection(self, x: NDArray[np.float64], j: int) -> float:
        """s = delta - e at the start of control period j, m."""
        return float(self._e @ x) - float(self.te_start[j % self.n_phases])

    def regime_of(self, x: NDArray[np.float64], j: int) -> int:
        """The regime the deflection of state ``x`` at phase j is in."""
        return _regime_of(self.deflection(x, j), self.law.backlash)

    def force(self, x: NDArray[np.float64], regime: int, k: float, j: int) -> float:
        """The mesh force of state ``x`` at the start of phase j in ``regime``, N."""
        if regime == GAP:
            return 0.0
        j = j % self.n_phases
        s = float(self._e @ x) - float(self.te_start[j])
        ds = float(self._e_rate @ x) - float(self.rate_start[j])
        shift = self.law.backlash if regime == BACK else 0.0
        mu = self.model.params.mesh_damping_factor
        return k * (s + shift) + mu * k * ds

    def may_leave(
        self, x: NDArray[np.float64], x1: NDArray[np.float64], regime: int, j: int
    ) -> bool:
        """Whether the guards of ``regime`` may cross over control period j, from x to
        x1 (the regime's own step): their exact ends and the cubic Hermite between."""
        guards = _thresholds(regime, self.law.backlash)
        if not guards:
            return False
        j = j % self.pieces.n_samples
        s_a = float(self._e @ x) - self.te_start[j]
        d_a = float(self._e_rate @ x) - self.rate_start[j]
        s_b = float(self._e @ x1) - self._te_end[j]
        d_b = float(self._e_rate @ x1) - self._rate_end[j]
        return any(
            _may_cross(s_a - lv, d_a, s_b - lv, d_b, self.h) is not None for lv, _, _ in guards
        )

    def step(
        self, x: NDArray[np.float64], regime: int, j: int, u: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], int, int, int]:
        """(state, regime, switches, impacts) after control period j under torques u."""
        p = self.pieces
        j = j % p.n_samples
        x1 = p.step_phi[regime, j] @ x + p.step_drift[regime, j] + p.step_in[regime, j] @ u
        if not self.may_leave(x, x1, regime, j):
            return x1, regime, 0, 0
        lo = p.first[j]
        hi = p.first[j + 1] if j + 1 < p.n_samples else p.levels.size
        events = _Events()
        x1, regime = _piecewise(
            p,
            lo,
            hi,
            np.array(x, dtype=float),
            regime,
            0.0,
            self._guards,
            events,
            u=np.asarray(u, float),
        )
        impacts = sum(1 for a, _ in events.regimes if a == GAP)
        return x1, regime, len(events.regimes), impacts

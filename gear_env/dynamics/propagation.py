"""Exact piecewise-LTI propagation of the gearbox over a periodic sample grid.

Between two stiffness breakpoints the model is linear time-invariant with inputs held
constant (zero-order hold), so the state after a time h is exactly

    x(h) = Phi x(0) + Gamma u,   [[Phi, Gamma], [0, I]] = expm([[A, B], [0, 0]] h).

One mesh period is cut at every sample instant and every switching instant
(:meth:`MeshStiffness.piecewise_levels`); the maps of the pieces inside each sample
interval are composed into one map per sample interval. These ``samples_per_mesh`` maps
repeat every mesh period, so they are computed once (each distinct (k, h) pair costs one
matrix exponential) and reused for every period; the samples of all periods are then
expanded in one batched product (:func:`propagate`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm
from scipy.linalg.lapack import dgebal

from gear_env.model.gearbox import N_STATE, GearboxModel
from gear_env.stiffness.base import MeshStiffness
from gear_env.support.validation import InputError

__all__ = [
    "PeriodMaps",
    "compose_pieces",
    "period_maps",
    "periodic_fixed_point",
    "periodic_state",
    "piece_maps",
    "propagate",
    "zoh_map",
]

#: Piece levels closer than this fraction of the largest share one value and one map.
LEVEL_TOLERANCE = 1e-11
#: Period starts computed per batched product in :func:`propagate`.
_CHUNK = 32


def balanced_expm(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """expm(m) of a real square matrix, computed on its balanced form.

    Metres, radians and their rates differ by orders of magnitude: the matrix is
    balanced first (a diagonal similarity D^-1 m D by powers of 2, LAPACK's dgebal with
    scaling only) and the similarity undone after. Against Radau this cuts the error on
    y1 about fivefold. dgebal is called directly: it is what
    ``scipy.linalg.matrix_balance(m, permute=False, separate=True)`` calls, with the
    same result bit for bit (a test), at 5 us a call instead of 28 (matrices of 14 to 42
    rows; a reset computes some 30 of them).
    """
    if not np.all(np.isfinite(m)):
        raise ValueError("array must not contain infs or NaNs")
    balanced, _, _, scale, info = dgebal(m, scale=1, permute=0)
    if info < 0:
        raise ValueError(f"LAPACK dgebal: illegal value in argument {-info}")
    return expm(balanced) * (scale[:, None] / scale[None, :])


def zoh_map(
    a: NDArray[np.float64], b: NDArray[np.float64], h: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exact zero-order-hold discretisation of x' = A x + B u over a time ``h`` (s).

    Parameters
    ----------
    a : ndarray, shape (n, n)
        State matrix, 1/s.
    b : ndarray, shape (n, m)
        Input matrix.
    h : float
        Hold time, s.

    Returns
    -------
    phi : ndarray, shape (n, n)
        expm(A h).
    gamma : ndarray, shape (n, m)
        int_0^h expm(A s) ds B.
    """
    n, m = b.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a * h
    aug[:n, n:] = b * h
    e = balanced_expm(aug)
    return e[:n, :n], e[:n, n:]


@dataclass(frozen=True, eq=False)
class PeriodMaps:
    """Exact maps of one mesh period on a grid of ``samples_per_mesh`` samples.

    Attributes
    ----------
    mesh_frequency : float
        Hz.
    samples_per_mesh : int
        Sample intervals per mesh period; sample j is at phase j / samples_per_mesh.
    breaks : ndarray, shape (n_pieces + 1,)
        Piece boundaries in mesh periods (0 to ``period_meshes``).
    levels : ndarray, shape (n_pieces,)
        Mesh stiffness on each piece, N/m.
    piece_sample : ndarray of int, shape (n_pieces,)
        Sample interval holding each piece.
    piece_state, piece_input : ndarray, shapes (n_pieces, 12, 12), (n_pieces, 12, 2)
        Phi and Gamma of each piece (properties: built on first use from the distinct
        pieces, :attr:`distinct_state`, :attr:`distinct_input` and :attr:`piece_index`).
    sample_first, sample_group : ndarray of int
        The samples' groups of identical pieces (:func:`distinct_samples`).
    step_state, step_input : ndarray, shapes (spm, 12, 12), (spm, 12, 2)
        Phi and Gamma from sample j to sample j + 1 (inputs held over the interval).
    cum_state, cum_input, cum_offset : ndarray, shapes (spm + 1, 12, 12), (spm + 1, 12, 2),
        (spm + 1, 12, 12)
        From the period start to sample j: x_j = cum_state[j] x_0 + cum_input[j] u -
        cum_offset[j] v, for inputs u held and an offset v subtracted at every step
        (see :func:`propagate`); the last index is the whole period. ``cum_offset`` is
        None for maps built with ``offset=False``.
    period_meshes : int
        Mesh periods in one period of the maps (the mesh model's period: 1, or N1 with a
        faulted pinion tooth). Arrays indexed by sample have spm x period_meshes rows.
    lag_rate : float or None
        omega (1/s) of a first-order lag on the motor torque (``period_maps(lag_rate=)``),
        or None.
    lag_state, lag_input : ndarray or None, shapes (spm, 13, 13), (spm, 13, 3)
        With a lag: Phi and Gamma of [x; tau] from sample j to j + 1, tau the lagged
        motor torque (N m, tau' = omega (c - tau)), for the inputs (M1, M2, c) held over
        the interval. The 12-state maps above are their blocks (the same exponentials).
    """

    mesh_frequency: float
    samples_per_mesh: int
    breaks: NDArray[np.float64]
    levels: NDArray[np.float64]
    piece_sample: NDArray[np.int64]
    distinct_state: NDArray[np.float64]
    distinct_input: NDArray[np.float64]
    piece_index: NDArray[np.int64]
    sample_first: NDArray[np.int64]
    sample_group: NDArray[np.int64]
    step_state: NDArray[np.float64]
    step_input: NDArray[np.float64]
    cum_state: NDArray[np.float64]
    cum_input: NDArray[np.float64]
    cum_offset: NDArray[np.float64] | None
    period_meshes: int = 1
    lag_rate: float | None = None
    lag_state: NDArray[np.float64] | None = None
    lag_input: NDArray[np.float64] | None = None

    @cached_property
    def piece_state(self) -> NDArray[np.float64]:
        """Phi of every piece, (n_pieces, 12, 12)."""
        return self.distinct_state[self.piece_index]

    @cached_property
    def piece_input(self) -> NDArray[np.float64]:
        """Gamma of every piece, (n_pieces, 12, 2)."""
        return self.distinct_input[self.piece_index]

    @property
    def samples_per_period(self) -> int:
        """Samples in one period of the maps, samples_per_mesh x period_meshes."""
        return self.samples_per_mesh * self.period_meshes

    @property
    def sample_period(self) -> float:
        """Time between samples, s."""
        return 1.0 / (self.mesh_frequency * self.samples_per_mesh)


def _share_levels(levels: NDArray[np.float64]) -> NDArray[np.float64]:
    """Levels equal to LEVEL_TOLERANCE of the largest are given one value (the first's).

    Pieces that are equal in exact arithmetic (the healthy mesh periods of a faulted
    model, repeated levels of a smooth one) come out of the piece averages a few ulps
    apart; sharing one value lets them share one matrix exponential. The change is at
    most 1e-11 of k, far below the sampling error of a smooth model.
    """
    scale = float(np.abs(levels).max()) if levels.size else 1.0
    if scale == 0.0:
        return levels
    keys = np.round(levels / (scale * LEVEL_TOLERANCE))
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return levels[first][inverse.ravel()]


#: A group of pieces of one length with more distinct levels than this is interpolated.
INTERPOLATE_ABOVE = 16
#: Degree of the Chebyshev interpolation in k (Lobatto nodes: degree + 1 exponentials).
INTERPOLATION_DEGREE = 10


def piece_maps(
    state_matrix: Callable[[float], NDArray[np.float64]],
    b: NDArray[np.float64],
    levels: NDArray[np.float64],
    durations: NDArray[np.float64],
    lengths: NDArray[np.int64],
    interpolate: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Phi and Gamma of every piece: :func:`zoh_map` of ``state_matrix(k)`` over its duration.

    Pieces with the same (level, length) share one exponential. With ``interpolate``,
    the pieces of one length whose levels take more than :data:`INTERPOLATE_ABOVE`
    values are not exponentiated one by one: the maps are analytic in k, so they are
    computed at the :data:`INTERPOLATION_DEGREE` + 1 Chebyshev-Lobatto nodes of the
    levels' range and evaluated at each level by barycentric interpolation (Berrut and
    Trefethen, SIAM Review 2004). On the potential-energy stiffness the maps agree with
    the direct ones to 1.5e-12 of each column's largest entry from degree 4 to 10, the
    exponential's own rounding (a test checks 1e-10). The default is 10: a faulted
    env's periodic orbit, whose solve amplifies such rounding through the slow coupling
    mode, then differs from the simulator's by 1.1e-7 of the motor angle's range (4e-7
    at degree 6, 2e-8 at 12: rounding, not convergence).

    Parameters
    ----------
    state_matrix : callable
        k -> A(k), (n, n).
    b : ndarray, shape (n, m)
    levels, durations : ndarray, shape (n_pieces,)
        Stiffness (N/m) and duration (s) of each piece.
    lengths : ndarray of int, shape (n_pieces,)
        Integer keys of the durations (pieces of one key share a duration).
    """
    n, m = b.shape
    n_pieces = levels.size
    piece_state = np.empty((n_pieces, n, n))
    piece_input = np.empty((n_pieces, n, m))
    done = np.zeros(n_pieces, dtype=bool)
    if interpolate:
        for length in np.unique(lengths):
            group = np.flatnonzero(lengths == length)
            distinct = np.unique(levels[group])
            if distinct.size <= INTERPOLATE_ABOVE:
                continue
            lo, hi = float(distinct[0]), float(distinct[-1])
            deg = INTERPOLATION_DEGREE
            nodes = np.cos(np.pi * np.arange(deg + 1) / deg)
            h = float(durations[group[0]])
            maps = [
                zoh_map(state_matrix(0.5 * (lo + hi) + 0.5 * (hi - lo) * x), b, h) for x in nodes
            ]
            phis = np.array([mp[0] for mp in maps])
            gammas = np.array([mp[1] for mp in maps])
            weights = np.ones(deg + 1)
            weights[0] = weights[-1] = 0.5
            weights *= (-1.0) ** np.arange(deg + 1)
            x = (2.0 * levels[group] - (lo + hi)) / (hi - lo)
            diff = x[:, None] - nodes[None, :]
            exact = diff == 0.0
            diff[exact] = 1.0
            coef = weights / diff
            hit = exact.any(axis=1)
            coef[hit] = exact[hit].astype(float)
            coef /= coef.sum(axis=1, keepdims=True)
            piece_state[group] = (coef @ phis.reshape(deg + 1, -1)).reshape(-1, n, n)
            piece_input[group] = (coef @ gammas.reshape(deg + 1, -1)).reshape(-1, n, m)
            done[group] = True
    cache: dict[tuple[float, int], tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    for i in np.flatnonzero(~done):
        key = (float(levels[i]), int(lengths[i]))
        if key not in cache:
            cache[key] = zoh_map(state_matrix(float(levels[i])), b, float(durations[i]))
        piece_state[i], piece_input[i] = cache[key]
    return piece_state, piece_input


def compose_pieces(
    piece_state: NDArray[np.float64],
    piece_input: NDArray[np.float64],
    piece_sample: NDArray[np.int64],
    n_samples: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Compose the maps of the pieces inside each sample interval into one map per interval.

    Parameters
    ----------
    piece_state, piece_input : ndarray, shapes (n_pieces, n, n), (n_pieces, n, m)
        Phi and Gamma of each piece, in time order.
    piece_sample : ndarray of int, shape (n_pieces,)
        Sample interval holding each piece (non-decreasing).
    n_samples : int
        Sample intervals.

    Returns
    -------
    step_state, step_input : ndarray, shapes (n_samples, n, n), (n_samples, n, m)
        Phi and Gamma from sample j to sample j + 1 (inputs held over the interval).
    """
    bounds = np.searchsorted(piece_sample, np.arange(n_samples + 1))
    counts = np.diff(bounds)
    # All samples at once, piece by piece; a sample with fewer pieces than the most is
    # padded with identity maps at its end (exact: I x = x, x + 0 = x).
    first = bounds[:-1]
    phi, gamma = piece_state[first].copy(), piece_input[first].copy()
    for i in range(1, int(counts.max())):
        live = np.flatnonzero(counts > i)
        if live.size == n_samples:
            a = piece_state[first + i]
            phi = a @ phi
            gamma = a @ gamma + piece_input[first + i]
        else:
            a = piece_state[first[live] + i]
            phi[live] = a @ phi[live]
            gamma[live] = a @ gamma[live] + piece_input[first[live] + i]
    return phi, gamma


def distinct_samples(
    levels: NDArray[np.float64],
    lengths: NDArray[np.int64],
    piece_sample: NDArray[np.int64],
    n_samples: int,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Sample intervals with the same pieces (levels and lengths, in order), grouped.

    A faulted tooth changes the stiffness only while it meshes: the samples of the other
    mesh periods repeat those of the healthy period exactly (after
    :func:`_share_levels`), so their maps need computing once.

    Returns
    -------
    first : ndarray of int
        One sample of each group (the first), in sample order.
    group : ndarray of int, shape (n_samples,)
        Index into ``first`` of each sample's group.
    """
    bounds = np.searchsorted(piece_sample, np.arange(n_samples + 1))
    counts = np.diff(bounds)
    width = int(counts.max())
    position = np.arange(levels.size) - bounds[piece_sample]
    keys = np.full((n_samples, 2 * width), -1.0)
    keys[piece_sample, position] = levels
    keys[piece_sample, width + position] = lengths
    _, first, group = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return first[order], rank[group.ravel()]


def sample_maps(
    state_matrix: Callable[[float], NDArray[np.float64]],
    b: NDArray[np.float64],
    levels: NDArray[np.float64],
    durations: NDArray[np.float64],
    lengths: NDArray[np.int64],
    piece_sample: NDArray[np.int64],
    n_samples: int,
    interpolate: bool = False,
    groups: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None,
) -> tuple[NDArray[np.float64], ...]:
    """Per-sample maps of a piecewise-constant system: :func:`piece_maps` then
    :func:`compose_pieces`, each computed once per group of identical samples
    (:func:`distinct_samples`, or ``groups`` if given: the same pieces' groups, as
    :attr:`PeriodMaps.sample_first` and :attr:`PeriodMaps.sample_group` hold them).

    Returns
    -------
    step_state, step_input : ndarray, shapes (n_samples, n, n), (n_samples, n, m)
    distinct_state, distinct_input : ndarray
        The piece maps of the groups' first samples.
    piece_index : ndarray of int, shape (n_pieces,)
        Row of ``distinct_state`` holding each piece's maps.
    """
    if groups is None:
        groups = distinct_samples(levels, lengths, piece_sample, n_samples)
    first, group = groups
    if first.size == n_samples:  # nothing repeats (one mesh period): no regrouping
        piece_state, piece_input = piece_maps(
            state_matrix, b, levels, durations, lengths, interpolate
        )
        step_state, step_input = compose_pieces(piece_state, piece_input, piece_sample, n_samples)
        return step_state, step_input, piece_state, piece_input, np.arange(levels.size)
    bounds = np.searchsorted(piece_sample, np.arange(n_samples + 1))
    counts = np.diff(bounds)
    kept = np.concatenate([np.arange(bounds[j], bounds[j + 1]) for j in first])
    local_sample = np.repeat(np.arange(first.size), counts[first])
    distinct_state, distinct_input = piece_maps(
        state_matrix, b, levels[kept], durations[kept], lengths[kept], interpolate
    )
    step_state, step_input = compose_pieces(
        distinct_state, distinct_input, local_sample, first.size
    )
    # piece i of sample j sits where its counterpart sits in j's group's first sample
    offsets = np.concatenate([[0], np.cumsum(counts[first])[:-1]])
    position = np.arange(levels.size) - bounds[piece_sample]
    piece_index = offsets[group[piece_sample]] + position
    return step_state[group], step_input[group], distinct_state, distinct_input, piece_index


def cumulative_maps(
    step_state: NDArray[np.float64],
    step_input: NDArray[np.float64],
    block: int,
    offset: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]:
    """Maps from the period start to each sample j = 0..n: x_j = Psi_j x_0 + Upsilon_j u
    - Sigma_j v, for inputs u held and a constant offset v subtracted at every step.

    One mesh period (``block`` samples) is a sequential product. A longer period (a
    faulted tooth: N1 mesh periods) is computed by blocks of ``block`` samples: the
    partial products inside every block at once, then the blocks' ends in sequence, then
    every sample from its block's start (the same products, associated by blocks:
    equal to the sequential ones to rounding, 3e-15 of the largest entry in the test).
    With ``offset=False`` the offset maps are not computed (None): the other two are
    the same, bit for bit, as each is computed on its own.

    Returns
    -------
    cum_state, cum_input, cum_offset : ndarray, shapes (n + 1, s, s), (n + 1, s, m),
        (n + 1, s, s)
    """
    n, s = step_state.shape[:2]
    m = step_input.shape[2]
    eye = np.eye(s)
    cum_state = np.empty((n + 1, s, s))
    cum_input = np.empty((n + 1, s, m))
    cum_offset = np.empty((n + 1, s, s)) if offset else None
    if n <= block or n % block:
        cum_state[0], cum_input[0] = eye, 0.0
        for j in range(n):
            cum_state[j + 1] = step_state[j] @ cum_state[j]
            cum_input[j + 1] = step_state[j] @ cum_input[j] + step_input[j]
        if cum_offset is not None:
            cum_offset[0] = 0.0
            for j in range(n):
                cum_offset[j + 1] = step_state[j] @ cum_offset[j] + eye
        return cum_state, cum_input, cum_offset
    nb = n // block
    phi = step_state.reshape(nb, block, s, s)
    gam = step_input.reshape(nb, block, s, m)
    part_s = np.empty((nb, block + 1, s, s))
    part_i = np.empty((nb, block + 1, s, m))
    part_s[:, 0], part_i[:, 0] = eye, 0.0
    for j in range(block):
        part_s[:, j + 1] = phi[:, j] @ part_s[:, j]
        part_i[:, j + 1] = phi[:, j] @ part_i[:, j] + gam[:, j]
    start_s = np.empty((nb + 1, s, s))
    start_i = np.empty((nb + 1, s, m))
    start_s[0], start_i[0] = eye, 0.0
    for c in range(nb):
        end = part_s[c, block]
        start_s[c + 1] = end @ start_s[c]
        start_i[c + 1] = end @ start_i[c] + part_i[c, block]
    inner = part_s[:, :block]
    cum_state[:n] = (inner @ start_s[:nb, None]).reshape(n, s, s)
    cum_input[:n] = (inner @ start_i[:nb, None] + part_i[:, :block]).reshape(n, s, m)
    cum_state[n], cum_input[n] = start_s[nb], start_i[nb]
    if cum_offset is not None:
        part_o = np.empty((nb, block + 1, s, s))
        part_o[:, 0] = 0.0
        for j in range(block):
            part_o[:, j + 1] = phi[:, j] @ part_o[:, j] + eye
        start_o = np.empty((nb + 1, s, s))
        start_o[0] = 0.0
        for c in range(nb):
            start_o[c + 1] = part_s[c, block] @ start_o[c] + part_o[c, block]
        cum_offset[:n] = (inner @ start_o[:nb, None] + part_o[:, :block]).reshape(n, s, s)
        cum_offset[n] = start_o[nb]
    return cum_state, cum_input, cum_offset


@lru_cache(maxsize=256)
def period_maps(
    model: GearboxModel,
    mesh: MeshStiffness,
    mesh_frequency: float,
    samples_per_mesh: int,
    substeps: int = 1,
    interpolate: bool = False,
    offset: bool = True,
    lag_rate: float | None = None,
) -> PeriodMaps:
    """Build (and cache) the exact maps of one period of the mesh model.

    Parameters
    ----------
    model : GearboxModel
    mesh : MeshStiffness
    mesh_frequency : float
        Hz, > 0.
    samples_per_mesh : int
        Samples per mesh period, >= 1.
    substeps : int
        Equal sub-intervals per sample interval (only a smooth mesh model needs more
        than one: each sub-interval carries the mean stiffness over it).
    interpolate : bool
        Interpolate the piece maps of many distinct levels in k (:func:`piece_maps`):
        the same maps to the exponential's own rounding, an order of magnitude faster
        for a smooth or faulted mesh model (the environments' resets).
    offset : bool
        Build ``cum_offset`` (only :func:`propagate` with an ``offset`` needs it; the
        environments do not).
    lag_rate : float, optional
        omega = 2 pi f_c (1/s) of a first-order lag between a torque command c and the
        motor (the motor drive's current loop): the exponentials are those of the
        13-state system [x; tau], x' = A(k) x + B (M1 + tau, M2), tau' = omega (c - tau),
        with the inputs (M1, M2, c) held; the maps of x alone are its blocks, so one
        exponential per piece gives both (``lag_state``, ``lag_input``). They equal the
        12-state system's own to the exponential's rounding.

    Returns
    -------
    PeriodMaps
    """
    spm = int(samples_per_mesh)
    breaks, levels = mesh.piecewise_levels(spm, substeps)
    levels = _share_levels(levels)
    mids = 0.5 * (breaks[:-1] + breaks[1:])
    n_samples = spm * mesh.period
    piece_sample = np.minimum((mids * spm).astype(np.int64), n_samples - 1)
    durations = np.diff(breaks) / mesh_frequency
    b = model.input_matrix
    state_matrix = model.state_matrix
    if lag_rate is not None:
        rate = float(lag_rate)
        if not (math.isfinite(rate) and rate > 0.0):
            raise InputError(f"lag_rate must be a positive finite number, got {lag_rate!r}")
        state_matrix, b = _lagged_system(model, rate)
    # Equal pieces differ in the last bits of their length: key on 1e-12 of a period.
    lengths = np.round(np.diff(breaks) * 1e12).astype(np.int64)
    if mesh.period > 1:
        groups = distinct_samples(levels, lengths, piece_sample, n_samples)
    else:  # one mesh period: its samples do not repeat
        groups = (np.arange(n_samples), np.arange(n_samples))
    step_state, step_input, distinct_state, distinct_input, piece_index = sample_maps(
        state_matrix,
        b,
        levels,
        durations,
        lengths,
        piece_sample,
        n_samples,
        interpolate,
        groups,
    )
    lag_state = lag_input = None
    if lag_rate is not None:  # the plant's own maps are the blocks of x
        lag_state, lag_input = step_state, step_input
        step_state = np.ascontiguousarray(lag_state[:, :N_STATE, :N_STATE])
        step_input = np.ascontiguousarray(lag_input[:, :N_STATE, :2])
        distinct_state = distinct_state[:, :N_STATE, :N_STATE]  # views: only piece_state
        distinct_input = distinct_input[:, :N_STATE, :2]  # reads them
    cum_state, cum_input, cum_offset = cumulative_maps(step_state, step_input, spm, offset)
    arrays = dict(
        breaks=breaks,
        levels=levels,
        piece_sample=piece_sample,
        distinct_state=distinct_state,
        distinct_input=distinct_input,
        piece_index=piece_index,
        sample_first=groups[0],
        sample_group=groups[1],
        step_state=step_state,
        step_input=step_input,
        cum_state=cum_state,
        cum_input=cum_input,
        cum_offset=cum_offset,
        lag_state=lag_state,
        lag_input=lag_input,
    )
    for arr in arrays.values():
        if arr is not None:
            arr.setflags(write=False)
    return PeriodMaps(
        mesh_frequency=float(mesh_frequency),
        samples_per_mesh=spm,
        period_meshes=int(mesh.period),
        lag_rate=None if lag_rate is None else float(lag_rate),
        **arrays,
    )


def _lagged_system(
    model: GearboxModel, rate: float
) -> tuple[Callable[[float], NDArray[np.float64]], NDArray[np.float64]]:
    """k -> A of [x; tau] (13 x 13) and its input matrix for (M1, M2, c) (13 x 3)."""
    n = N_STATE + 1
    b = model.input_matrix  # (12, 2): motor and load torque
    b_lag = np.zeros((n, 3))
    b_lag[:N_STATE, :2] = b
    b_lag[N_STATE, 2] = rate  # tau' = rate (c - tau)

    def state_matrix(k: float) -> NDArray[np.float64]:
        a = np.zeros((n, n))
        a[:N_STATE, :N_STATE] = model.state_matrix(k)
        a[:N_STATE, N_STATE] = b[:, 0]  # tau adds to the motor torque
        a[N_STATE, N_STATE] = -rate
        return a

    return state_matrix, b_lag


def propagate(
    maps: PeriodMaps,
    x0: ArrayLike,
    n_steps: int,
    u: ArrayLike,
    offset: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """States at samples 0..n_steps from ``x0`` at phase 0 under constant inputs ``u``.

    Parameters
    ----------
    maps : PeriodMaps
    x0 : array_like, shape (12,)
        State at t = 0 (the start of a mesh period).
    n_steps : int
        Number of sample intervals to advance.
    u : array_like, shape (2,)
        (M1, M2), N m, held constant.
    offset : array_like, shape (12,), optional
        Subtracted from every step: propagating x - x_r(t) instead of x, where x_r is an
        exact solution with x_r(0) = 0 and offset = x_r(one sample) (for example the
        rigid rotation of an unbalanced train, which would otherwise grow without bound
        and swamp the elastic motion in rounding).

    Returns
    -------
    ndarray, shape (n_steps + 1, 12)
    """
    spm = maps.samples_per_period
    u = np.asarray(u, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    cum_state = maps.cum_state
    cum_drift = maps.cum_input @ u  # (spm + 1, 12)
    if offset is not None:
        if maps.cum_offset is None:
            raise InputError(
                "these maps were built without their offset maps (period_maps(offset=False)):"
                " build them with offset=True to propagate with an offset"
            )
        cum_drift = cum_drift - maps.cum_offset @ np.asarray(offset, dtype=float)
    period_state, period_drift = cum_state[spm], cum_drift[spm]
    n_periods = -(-int(n_steps) // spm)
    # Period starts by chunks: X[n0 + m] = P^m X[n0] + s_m, m = 0.._CHUNK.
    chunk = min(_CHUNK, max(n_periods, 1))
    powers = np.empty((chunk + 1, N_STATE, N_STATE))
    offsets = np.empty((chunk + 1, N_STATE))
    powers[0], offsets[0] = np.eye(N_STATE), 0.0
    for m in range(chunk):
        powers[m + 1] = period_state @ powers[m]
        offsets[m + 1] = period_state @ offsets[m] + period_drift
    starts = np.empty((n_periods + 1, N_STATE))
    starts[0] = x0
    n = 0
    while n < n_periods:
        m = min(chunk, n_periods - n)
        starts[n + 1 : n + m + 1] = powers[1 : m + 1] @ starts[n] + offsets[1 : m + 1]
        n += m
    # All samples of all periods: S[n, j] = Psi_j X_n + psi_j.
    # One BLAS product: (n, 12) @ (12, spm 12), row j 12 + a of the stack being Psi_j[a].
    stacked = cum_state[:spm].reshape(spm * N_STATE, N_STATE)
    out = np.empty((n_periods * spm + 1, N_STATE))
    samples = out[:-1].reshape(n_periods, spm * N_STATE)
    np.matmul(starts[:n_periods], stacked.T, out=samples)
    samples += cum_drift[:spm].reshape(-1)
    out[-1] = starts[n_periods]
    return out[: int(n_steps) + 1]


def periodic_fixed_point(
    period_state: NDArray[np.float64],
    period_drift: NDArray[np.float64],
    model: GearboxModel,
    rigid_end: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Start z of a periodic orbit of x(T) = P x(0) + p, up to a known rigid motion.

    Solves (I - P) z = p - x_r(T) with the gauge r^T M q = 0 (P has the rigid rotation
    (r, 0) as a fixed vector), by least squares on the 13 equations with rows and
    columns scaled so that metres, radians and rates weigh alike, and checks the
    residual.

    Parameters
    ----------
    period_state, period_drift : ndarray, shapes (12, 12), (12,)
        P and p of one period.
    model : GearboxModel
    rigid_end : ndarray, shape (12,)
        x_r(T), the rigid part of the motion over one period (zero for balanced
        torques).
    """
    r = model.rigid_body_mode
    system = np.vstack(
        [np.eye(N_STATE) - period_state, np.concatenate([model.mass_matrix @ r, 0 * r])]
    )
    rhs = np.concatenate([period_drift - rigid_end, [0.0]])
    col = np.abs(system).max(axis=0)
    col[col == 0.0] = 1.0
    row = np.abs(system / col).max(axis=1)
    row[row == 0.0] = 1.0
    z, *_ = np.linalg.lstsq(system / col / row[:, None], rhs / row, rcond=None)
    z = z / col
    residual = np.abs(system @ z - rhs).max()
    # Rounding in P grows with the number of composed maps (608 samples of 8 pieces for a
    # pinion revolution reach ~4e-8); an inconsistent system leaves a residual of order one.
    if not residual <= 1e-6 * max(np.abs(rhs).max(), np.abs(system @ z).max(), 1e-300):
        raise RuntimeError(f"no periodic orbit found (residual {residual:.3e})")
    return z


def periodic_state(maps: PeriodMaps, model: GearboxModel, u: ArrayLike) -> NDArray[np.float64]:
    """State at phase 0 on the periodic steady-state orbit under constant inputs ``u``.

    The elastic motion is T-periodic (T = period_meshes / f_mesh); the rigid part of the
    motion is :meth:`GearboxModel.rigid_body_motion`, zero at t = 0. With the period map
    x(T) = P x(0) + p the orbit's start is :func:`periodic_fixed_point`.

    Returns
    -------
    ndarray, shape (12,)
        Initial state whose motion, propagated with ``u``, is periodic in every elastic
        coordinate (twists, lateral motions, mesh deflection and their rates); with
        ``propagate(..., offset=x_rigid(one sample))`` the propagated states are periodic.
    """
    u = np.asarray(u, dtype=float)
    rigid_end = model.rigid_body_motion(maps.period_meshes / maps.mesh_frequency, u)
    return periodic_fixed_point(maps.cum_state[-1], maps.cum_input[-1] @ u, model, rigid_end)

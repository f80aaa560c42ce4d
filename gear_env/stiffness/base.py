"""The interface of every mesh-stiffness model: k(phase), one mesh period = one unit.

The phase is t f_mesh (mesh periods since the origin); its origin is the start of the
zone with the larger number of tooth pairs in contact (the paper's eq. 17). A model is a
frozen dataclass derived from :class:`MeshStiffness`; it is registered by name in
:mod:`gear_env.stiffness.registry`, which is how the simulator, the environments and the
study find it. The models: :mod:`gear_env.stiffness.rectangular` (the paper's eqs. 17-18)
and :mod:`gear_env.stiffness.potential_energy` (from the tooth geometry).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gear_env.support.validation import InputError, real_number

__all__ = ["PHASE_TOLERANCE", "MeshStiffness"]

#: Breakpoints closer than this (in mesh periods) are merged: 1e-12 T is ~1e-15 s at 1 kHz.
PHASE_TOLERANCE = 1e-12


@dataclass(frozen=True)
class MeshStiffness(ABC):
    """Base class of periodic mesh-stiffness models.

    Parameters
    ----------
    k_min, k_max : float
        The model's characteristic low and high stiffness, N/m (the paper's single- and
        double-pair levels; the extremes of a model computed from the geometry).
    contact_ratio : float
        Contact ratio eps >= 1 the model stands for.

    Notes
    -----
    A model implements :meth:`at_phase`, :meth:`integral`, :attr:`switching_phases` and
    :meth:`fourier_coefficients`; it may override :attr:`period` (mesh periods after
    which k repeats), :attr:`mean`, :meth:`extremes`, :attr:`piecewise_constant` and
    :attr:`default_substeps`.
    """

    k_min: float
    k_max: float
    contact_ratio: float

    #: True when k is exactly piecewise constant between :attr:`switching_phases`.
    piecewise_constant = False
    #: Sub-intervals per sample interval the exact simulator uses by default.
    default_substeps = 1

    def __post_init__(self) -> None:
        k_min = real_number("k_min", self.k_min)
        if k_min <= 0.0:
            raise InputError(f"k_min must be positive, got {self.k_min!r}")
        if real_number("k_max", self.k_max) < k_min:
            raise InputError(f"k_max must be at least k_min ({k_min!r}), got {self.k_max!r}")
        if real_number("contact_ratio", self.contact_ratio) < 1.0:
            raise InputError(f"contact_ratio must be at least 1, got {self.contact_ratio!r}")

    # -------------------------------------------------------------- derived scalars
    @property
    def period(self) -> int:
        """Mesh periods after which k repeats (1; N1 for a faulted pinion tooth)."""
        return 1

    def describe(self) -> dict:
        """JSON-ready description of the model (saved with a run)."""
        return {"model": type(self).__name__, **vars(self)}

    @property
    def mean(self) -> float:
        """Mean stiffness over a period, N/m."""
        return float(self.integral(float(self.period)) / self.period)

    @abstractmethod
    def fourier_coefficients(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Cosine and sine coefficients a_i, b_i of mesh harmonics i = 1..n, N/m."""

    def harmonic_amplitudes(self, n: int) -> NDArray[np.float64]:
        """Amplitudes of harmonics 1..n of k, N/m.

        For the rectangular wave: 2 dk |sin(i pi eps)| / (i pi); zero at integer eps.
        """
        a, b = self.fourier_coefficients(n)
        return np.hypot(a, b)

    def extremes(self) -> tuple[float, float]:
        """Minimum and maximum of k over a mesh period, N/m.

        Generic: the best of a 4096-point grid over each mesh period, refined by bounded
        scalar minimisation (to ~1e-10 of the swing). Models override it with exact values.
        """
        from scipy.optimize import minimize_scalar

        grid = np.arange(4096) / 4096
        values = self.at_phase(grid)
        out = []
        for sign in (1.0, -1.0):
            i = int(np.argmin(sign * values))
            res = minimize_scalar(
                lambda s, sign=sign: sign * float(self.at_phase(s)),
                bounds=(grid[i] - 1 / 4096, grid[i] + 1 / 4096),
                method="bounded",
                options={"xatol": 1e-12},
            )
            out.append(min(sign * values[i], res.fun) * sign)
        return float(out[0]), float(out[1])

    # -------------------------------------------------------------- evaluation
    @abstractmethod
    def at_phase(self, phase: ArrayLike) -> NDArray[np.float64]:
        """k at the given phase(s) (mesh periods, any real), N/m."""

    @abstractmethod
    def integral(self, phase: ArrayLike) -> NDArray[np.float64]:
        """Antiderivative int_0^phase k(s) ds, N/m x mesh periods."""

    @property
    @abstractmethod
    def switching_phases(self) -> NDArray[np.float64]:
        """Phases in [0, period) where k jumps (empty for a smooth model)."""

    def at_time(self, t: ArrayLike, mesh_frequency: float) -> NDArray[np.float64]:
        """k at time(s) ``t`` (s) for a mesh frequency in Hz, N/m."""
        return self.at_phase(np.asarray(t, dtype=float) * mesh_frequency)

    def average(self, phase_start: ArrayLike, phase_end: ArrayLike) -> NDArray[np.float64]:
        """Mean of k over [phase_start, phase_end] (vectorised), N/m."""
        p0 = np.asarray(phase_start, dtype=float)
        p1 = np.asarray(phase_end, dtype=float)
        return (self.integral(p1) - self.integral(p0)) / (p1 - p0)

    def switching_times(self, mesh_frequency: float, duration: float) -> NDArray[np.float64]:
        """Switching instants in [0, duration], s."""
        sw = self.switching_phases
        if sw.size == 0:
            return np.empty(0)
        n = math.ceil(duration * mesh_frequency / self.period) + 1
        t = (np.arange(n)[:, None] * self.period + sw[None, :]).ravel() / mesh_frequency
        return t[t <= duration * (1.0 + 1e-15)]

    def piecewise_levels(
        self, samples_per_mesh: int, substeps: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Piecewise-constant representation over one period of k (:attr:`period`).

        The period is cut at every sample phase j / samples_per_mesh, at
        ``substeps`` equal parts of each sample interval and at every switching phase.
        Each piece gets the exact value of a piecewise-constant model, or the mean of a
        smooth one over the piece (second-order accurate in the piece length).

        Returns
        -------
        breaks : ndarray, shape (n + 1,)
            Piece boundaries in mesh periods, from 0 to :attr:`period`.
        levels : ndarray, shape (n,)
            Stiffness on each piece, N/m.
        """
        n_grid = int(samples_per_mesh) * int(substeps)
        grid = np.arange(n_grid * self.period + 1) / n_grid
        breaks = np.union1d(grid, self.switching_phases)
        keep = np.concatenate([[True], np.diff(breaks) > PHASE_TOLERANCE])
        # Merge a switch that lies within tolerance of a grid point into the grid point.
        breaks = breaks[keep]
        breaks[-1] = float(self.period)
        if self.piecewise_constant:
            levels = self.at_phase(0.5 * (breaks[:-1] + breaks[1:]))
        else:
            levels = self.average(breaks[:-1], breaks[1:])
        return breaks, levels

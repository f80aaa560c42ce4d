"""Time-varying mesh stiffness models k(phase), one mesh period = one unit of phase.

The phase is t f_mesh (mesh periods since the origin); its origin is the start of the
zone with the larger number of tooth pairs in contact (the seed's eq. 17).

Models
------
RectangularMeshStiffness
    Eq. 17 generalised to any eps >= 1: n(phase) = ceil(eps) pairs for the first
    frac(eps) of each period, floor(eps) for the rest, k = k_min + (n - 1) dk.
FourierMeshStiffness
    Eq. 18: the rectangular wave truncated to ``n_harmonics`` harmonics.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gear_env.params import GearboxParams
from gear_env.validation import InputError, real_number

__all__ = [
    "DEFAULT_N_HARMONICS",
    "MESH_KINDS",
    "FourierMeshStiffness",
    "MeshStiffness",
    "RectangularMeshStiffness",
    "mesh_stiffness_model",
]

#: Harmonics kept by the Fourier model when none are given (the seed does not say).
DEFAULT_N_HARMONICS = 20
#: Most harmonics the Fourier model takes (see FourierMeshStiffness).
MAX_HARMONICS = 10_000
#: Breakpoints closer than this (in mesh periods) are merged: 1e-12 T is ~1e-15 s at 1 kHz.
PHASE_TOLERANCE = 1e-12


def _check_common(k_min: float, k_max: float, contact_ratio: float) -> None:
    for name, value in (("k_min", k_min), ("k_max", k_max), ("contact_ratio", contact_ratio)):
        if (
            isinstance(value, bool)
            or not isinstance(value, numbers.Real)
            or not math.isfinite(value)
        ):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if k_min <= 0.0:
        raise ValueError(f"k_min must be positive, got {k_min!r}")
    if k_max < k_min:
        raise ValueError(f"k_max must be at least k_min ({k_min!r}), got {k_max!r}")
    if contact_ratio < 1.0:
        raise ValueError(f"contact_ratio must be at least 1, got {contact_ratio!r}")


@dataclass(frozen=True)
class MeshStiffness(ABC):
    """Base class of periodic mesh-stiffness models.

    Parameters
    ----------
    k_min : float
        Single-pair stiffness, N/m.
    k_max : float
        Double-pair stiffness, N/m (dk = k_max - k_min is the stiffness a pair adds).
    contact_ratio : float
        Contact ratio eps >= 1.
    """

    k_min: float
    k_max: float
    contact_ratio: float

    #: True when k is exactly piecewise constant between :attr:`switching_phases`.
    piecewise_constant = False
    #: Sub-intervals per sample interval the exact simulator uses by default.
    default_substeps = 1

    def __post_init__(self) -> None:
        _check_common(self.k_min, self.k_max, self.contact_ratio)

    # -------------------------------------------------------------- derived scalars
    @property
    def period(self) -> int:
        """Mesh periods after which k repeats (1; N1 for a faulted pinion tooth)."""
        return 1

    def describe(self) -> dict:
        """JSON-ready description of the model (saved with a run)."""
        return {"model": type(self).__name__, **vars(self)}

    @property
    def delta_k(self) -> float:
        """Stiffness added by one more pair in contact, k_max - k_min, N/m."""
        return self.k_max - self.k_min

    @property
    def fraction(self) -> float:
        """frac(eps): fraction of a mesh period with ceil(eps) pairs in contact."""
        return self.contact_ratio - math.floor(self.contact_ratio)

    @property
    def mean(self) -> float:
        """Mean stiffness over a mesh period, k_m = k_min + (eps - 1) dk, N/m."""
        return self.k_min + (self.contact_ratio - 1.0) * self.delta_k

    @property
    def levels(self) -> tuple[float, float]:
        """Stiffness with ceil(eps) and with floor(eps) pairs in contact, N/m."""
        low = self.k_min + (math.floor(self.contact_ratio) - 1.0) * self.delta_k
        return low + (self.delta_k if self.fraction > 0.0 else 0.0), low

    def fourier_coefficients(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Cosine and sine coefficients a_i, b_i (i = 1..n) of the rectangular wave, N/m.

        k(phase) = k_m + sum_i a_i cos(2 pi i phase) + b_i sin(2 pi i phase), with
        a_i = dk sin(2 pi i f) / (pi i), b_i = dk (1 - cos(2 pi i f)) / (pi i), f = frac(eps).
        """
        i = np.arange(1, int(n) + 1, dtype=float)
        arg = 2.0 * np.pi * i * self.fraction
        a = self.delta_k * np.sin(arg) / (np.pi * i)
        b = self.delta_k * (1.0 - np.cos(arg)) / (np.pi * i)
        return a, b

    def harmonic_amplitudes(self, n: int) -> NDArray[np.float64]:
        """Amplitudes of harmonics 1..n of k, N/m.

        For the rectangular wave: 2 dk |sin(i pi eps)| / (i pi); zero at integer eps.
        """
        a, b = self.fourier_coefficients(n)
        return np.hypot(a, b)

    def extremes(self) -> tuple[float, float]:
        """Minimum and maximum of k over a mesh period, N/m.

        Exact levels for a piecewise-constant model; for a smooth one, the best of a
        4096-point grid refined by bounded scalar minimisation (to ~1e-10 of dk).
        """
        if self.piecewise_constant:
            levels = self.at_phase(np.array([0.0, max(self.fraction, 0.5)]))
            return float(levels.min()), float(levels.max())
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


@dataclass(frozen=True)
class RectangularMeshStiffness(MeshStiffness):
    """Rectangular-wave mesh stiffness (eq. 17, generalised to any eps >= 1).

    k = k_min + (ceil(eps) - 1) dk for phase in [0, frac(eps)), k_min + (floor(eps) - 1) dk
    on [frac(eps), 1); right-continuous at the jumps. Constant at integer eps.

    Examples
    --------
    >>> k = RectangularMeshStiffness(5e8, 1e9, 1.6)
    >>> k.at_phase([0.0, 0.59, 0.61]).tolist()
    [1000000000.0, 1000000000.0, 500000000.0]
    >>> k.mean
    800000000.0
    """

    piecewise_constant = True

    def at_phase(self, phase: ArrayLike) -> NDArray[np.float64]:
        frac_phase = np.mod(np.asarray(phase, dtype=float), 1.0)
        high, low = self.levels
        return np.where(frac_phase < self.fraction, high, low)

    def integral(self, phase: ArrayLike) -> NDArray[np.float64]:
        p = np.asarray(phase, dtype=float)
        whole = np.floor(p)
        rest = p - whole
        high, low = self.levels
        return whole * self.mean + low * rest + (high - low) * np.minimum(rest, self.fraction)

    @property
    def switching_phases(self) -> NDArray[np.float64]:
        if self.fraction == 0.0:
            return np.empty(0)
        return np.array([0.0, self.fraction])


@dataclass(frozen=True)
class FourierMeshStiffness(MeshStiffness):
    """Truncated Fourier series of the rectangular wave (eq. 18).

    Parameters
    ----------
    n_harmonics : int
        Number of harmonics kept, >= 1.

    Notes
    -----
    Eq. 18 is written with (eps - 1); with frac(eps) it is the same series for every
    eps and the series of the generalised rectangular wave.
    """

    n_harmonics: int = DEFAULT_N_HARMONICS
    default_substeps = 16

    def __post_init__(self) -> None:
        super().__post_init__()
        n = self.n_harmonics
        if (
            isinstance(n, bool)
            or not isinstance(n, numbers.Integral)
            or not 1 <= n <= MAX_HARMONICS
        ):
            raise InputError(
                f"n_harmonics must be an integer in [1, {MAX_HARMONICS}], got {n!r} (harmonic "
                f"{MAX_HARMONICS} of a 200 Hz mesh is 2 MHz, three decades above the model's "
                "highest natural frequency)"
            )

    def _series(self, phase: ArrayLike, integrate: bool) -> NDArray[np.float64]:
        p = np.asarray(phase, dtype=float)
        a, b = self.fourier_coefficients(self.n_harmonics)
        i = np.arange(1, self.n_harmonics + 1, dtype=float)
        flat = p.reshape(-1)
        out = np.empty(flat.size)
        # Chunks of phases keep the (phases x harmonics) temporaries near 16 MB.
        chunk = max(1, 2**21 // self.n_harmonics)
        for start in range(0, flat.size, chunk):
            arg = 2.0 * np.pi * np.multiply.outer(flat[start : start + chunk], i)
            if integrate:
                w = 2.0 * np.pi * i
                terms = np.sin(arg) * (a / w) + (1.0 - np.cos(arg)) * (b / w)
                out[start : start + chunk] = self.mean * flat[start : start + chunk] + terms.sum(
                    -1
                )
            else:
                out[start : start + chunk] = self.mean + (np.cos(arg) * a + np.sin(arg) * b).sum(
                    -1
                )
        return out.reshape(p.shape)

    def at_phase(self, phase: ArrayLike) -> NDArray[np.float64]:
        return self._series(phase, integrate=False)

    def integral(self, phase: ArrayLike) -> NDArray[np.float64]:
        return self._series(phase, integrate=True)

    @property
    def switching_phases(self) -> NDArray[np.float64]:
        return np.empty(0)


MeshKind = Literal["rectangular", "fourier", "potential_energy"]
#: Names accepted by :func:`mesh_stiffness_model`.
MESH_KINDS: tuple[str, ...] = ("rectangular", "fourier", "potential_energy")


def mesh_stiffness_model(
    params: GearboxParams,
    contact_ratio: float,
    kind: MeshKind = "rectangular",
    n_harmonics: int = DEFAULT_N_HARMONICS,
    fault: object | None = None,
) -> MeshStiffness:
    """Mesh-stiffness model of the given kind.

    Parameters
    ----------
    params : GearboxParams
        Source of k_min and k_max (the seed's formula), or of the geometry and material
        for ``"potential_energy"``.
    contact_ratio : float
        1 <= eps <= :func:`gear_env.geometry.contact_ratio_limit` (3.88 for the seed's
        pair: no path of contact is longer than the line of action between the base
        circles). The potential-energy model takes eps from the geometry: a different
        value is an error (change the addenda instead, :func:`addendum_for_contact_ratio`).
    kind : {"rectangular", "fourier", "potential_energy"}
        Eq. 17 (generalised), its truncated series (eq. 18), or the stiffness computed
        from the tooth geometry (:func:`gear_env.potential_energy.potential_energy_mesh`).
    n_harmonics : int
        Harmonics of the Fourier model.
    fault : RootCrack or Spall, optional
        Pinion tooth fault; potential-energy model only.
    """
    from gear_env.geometry import contact_ratio_limit

    if not isinstance(params, GearboxParams):
        raise InputError(f"params must be a GearboxParams, got {type(params).__name__}")
    if kind not in MESH_KINDS:
        raise InputError(f"mesh must be one of {', '.join(MESH_KINDS)}, got {kind!r}")
    contact_ratio = real_number(
        "contact_ratio", contact_ratio, low=1.0, high=round(contact_ratio_limit(params), 4)
    )
    if fault is not None and kind != "potential_energy":
        raise ValueError(f"a tooth fault needs mesh='potential_energy', got mesh={kind!r}")
    if kind == "potential_energy":
        from gear_env.geometry import contact_ratio as geometric_contact_ratio
        from gear_env.potential_energy import potential_energy_mesh

        eps = geometric_contact_ratio(params)
        if abs(float(contact_ratio) - eps) > 1e-9:
            raise ValueError(
                f"mesh='potential_energy' takes the contact ratio from the geometry "
                f"({eps:.6f}); got contact_ratio={contact_ratio!r}. Change the addenda "
                "(gear_env.addendum_for_contact_ratio) to change it"
            )
        return potential_energy_mesh(params, fault)
    if kind == "rectangular":
        return RectangularMeshStiffness(params.k_min, params.k_max, contact_ratio)
    return FourierMeshStiffness(params.k_min, params.k_max, contact_ratio, n_harmonics=n_harmonics)

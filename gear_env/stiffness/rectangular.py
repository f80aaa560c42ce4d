"""The paper's mesh stiffness: the rectangular wave (eq. 17) and its Fourier series (eq. 18).

RectangularMeshStiffness
    Eq. 17 generalised to any eps >= 1: n(phase) = ceil(eps) pairs for the first
    frac(eps) of each period, floor(eps) for the rest, k = k_min + (n - 1) dk.
FourierMeshStiffness
    Eq. 18: the rectangular wave truncated to ``n_harmonics`` harmonics.

Both take k_min and k_max from the paper's formula (:class:`GearboxParams`) and the
contact ratio apart from the geometry (the paper varies eps with the levels fixed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gear_env.model.geometry import check_contact_ratio
from gear_env.model.geometry import contact_ratio as geometric_contact_ratio
from gear_env.model.params import GearboxParams
from gear_env.stiffness.base import MeshStiffness
from gear_env.support.validation import InputError

__all__ = [
    "DEFAULT_N_HARMONICS",
    "MAX_HARMONICS",
    "FourierMeshStiffness",
    "RectangularMeshStiffness",
    "TwoLevelMeshStiffness",
    "build_fourier",
    "build_rectangular",
]

#: Harmonics kept by the Fourier model when none are given (the paper does not say).
DEFAULT_N_HARMONICS = 20
#: Most harmonics the Fourier model takes: harmonic 10,000 of a 200 Hz mesh is 2 MHz,
#: three decades above the model's highest natural frequency.
MAX_HARMONICS = 10_000


@dataclass(frozen=True)
class TwoLevelMeshStiffness(MeshStiffness):
    """What the paper's two models share: the levels k_min + (n - 1) dk of n pairs."""

    # -------------------------------------------------------------- derived scalars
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

    def extremes(self) -> tuple[float, float]:
        """Minimum and maximum of k over a mesh period, N/m (exact levels when k is
        piecewise constant)."""
        if self.piecewise_constant:
            levels = self.at_phase(np.array([0.0, max(self.fraction, 0.5)]))
            return float(levels.min()), float(levels.max())
        return super().extremes()


@dataclass(frozen=True)
class RectangularMeshStiffness(TwoLevelMeshStiffness):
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
class FourierMeshStiffness(TwoLevelMeshStiffness):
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
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_HARMONICS:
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


def _seed_contact_ratio(params: GearboxParams, contact_ratio: float | None) -> float:
    if contact_ratio is None:  # the geometry's
        return geometric_contact_ratio(params)
    return check_contact_ratio(params, contact_ratio)


def build_rectangular(
    params: GearboxParams, contact_ratio: float | None = None
) -> RectangularMeshStiffness:
    """Registry builder: eq. 17 with the paper's k_min, k_max at ``contact_ratio``."""
    eps = _seed_contact_ratio(params, contact_ratio)
    return RectangularMeshStiffness(params.k_min, params.k_max, eps)


def build_fourier(
    params: GearboxParams,
    contact_ratio: float | None = None,
    n_harmonics: int = DEFAULT_N_HARMONICS,
) -> FourierMeshStiffness:
    """Registry builder: eq. 18 with ``n_harmonics`` harmonics."""
    eps = _seed_contact_ratio(params, contact_ratio)
    return FourierMeshStiffness(params.k_min, params.k_max, eps, n_harmonics=n_harmonics)

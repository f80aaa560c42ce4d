"""Static transmission error e(t): the unloaded mesh's geometric excitation.

The mesh deflection that carries load is s = delta - e(t), delta the dynamic transmission
error along the line of action and e the static (unloaded, no-load) transmission error:
how far behind its rigid position the gear would sit if the teeth were rigid, from
profile errors and profile modifications. e is periodic in the mesh period (or in
``period`` mesh periods) and given as a function of the mesh phase (mesh periods).

Two sources:

:class:`SampledTransmissionError`
    A user's samples over one period, equally spaced, linear between them (periodic).
:class:`TipRelief`
    Linear tip relief of the same amplitude C_a and length L_a (along the line of action)
    on both gears. A pair at contact position x (base pitches from the start of active
    profile, 0 <= x <= eps) is short of its unmodified position by
    ``C_a max(0, 1 - x / l)`` (the gear's tip, entering) plus
    ``C_a max(0, 1 - (eps - x) / l)`` (the pinion's tip, leaving), l = L_a / p_b. The
    unloaded mesh touches on the pair with the least relief, so
    e(phase) = min over the pairs in contact (x = phase + i) of that relief: the closed
    form of the unloaded static TE. Under a load F the loaded static TE of the lumped
    mesh is e + F / k: it tends to e at low load (tests/test_contact.py).

Conventions: phase 0 is the stiffness models' (a pair enters contact; two pairs carry the
load for phase in [0, eps - 1) when 1 < eps < 2). e > 0 delays the gear (it reduces the
load-carrying deflection s).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gear_env.support.validation import InputError

__all__ = ["SampledTransmissionError", "TipRelief", "TransmissionError", "transmission_error"]

#: Kinks closer than this (mesh periods) are one kink.
_KINK_MERGE = 1e-12


class TransmissionError:
    """Base class: a periodic static transmission error of the mesh phase, m."""

    #: Mesh periods in one period of e.
    period: int = 1

    def at_phase(self, phase: ArrayLike) -> NDArray[np.float64]:  # pragma: no cover
        """e at mesh phases (mesh periods), m."""
        raise NotImplementedError

    def describe(self) -> dict:  # pragma: no cover - abstract
        """JSON-ready description (saved with a simulation)."""
        raise NotImplementedError

    def kinks(self) -> NDArray[np.float64]:
        """Phases in [0, :attr:`period`) where e or its slope may jump, sorted.

        e is linear between them: the contact propagator makes them piece boundaries,
        so it integrates e exactly. A subclass that is not piecewise linear returns none
        (the default) and is interpolated linearly on the piece grid.
        """
        return np.zeros(0)

    def harmonic_amplitudes(self, n: int, samples: int = 4096) -> NDArray[np.float64]:
        """Amplitudes of the first ``n`` harmonics of the mesh frequency, m (by FFT)."""
        x = self.at_phase(np.arange(samples * self.period) / samples)
        spectrum = np.abs(np.fft.rfft(x)) * 2.0 / x.size
        return spectrum[self.period * np.arange(1, n + 1)]


@dataclass(frozen=True)
class SampledTransmissionError(TransmissionError):
    """Samples of e over ``period`` mesh periods, equally spaced, linear between (m).

    Sample j is at phase j period / len(values); the last joins the first.
    """

    values: tuple[float, ...]
    period: int = 1
    _array: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            arr = np.asarray(self.values, dtype=float)
        except (TypeError, ValueError):
            raise InputError("transmission error samples must be numbers") from None
        if arr.ndim != 1 or arr.size < 2:
            raise InputError(
                f"transmission error samples must be a 1-D array of at least 2 values, "
                f"got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError("transmission error samples must be finite")
        if isinstance(self.period, bool) or not isinstance(self.period, int) or self.period < 1:
            raise InputError(f"period must be an integer >= 1, got {self.period!r}")
        object.__setattr__(self, "values", tuple(float(v) for v in arr))
        object.__setattr__(self, "_array", arr)

    def at_phase(self, phase: ArrayLike) -> NDArray[np.float64]:
        n = self._array.size
        x = np.mod(np.asarray(phase, dtype=float), self.period) * (n / self.period)
        i = np.floor(x).astype(np.int64) % n
        w = x - np.floor(x)
        return (1.0 - w) * self._array[i] + w * self._array[(i + 1) % n]

    def describe(self) -> dict:
        return {"kind": "samples", "period": self.period, "values": list(self.values)}

    def kinks(self) -> NDArray[np.float64]:
        """The sample phases: e is linear between them."""
        return np.arange(self._array.size) * (self.period / self._array.size)


@dataclass(frozen=True)
class TipRelief(TransmissionError):
    """Linear tip relief on both gears: amplitude (m) and length along the line of action
    (m), for a mesh of contact ratio ``contact_ratio`` and base pitch ``base_pitch`` (m).

    The relief length in base pitches, l = length / base_pitch, must satisfy
    0 < l <= eps / 2 (the two reliefs of a pair do not overlap).
    """

    amplitude: float
    length: float
    contact_ratio: float
    base_pitch: float
    period: int = 1

    def __post_init__(self) -> None:
        for name in ("amplitude", "length", "contact_ratio", "base_pitch"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"tip relief {name} must be a number, got {value!r}")
            if not math.isfinite(value) or value < 0:
                raise InputError(f"tip relief {name} must be finite and >= 0, got {value!r}")
        if self.contact_ratio < 1.0:
            raise InputError(f"contact_ratio must be >= 1, got {self.contact_ratio!r}")
        if not self.base_pitch > 0 or not self.length > 0:
            raise InputError("tip relief length and base_pitch must be positive")
        if self.relative_length > self.contact_ratio / 2:
            raise InputError(
                f"tip relief length {self.length * 1e3:.4g} mm is "
                f"{self.relative_length:.4g} base pitches; at most eps / 2 = "
                f"{self.contact_ratio / 2:.4g} (the reliefs of a pair would overlap)"
            )

    @property
    def relative_length(self) -> float:
        """l = length / base pitch."""
        return self.length / self.base_pitch

    def pair_relief(self, x: ArrayLike) -> NDArray[np.float64]:
        """Relief of a pair at contact position x (base pitches, 0..eps), m."""
        x = np.asarray(x, dtype=float)
        rel, eps = self.relative_length, self.contact_ratio
        return self.amplitude * (
            np.maximum(0.0, 1.0 - x / rel) + np.maximum(0.0, 1.0 - (eps - x) / rel)
        )

    def at_phase(self, phase: ArrayLike) -> NDArray[np.float64]:
        phi = np.mod(np.asarray(phase, dtype=float), 1.0)
        eps = self.contact_ratio
        out = np.full(phi.shape, np.inf)
        for i in range(math.ceil(eps) + 1):
            x = phi + i
            inside = x <= eps
            out = np.where(inside, np.minimum(out, self.pair_relief(x)), out)
        return out

    def kinks(self) -> NDArray[np.float64]:
        """Where the relief's slope jumps in [0, 1), in closed form.

        Each pair's relief is linear between its contact entry (x = 0), the ends of the
        two reliefs (x = l and x = eps - l) and its exit (x = eps); at phase phi the pairs
        are at x = phi + i. Between those phases every pair's relief is linear, so the
        least of them can switch only where two of them cross, which is solved for on
        each interval.
        """
        eps, rel = self.contact_ratio, self.relative_length
        reach = math.ceil(eps) + 1
        cand = {0.0}
        for x in (0.0, rel, eps - rel, eps):
            cand.update((x - i) % 1.0 for i in range(-reach, reach + 1))
        base = np.array(sorted(cand))
        edges = np.append(base, 1.0)
        found = list(base)
        for lo, hi in itertools.pairwise(edges):
            if hi - lo < 1e-15:
                continue
            mid = 0.5 * (lo + hi)
            active = [i for i in range(reach + 1) if mid + i <= eps]
            r_lo = {i: float(self.pair_relief(lo + i)) for i in active}
            r_hi = {i: float(self.pair_relief(hi + i)) for i in active}
            for a in active:
                for b in active:
                    if b <= a:
                        continue
                    d_lo, d_hi = r_lo[a] - r_lo[b], r_hi[a] - r_hi[b]
                    if d_lo * d_hi < 0.0:
                        found.append(lo + (hi - lo) * d_lo / (d_lo - d_hi))
        out = np.sort(np.mod(np.asarray(found), 1.0))
        out[out > 1.0 - _KINK_MERGE] = 0.0
        out = np.unique(out)
        # One kink found twice by different formulas differs by its rounding only.
        return out[np.concatenate([[True], np.diff(out) > _KINK_MERGE])]

    @classmethod
    def for_params(
        cls, params: object, amplitude: float, length: float, contact_ratio: float | None = None
    ) -> TipRelief:
        """The relief of a gearbox's teeth: base pitch pi m cos(alpha) from ``params``
        (a GearboxParams), contact ratio given or the geometry's."""
        from gear_env.model.geometry import contact_ratio as geometric_contact_ratio

        pb = math.pi * params.module * math.cos(math.radians(params.pressure_angle_deg))
        eps = geometric_contact_ratio(params) if contact_ratio is None else contact_ratio
        return cls(float(amplitude), float(length), float(eps), pb)

    def describe(self) -> dict:
        return {
            "kind": "tip_relief",
            "amplitude": self.amplitude,
            "length": self.length,
            "contact_ratio": self.contact_ratio,
            "base_pitch": self.base_pitch,
        }


def transmission_error(value: object, period: int = 1) -> TransmissionError | None:
    """A TransmissionError from None, an instance, or an array of samples (m)."""
    if value is None or isinstance(value, TransmissionError):
        return value
    if isinstance(value, (str, bytes, dict)):
        raise InputError(
            "transmission_error must be a TransmissionError (TipRelief, ...) or an array "
            f"of samples in m, got {type(value).__name__}"
        )
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError("transmission_error samples must be numbers (m)") from None
    if arr.ndim != 1:
        raise InputError(f"transmission_error samples must be 1-D, got shape {arr.shape}")
    return SampledTransmissionError(tuple(arr), period)

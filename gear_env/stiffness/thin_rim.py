"""Sainsot's foundation term on bodies that end close under the root.

Sainsot, Velex and Duverger's fit of the fillet-foundation deflection (2004; in
:func:`gear_env.stiffness.potential_energy.tooth_compliance`) was made on solid bodies.
The package's finite-element reference (bore clamped, plane stress; docs/model.md,
"Thin bodies") finds the foundation of a body whose bore comes close to the root
circle far stiffer than the fit: at r_f / r_bore = 1.15 the FE's foundation is
0.46-0.84 of Sainsot's (17 to 100 teeth). Down to r_f / r_bore = 2 the fit holds (the
pair within 0.975-1.011 of the FE on seven geometries), so
``mesh="potential_energy_wb"`` multiplies it below 2 by

    phi(s) = (1 + c) s / (s + c),    s = (h_f - 1) / (h_ref - 1),  h_f = r_f / r_bore,
    c = c_0 + c_1 x + c_2 theta_f + c_3 x theta_f,

with h_ref = :data:`RIM_REFERENCE_RATIO`, x = u_f / s_f Sainsot's lever of the load
(:func:`~gear_env.stiffness.potential_energy.foundation_lever`) and theta_f the root half
angle (rad). phi is 1 at h_ref and falls to 0 as the rim vanishes (a body clamped right
under the root has no foundation); at s = c it is (1 + c) / 2. c is smaller for slender
teeth (small theta_f) and for loads high on the tooth (large x): there the foundation
keeps more of its solid value in a thin body.
The coefficients :data:`RIM_COEFFICIENTS` are a least-squares fit
(:func:`fit_rim_coefficients`) to the FE's foundation (the tooth on its body less the
same tooth clamped across its root) relative to its value at h_ref, on six tooth
counts, eleven bore ratios and six load heights each: ``spurgear fe-rim``
(:mod:`gear_env.study.rim_calibration`; published in runs/results/fe_rim). Below
:data:`MIN_RIM_RATIO`, the fit's lower edge, or outside its root half angles
(:data:`RIM_ROOT_ANGLES`), the model refuses a thin body.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from gear_env.support.validation import InputError

__all__ = [
    "MIN_RIM_RATIO",
    "RIM_COEFFICIENTS",
    "RIM_REFERENCE_RATIO",
    "RIM_ROOT_ANGLES",
    "fit_rim_coefficients",
    "fitted_factor",
    "rim_factor",
]

#: r_f / r_bore from which Sainsot's fit is used as it is (the least the FE validated it
#: at, docs/model.md).
RIM_REFERENCE_RATIO = 2.0
#: The least r_f / r_bore of the FE calibration, and of ``mesh="potential_energy_wb"``.
MIN_RIM_RATIO = 1.1
#: The root half angles theta_f (rad) the calibration spans: its 100- and 17-tooth
#: bodies (0.0301 and 0.1772 rad with Table 1's rack). A thin body outside is refused.
RIM_ROOT_ANGLES = (0.030, 0.178)
#: (c_0, c_1, c_2, c_3) of c = c_0 + c_1 x + c_2 theta_f + c_3 x theta_f: the fit of
#: runs/results/fe_rim/fe_rim.json (``spurgear fe-rim --out runs/results/fe_rim``).
RIM_COEFFICIENTS = (
    0.06254173666998525,
    -0.06692521005187176,
    0.9846506435300446,
    -0.5019708405828525,
)
#: Where the fit starts from.
_START = (0.05, -0.05, 1.0, -0.5)


def _half_point(
    coefficients: ArrayLike, root_half_angle: ArrayLike, lever: ArrayLike
) -> NDArray[np.float64]:
    c0, c1, c2, c3 = np.asarray(coefficients, dtype=float)
    x, theta = np.asarray(lever, dtype=float), np.asarray(root_half_angle, dtype=float)
    return c0 + c1 * x + c2 * theta + c3 * x * theta


def _shape(s: NDArray[np.float64], c: NDArray[np.float64]) -> NDArray[np.float64]:
    return (1.0 + c) * s / (s + c)


def fitted_factor(
    bore_ratio: ArrayLike,
    root_half_angle: ArrayLike,
    lever: ArrayLike,
    coefficients: ArrayLike = RIM_COEFFICIENTS,
) -> NDArray[np.float64]:
    """The fit's phi at any points below :data:`RIM_REFERENCE_RATIO`, without the range
    checks of :func:`rim_factor` (to measure a fit on its own points, in or out of its
    range)."""
    s = (np.asarray(bore_ratio, dtype=float) - 1.0) / (RIM_REFERENCE_RATIO - 1.0)
    return _shape(s, _half_point(coefficients, root_half_angle, lever))


def rim_factor(
    bore_ratio: float,
    root_half_angle: float,
    lever: ArrayLike,
    coefficients: ArrayLike = RIM_COEFFICIENTS,
) -> NDArray[np.float64]:
    """The factor phi on Sainsot's foundation compliance of a body with r_f / r_bore
    ``bore_ratio``.

    Parameters
    ----------
    bore_ratio : float
        h_f = r_f / r_bore, at least :data:`MIN_RIM_RATIO`.
    root_half_angle : float
        theta_f, rad.
    lever : array_like
        Sainsot's u_f / s_f of the load(s).
    coefficients : array_like, optional
        (c_0 .. c_3), default :data:`RIM_COEFFICIENTS`.

    Returns
    -------
    ndarray
        phi like ``lever``: 1 from h_f = :data:`RIM_REFERENCE_RATIO` up.
    """
    x = np.atleast_1d(np.asarray(lever, dtype=float))
    if not bore_ratio >= MIN_RIM_RATIO:
        raise InputError(
            f"r_f / r_bore = {bore_ratio!r} is below {MIN_RIM_RATIO}, the thinnest body of "
            "the foundation's FE calibration"
        )
    if bore_ratio >= RIM_REFERENCE_RATIO:
        return np.ones_like(x)
    lo, hi = RIM_ROOT_ANGLES
    if not lo <= root_half_angle <= hi:
        raise InputError(
            f"a thin body (r_f / r_bore = {bore_ratio:.3f} < {RIM_REFERENCE_RATIO}) with a "
            f"root half angle of {root_half_angle:.4f} rad: the foundation's FE calibration "
            f"spans {lo}-{hi} rad (17 to 100 teeth with Table 1's rack); a larger bore "
            "(r_f / r_bore >= 2) keeps Sainsot's fit as it is"
        )
    c = _half_point(coefficients, root_half_angle, x)
    if np.any(c <= 0.0):
        raise InputError(
            f"the thin-rim fit's half point c = {c.min():.4g} is not positive at theta_f "
            f"= {root_half_angle:.4f} rad: outside the calibration"
        )
    return fitted_factor(np.full_like(x, bore_ratio), root_half_angle, x, coefficients)


def fit_rim_coefficients(
    bore_ratio: ArrayLike,
    root_half_angle: ArrayLike,
    lever: ArrayLike,
    factor: ArrayLike,
) -> tuple[float, float, float, float]:
    """Least-squares (c_0 .. c_3) of :func:`rim_factor` to measured factors.

    Minimises the relative error phi_model / phi - 1 over the points (scipy's
    ``least_squares``, trust-region reflective, from a fixed start).

    Parameters
    ----------
    bore_ratio, root_half_angle, lever, factor : array_like
        Per point: h_f (below :data:`RIM_REFERENCE_RATIO`), theta_f (rad), u_f / s_f and
        the measured factor (the FE's foundation over its value at h_ref, over Sainsot's
        ratio of the same).
    """
    h, theta, x, phi = (
        np.asarray(v, dtype=float) for v in (bore_ratio, root_half_angle, lever, factor)
    )
    if not h.shape == theta.shape == x.shape == phi.shape or h.ndim != 1 or h.size < 4:
        raise InputError("the fit needs at least four points, as 1-D arrays of one length")
    if np.any(h < MIN_RIM_RATIO) or np.any(h >= RIM_REFERENCE_RATIO):
        raise InputError(
            f"fit points need {MIN_RIM_RATIO} <= r_f / r_bore < {RIM_REFERENCE_RATIO}"
        )
    fit = least_squares(
        lambda p: fitted_factor(h, theta, x, p) / phi - 1.0,
        _START,
        method="trf",
        x_scale=1.0,
        ftol=1e-14,
        xtol=1e-14,
        gtol=1e-14,
    )
    if not fit.success:
        raise InputError(f"the thin-rim fit did not converge: {fit.message}")
    return tuple(float(v) for v in fit.x)

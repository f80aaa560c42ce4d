"""The local contact compliance of two teeth: Hertz's strip and Weber-Banaschek's approach.

Two cylinders of radii rho1, rho2 (the flanks' curvature radii at the contact, r_b tau)
pressed by a force F over a line of length L touch on a strip of half width

    a = sqrt(4 F R / (pi L E*)),   R = rho1 rho2 / (rho1 + rho2),   1/E* = 2 (1 - nu^2) / E

under the pressure p0 sqrt(1 - s^2/a^2), p0 = 2 F / (pi a L). In two dimensions the
approach of the surface to a point at depth h below it has no limit as h grows, so a
contact compliance needs a depth: Weber and Banaschek (1953) take each tooth's distance
from the contact to its centre line along the line of action, and integrate the strain
of the half plane along the load's axis (the stresses of McEwen's solution):

    plane strain: delta_i = 2 F (1 - nu^2) / (pi E L) [ln(2 h_i / a) - nu / (2 (1 - nu))]
    plane stress: delta_i = 2 F / (pi E L) [ln(2 h_i / a) - nu / 2]

the limit h_i >> a of the exact integral (:func:`half_plane_approach`). The pair's
compliance is (delta_1 + delta_2) / F; it depends on the load through a (it softens
as the load falls). Lengths in m, force in N, compliance in m/N. docs/model.md, "A
finite-element reference", compares it with the FE's local compliance.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gear_env.support.validation import InputError

__all__ = ["contact_half_width", "half_plane_approach", "weber_banaschek"]

_STATES = ("stress", "strain")


def contact_half_width(
    force: ArrayLike, radius: ArrayLike, youngs_modulus: float, poisson_ratio: float, width: float
) -> NDArray[np.float64]:
    """Half width a of the Hertzian strip of two equal-material cylinders, m.

    ``radius`` is the equivalent radius R = rho1 rho2 / (rho1 + rho2), m; ``force`` N
    over the line ``width`` m.
    """
    e_star = youngs_modulus / (2.0 * (1.0 - poisson_ratio**2))
    return np.sqrt(
        4.0 * np.asarray(force, float) * np.asarray(radius, float) / (math.pi * width * e_star)
    )


def half_plane_approach(
    pressure: float,
    half_width: float,
    depth: float,
    youngs_modulus: float,
    poisson_ratio: float,
    state: str,
) -> float:
    """Exact approach of a half plane's surface centre to the point at ``depth`` under
    the Hertzian pressure ``pressure`` (p0, Pa) of half width ``half_width``, m.

    The axis stresses sigma_z = -p0 a / sqrt(a^2 + z^2) and sigma_x = -(p0/a)[(a^2 + 2z^2)
    / sqrt(a^2 + z^2) - 2z], integrated: plane strain (p0/E)[(1 - nu^2) a asinh(d/a) -
    nu (1 + nu) (d sqrt(a^2 + d^2) - d^2)/a]; plane stress (1 - nu^2) -> 1, nu (1 + nu) -> nu.
    """
    if state not in _STATES:
        raise InputError(f"plane state must be one of {', '.join(_STATES)}, got {state!r}")
    a, d, e, nu = half_width, depth, youngs_modulus, poisson_ratio
    s = d * math.sqrt(a * a + d * d) - d * d
    if state == "strain":
        return pressure / e * ((1 - nu**2) * a * math.asinh(d / a) - nu * (1 + nu) * s / a)
    return pressure / e * (a * math.asinh(d / a) - nu * s / a)


def weber_banaschek(
    half_width: ArrayLike,
    depths: tuple[ArrayLike, ArrayLike],
    youngs_modulus: float,
    poisson_ratio: float,
    width: float,
    state: str = "strain",
) -> NDArray[np.float64]:
    """Local contact compliance of a tooth pair, m/N (Weber and Banaschek).

    Parameters
    ----------
    half_width : array_like
        Hertzian half width a, m (:func:`contact_half_width` at the pair's load).
    depths : (array_like, array_like)
        Each tooth's distance h_i from the contact to its centre line along the line
        of action, m.
    youngs_modulus, poisson_ratio, width : float
        Pa, -, the contact line's length (face width), m.
    state : {"strain", "stress"}
        Plane strain (a wide face, the default) or plane stress.
    """
    if state not in _STATES:
        raise InputError(f"plane state must be one of {', '.join(_STATES)}, got {state!r}")
    a = np.asarray(half_width, dtype=float)
    e, nu = youngs_modulus, poisson_ratio
    if state == "strain":
        scale, offset = 2.0 * (1.0 - nu**2) / (math.pi * e * width), nu / (2.0 * (1.0 - nu))
    else:
        scale, offset = 2.0 / (math.pi * e * width), nu / 2.0
    total = np.zeros(np.broadcast(a, *depths).shape)
    for h in depths:
        h = np.asarray(h, dtype=float)
        if np.any(h <= a):
            raise InputError("a tooth's depth must exceed the contact half width")
        total = total + scale * (np.log(2.0 * h / a) - offset)
    return total

"""The local contact compliance (gear_env.stiffness.local_contact) against its closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_env.stiffness.local_contact import (
    contact_half_width,
    half_plane_approach,
    weber_banaschek,
)
from gear_env.support.validation import InputError

pytestmark = pytest.mark.physics

E, NU, L = 2.068e11, 0.3, 0.016


@pytest.mark.parametrize("state", ["strain", "stress"])
@pytest.mark.parametrize("depth_ratio", [50.0, 1e3])
def test_weber_banaschek_is_the_deep_limit_of_the_half_plane(state, depth_ratio):
    """asinh(x) = ln(2x) + 1/(4x^2) + ... and (d sqrt(a^2+d^2) - d^2)/a = a/2 - a^3/(8d^2)
    + ...: the formula differs from the exact integral by O((a/d)^2) over its size
    ln(2d/a), below 1e-4 at d = 50 a and 1e-7 at 1000 a."""
    force, a = 420.0, 4e-5
    depth = depth_ratio * a
    p0 = 2 * force / (math.pi * a * L)
    exact = 2 * half_plane_approach(p0, a, depth, E, NU, state) / force
    formula = float(weber_banaschek(a, (depth, depth), E, NU, L, state))
    tol = 1e-4 if depth_ratio == 50.0 else 1e-7
    assert formula == pytest.approx(exact, rel=tol)


def test_half_width_of_two_cylinders():
    # Hertz: a^2 = 4 F R / (pi L E*), 1/E* = 2 (1 - nu^2)/E (equal materials).
    a = contact_half_width(420.0, 5e-3, E, NU, L)
    assert float(a) ** 2 == pytest.approx(
        4 * 420.0 * 5e-3 * 2 * (1 - NU**2) / (math.pi * L * E), rel=1e-14
    )
    np.testing.assert_allclose(
        contact_half_width([105.0, 420.0], 5e-3, E, NU, L), [float(a) / 2, float(a)], rtol=1e-14
    )


def test_lighter_loads_soften_the_contact():
    a = contact_half_width(np.array([50.0, 420.0]), 5e-3, E, NU, L)
    c = weber_banaschek(a, (2.5e-3, 2.5e-3), E, NU, L)
    assert c[0] > c[1]
    # c(F) = c(F0) + (1 - nu^2)/(pi E L) ln(F0/F) per tooth pair (a ~ sqrt(F)).
    assert c[0] - c[1] == pytest.approx(
        2 * (1 - NU**2) / (math.pi * E * L) * math.log(420.0 / 50.0), rel=1e-12
    )


def test_bad_contact_requests_are_refused():
    with pytest.raises(InputError, match="plane state"):
        weber_banaschek(4e-5, (1e-3, 1e-3), E, NU, L, "axisymmetric")
    with pytest.raises(InputError, match="depth must exceed"):
        weber_banaschek(4e-5, (1e-5, 1e-3), E, NU, L)

"""Mesh-stiffness models: means, harmonics, switching, Fourier convergence, errors."""

import numpy as np
import pytest
from scipy.integrate import quad

from gear_env import FourierMeshStiffness, RectangularMeshStiffness, mesh_stiffness_model
from tests.conftest import PAPER_CONTACT_RATIOS

#: Checks of the physics against closed forms, conservation laws or independent solvers.
pytestmark = pytest.mark.physics

K_MIN, K_MAX = 5.677e8, 1.0368e9
DK = K_MAX - K_MIN


@pytest.mark.parametrize("eps", [1.0, 1.3, 1.6456, 1.9456, 2.0, 2.0656, 2.5, 3.0, 3.2])
def test_rectangular_mean_is_kmin_plus_eps_minus_one_dk(eps):
    k = RectangularMeshStiffness(K_MIN, K_MAX, eps)
    assert k.mean == pytest.approx(K_MIN + (eps - 1) * DK, rel=1e-14)
    # The closed form agrees with the average of the wave itself.
    phase = (np.arange(200_000) + 0.5) / 200_000
    assert k.at_phase(phase).mean() == pytest.approx(k.mean, rel=1e-5)
    assert k.average(0.0, 1.0) == pytest.approx(k.mean, rel=1e-14)


def test_rectangular_is_eq17_for_eps_between_one_and_two():
    k = RectangularMeshStiffness(K_MIN, K_MAX, 1.6456)
    phase = np.array([0.0, 0.3, 0.6455, 0.6457, 0.99, 1.2, -0.2])
    expected = [K_MAX, K_MAX, K_MAX, K_MIN, K_MIN, K_MAX, K_MIN]
    np.testing.assert_allclose(k.at_phase(phase), expected, rtol=1e-15)
    np.testing.assert_allclose(k.switching_phases, [0.0, 0.6456])
    np.testing.assert_allclose(
        k.switching_times(570.0, 2 / 570.0) * 570.0, [0, 0.6456, 1, 1.6456, 2]
    )


def test_generalised_wave_above_two_has_three_and_two_pairs():
    k = RectangularMeshStiffness(K_MIN, K_MAX, 2.25)
    np.testing.assert_allclose(k.at_phase([0.1, 0.5]), [K_MIN + 2 * DK, K_MIN + DK])
    assert k.levels == pytest.approx((K_MIN + 2 * DK, K_MIN + DK))


@pytest.mark.parametrize("eps", [1.0, 2.0, 3.0])
def test_integer_contact_ratio_is_constant_and_has_no_harmonics(eps):
    for k in (
        RectangularMeshStiffness(K_MIN, K_MAX, eps),
        FourierMeshStiffness(K_MIN, K_MAX, eps),
    ):
        assert k.switching_phases.size == 0
        np.testing.assert_allclose(k.at_phase(np.linspace(0, 3, 101)), k.mean, rtol=1e-12)
        assert np.all(k.harmonic_amplitudes(50) < 1e-12 * DK)


@pytest.mark.parametrize("eps", PAPER_CONTACT_RATIOS)
def test_harmonic_amplitudes_closed_form_and_numerical(eps):
    k = RectangularMeshStiffness(K_MIN, K_MAX, eps)
    i = np.arange(1, 11)
    closed = 2 * DK * np.abs(np.sin(i * np.pi * eps)) / (i * np.pi)
    np.testing.assert_allclose(k.harmonic_amplitudes(10), closed, rtol=1e-10, atol=1e-6 * DK)
    # Against a numerical Fourier integral of the wave, split at its jumps.
    pts = list(k.switching_phases)
    for n in (1, 2, 5):
        a = 2 * quad(lambda s, n=n: k.at_phase(s) * np.cos(2 * np.pi * n * s), 0, 1, points=pts)[0]
        b = 2 * quad(lambda s, n=n: k.at_phase(s) * np.sin(2 * np.pi * n * s), 0, 1, points=pts)[0]
        assert np.hypot(a, b) == pytest.approx(closed[n - 1], rel=1e-7, abs=1e-6 * DK)


def test_fourier_series_is_eq18():
    eps, n = 1.7656, 7
    k = FourierMeshStiffness(K_MIN, K_MAX, eps, n_harmonics=n)
    t = np.linspace(0, 2, 333)
    i = np.arange(1, n + 1)[:, None]
    km = K_MIN + (eps - 1) * DK
    eq18 = km + DK / np.pi * np.sum(
        (
            np.sin(2 * i * np.pi * (eps - 1)) * np.cos(2 * i * np.pi * t)
            + (1 - np.cos(2 * i * np.pi * (eps - 1))) * np.sin(2 * i * np.pi * t)
        )
        / i,
        axis=0,
    )
    np.testing.assert_allclose(k.at_phase(t), eq18, rtol=1e-12)
    assert k.mean == pytest.approx(km)


@pytest.mark.parametrize("eps", [1.3, 1.6456, 2.0656])
def test_fourier_converges_to_rectangular(eps):
    rect = RectangularMeshStiffness(K_MIN, K_MAX, eps)
    phase = (np.arange(40_000) + 0.5) / 40_000
    errors = []
    for n in (10, 40, 160, 640):
        four = FourierMeshStiffness(K_MIN, K_MAX, eps, n_harmonics=n)
        errors.append(np.sqrt(np.mean((four.at_phase(phase) - rect.at_phase(phase)) ** 2)))
    # L2 error of a truncated jump series falls like n^-1/2: halves per 4x harmonics.
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 1.8), ratios
    assert errors[-1] < 0.02 * DK
    # Pointwise away from the jumps.
    four = FourierMeshStiffness(K_MIN, K_MAX, eps, n_harmonics=2000)
    away = np.array([0.5 * rect.fraction, 0.5 * (1 + rect.fraction)])
    np.testing.assert_allclose(four.at_phase(away), rect.at_phase(away), rtol=2e-3)


@pytest.mark.parametrize("cls", [RectangularMeshStiffness, FourierMeshStiffness])
def test_average_is_consistent_with_the_integral(cls):
    k = cls(K_MIN, K_MAX, 1.8256)
    a, b = 0.13, 1.71
    pts = [p for p in (0.8256, 1.0) if a < p < b]
    num = quad(lambda s: float(k.at_phase(s)), a, b, points=pts or None, limit=200)[0]
    assert k.average(a, b) == pytest.approx(num / (b - a), rel=1e-9)


def test_piecewise_levels_split_at_switches_and_samples():
    k = RectangularMeshStiffness(K_MIN, K_MAX, 1.6456)
    breaks, levels = k.piecewise_levels(8, 1)
    assert breaks[0] == 0 and breaks[-1] == 1
    assert 0.6456 in breaks and 0.625 in breaks and 0.75 in breaks
    assert breaks.size == 10 and levels.size == 9
    # A switch on a sample instant adds no zero-length piece.
    breaks, levels = RectangularMeshStiffness(K_MIN, K_MAX, 1.5).piecewise_levels(8, 1)
    assert breaks.size == 9
    np.testing.assert_allclose(levels, [K_MAX] * 4 + [K_MIN] * 4)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((K_MIN, K_MAX, 0.99), "contact_ratio must be at least 1"),
        ((K_MIN, K_MAX, float("nan")), "contact_ratio must be a finite number"),
        ((-1.0, K_MAX, 1.5), "k_min must be positive"),
        ((K_MAX, K_MIN, 1.5), "k_max must be at least k_min"),
        ((K_MIN, float("inf"), 1.5), "k_max must be a finite number"),
    ],
)
def test_bad_mesh_arguments(args, message):
    with pytest.raises(ValueError, match=message):
        RectangularMeshStiffness(*args)


def test_bad_fourier_and_kind(paper):
    with pytest.raises(ValueError, match=r"n_harmonics must be an integer in \[1, 10000\]"):
        FourierMeshStiffness(K_MIN, K_MAX, 1.5, n_harmonics=0)
    with pytest.raises(ValueError, match="mesh must be one of rectangular, fourier"):
        mesh_stiffness_model(paper, 1.5, "sine")
    k = mesh_stiffness_model(paper, 1.5, "fourier", n_harmonics=3)
    assert (k.k_min, k.k_max, k.n_harmonics) == (paper.k_min, paper.k_max, 3)

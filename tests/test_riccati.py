"""The periodic filter Riccati by doubling (baselines.riccati) against the plain recursion."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.riccati import compose, periodic_filter_prior, periodic_kalman_gains


def _system(seed: int, n: int = 5, m: int = 4, p: int = 2, radius: float = 0.97):
    """A random periodic system whose monodromy has spectral radius ``radius``."""
    rng = np.random.default_rng(seed)
    phi = rng.standard_normal((n, m, m))
    mono = np.linalg.multi_dot(phi[::-1])
    phi *= (radius / np.abs(np.linalg.eigvals(mono)).max()) ** (1.0 / n)
    b = rng.standard_normal((n, m, 2))
    q = np.einsum("jab,jcb->jac", b, b) * 1e-2
    c = rng.standard_normal((p, m))
    r = np.diag(rng.uniform(0.5, 2.0, p))
    return phi, q, c, r


def _step(phi_next, q_next, c, r, prior):
    """One step of the recursion as the filter runs it: the update, then Phi and Q."""
    k = np.linalg.solve(c @ prior @ c.T + r, c @ prior).T
    post = (np.eye(len(prior)) - k @ c) @ prior
    return phi_next @ post @ phi_next.T + q_next


def _iterate(phi, q, c, r, prior, periods):
    n = len(phi)
    for _ in range(periods):
        for j in range(n):
            prior = _step(phi[(j + 1) % n], q[(j + 1) % n], c, r, prior)
    return prior


def _apply(f, prior):
    a, g, h = f
    return h + a @ prior @ np.linalg.solve(np.eye(len(prior)) + g @ prior, a.T)


def test_a_composed_map_is_the_two_steps_in_turn():
    phi, q, c, r = _system(1)
    g = c.T @ np.linalg.solve(r, c)
    f1, f2 = (phi[1], g, q[1]), (phi[2], g, q[2])
    rng = np.random.default_rng(2)
    x = rng.standard_normal((4, 4))
    prior = x @ x.T + np.eye(4)
    both = _apply(compose(f1, f2), prior)
    in_turn = _step(phi[2], q[2], c, r, _step(phi[1], q[1], c, r, prior))
    # a dozen products and solves of O(1) matrices: float64 rounding, 1e-12 relative
    np.testing.assert_allclose(both, in_turn, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(_apply(f1, prior), _step(phi[1], q[1], c, r, prior), rtol=1e-12)


@pytest.mark.parametrize("seed", [0, 3, 7])
def test_the_doubled_prior_is_the_recursion_s_fixed_point(seed):
    phi, q, c, r = _system(seed)
    prior = periodic_filter_prior(phi, q, c, r)
    # a fixed point of one period ...
    np.testing.assert_allclose(_iterate(phi, q, c, r, prior, 1), prior, rtol=1e-10, atol=1e-14)
    # ... and where the plain recursion goes from any start: the error contracts by at
    # least 0.97^2 per period, so 2000 periods leave < 1e-50 of it
    for start in (np.zeros((4, 4)), 10.0 * np.eye(4)):
        np.testing.assert_allclose(
            _iterate(phi, q, c, r, start, 2000), prior, rtol=1e-9, atol=1e-14
        )
    assert np.all(np.linalg.eigvalsh(prior) > 0.0)


def test_an_undetectable_growing_mode_is_refused():
    phi, q, c, r = _system(4, radius=0.9)
    # a fifth state that grows by 1.1 per step, fed by noise and never measured
    n, m = len(phi), 5
    big = np.zeros((n, m, m))
    big[:, :4, :4] = phi
    big[:, 4, 4] = 1.1
    qq = np.zeros((n, m, m))
    qq[:, :4, :4] = q
    qq[:, 4, 4] = 1e-3
    cc = np.zeros((2, m))
    cc[:, :4] = c
    with pytest.raises(ArithmeticError, match="Riccati"):
        periodic_filter_prior(big, qq, cc, r)


def test_the_gains_are_the_recursion_s_after_it_settles():
    phi, q, c, r = _system(5)
    gains = periodic_kalman_gains(phi, q, c, r)
    prior = _iterate(phi, q, c, r, np.zeros((4, 4)), 2000)  # settled: see above
    for j in range(len(phi)):
        k = np.linalg.solve(c @ prior @ c.T + r, c @ prior).T
        np.testing.assert_allclose(gains[j], k, rtol=1e-9, atol=1e-14)
        prior = _step(phi[(j + 1) % len(phi)], q[(j + 1) % len(phi)], c, r, prior)

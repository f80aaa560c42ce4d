"""The steady state of a periodic filter Riccati recursion, by doubling over periods.

The periodic Kalman filter of :class:`baselines.output_feedback.PeriodicLQGPolicy` needs
the periodic steady state of the prior covariance. One step of the recursion, from the
prior P_j at phase j (before that phase's measurement) to the prior at phase j + 1, is

    P_{j+1} = Phi_{j+1} (P_j - P_j C^T (C P_j C^T + R)^-1 C P_j) Phi_{j+1}^T + Q_{j+1}
            = H + A P_j (I + G P_j)^-1 A^T,

with A = Phi_{j+1}, G = C^T R^-1 C and H = Q_{j+1}: a map of the form F(P) = H + A P
(I + G P)^-1 A^T. Two such maps compose to a third of the same form (with
W = (I + H_1 G_2)^-1 A_1),

    F_2(F_1(P)) = H + A P (I + G P)^-1 A^T,   A = A_2 W,   G = G_1 + A_1^T G_2 W,
                                              H = H_2 + A_2 H_1 (I + G_2 H_1)^-1 A_2^T,

so the n steps of a period compose to one map, and that map composed with itself k
times is the recursion over 2^k periods started from P = 0; its H converges to the
fixed point quadratically: the doubling algorithm for the Riccati recursion (Anderson
and Moore, *Optimal Filtering*, 1979, chapter 6), applied to the period's map. The
composition rule is checked against the steps in turn, and the fixed point against the
plain recursion, in tests/test_riccati.py.

Why not iterate the recursion: the filter of ``SpurGearSensors-v0`` has an error mode
that decays by 0.99986 per mesh period, so plain iteration needs about 10^5 periods to
settle to 1e-10 (the first LQG stopped at 2000 periods, 1.2e-5 from the fixed point in its
gains, and took 2-4 s per reset); the doubling reaches the same fixed point (4e-11 from
the iteration run to 1e-12) in 16 doublings and about 10 ms.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["RiccatiMap", "compose", "periodic_filter_prior", "periodic_kalman_gains"]

#: (A, G, H) of the map F(P) = H + A P (I + G P)^-1 A^T; G and H symmetric.
RiccatiMap = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _symmetric(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return 0.5 * (x + x.T)


def compose(first: RiccatiMap, second: RiccatiMap) -> RiccatiMap:
    """The map ``second`` after ``first`` (see the module docstring).

    Parameters
    ----------
    first, second : RiccatiMap
        (A, G, H) of the two maps, each (m, m).

    Returns
    -------
    RiccatiMap
        (A, G, H) of P -> second(first(P)).
    """
    a1, g1, h1 = first
    a2, g2, h2 = second
    eye = np.eye(a1.shape[0])
    w = np.linalg.solve(eye + h1 @ g2, a1)
    # H1 (I + G2 H1)^-1 = ((I + H1 G2)^-1 H1)^T with G2, H1 symmetric
    h1_w = np.linalg.solve(eye + h1 @ g2, h1).T
    return a2 @ w, _symmetric(g1 + a1.T @ g2 @ w), _symmetric(h2 + a2 @ h1_w @ a2.T)


def periodic_filter_prior(
    phi: NDArray[np.float64],
    q: NDArray[np.float64],
    c: NDArray[np.float64],
    r: NDArray[np.float64],
    tol: float = 1e-12,
    max_doublings: int = 64,
) -> NDArray[np.float64]:
    """The periodic steady-state prior covariance at phase 0 of a periodic Kalman filter.

    The filter steps x_{j+1} = Phi_j x_j + w_j (cov(w_j) = Q_j) and measures y = C x + v
    (cov(v) = R) at every phase; the prior at phase j is the covariance after Phi_j and
    Q_j, before phase j's measurement.

    Parameters
    ----------
    phi : ndarray, shape (n, m, m)
        The transition into each phase.
    q : ndarray, shape (n, m, m)
        The process noise entering each phase, symmetric positive semi-definite.
    c : ndarray, shape (p, m)
        The measurement matrix.
    r : ndarray, shape (p, p)
        The measurement noise, symmetric positive definite.
    tol : float
        Stop when a doubling changes the prior by less than ``tol`` x its largest entry.
    max_doublings : int
        Give up after 2^max_doublings periods.

    Returns
    -------
    ndarray, shape (m, m)
        The prior at phase 0 that the recursion over one period maps to itself.

    Raises
    ------
    ArithmeticError
        If the doubling does not settle (a mode neither detectable nor decaying) or
        leaves the finite numbers.
    """
    n = phi.shape[0]
    g = c.T @ np.linalg.solve(r, c)
    # step j maps the prior at phase j to the prior at phase j + 1 (mod n)
    period: RiccatiMap = (phi[1 % n], g, q[1 % n])
    for j in range(1, n):
        period = compose(period, (phi[(j + 1) % n], g, q[(j + 1) % n]))
    doubled = period
    for _ in range(max_doublings):
        before = doubled[2]
        with np.errstate(over="ignore", invalid="ignore"):  # checked just below
            doubled = compose(doubled, doubled)
        after = doubled[2]
        if not np.all(np.isfinite(after)):
            raise ArithmeticError("the periodic filter Riccati recursion diverged")
        if np.abs(after - before).max() <= tol * np.abs(after).max():
            return after
    raise ArithmeticError(
        f"the periodic filter Riccati recursion did not settle in 2^{max_doublings} periods"
    )


def periodic_kalman_gains(
    phi: NDArray[np.float64],
    q: NDArray[np.float64],
    c: NDArray[np.float64],
    r: NDArray[np.float64],
    tol: float = 1e-12,
    max_doublings: int = 64,
) -> NDArray[np.float64]:
    """The periodic steady-state Kalman gains: from the prior of
    :func:`periodic_filter_prior` (same arguments), one period of the recursion.

    Returns
    -------
    ndarray, shape (n, m, p)
        K_j of the update x+ = x- + K_j (y - C x-) at each phase j.
    """
    prior = periodic_filter_prior(phi, q, c, r, tol=tol, max_doublings=max_doublings)
    n, m = phi.shape[0], phi.shape[1]
    gains = np.zeros((n, m, c.shape[0]))
    for j in range(n):
        if j:
            prior = phi[j] @ prior @ phi[j].T + q[j]
            prior = _symmetric(prior)
        innov = c @ prior @ c.T + r
        k = np.linalg.solve(innov, c @ prior).T
        gains[j] = k
        prior = (np.eye(m) - k @ c) @ prior
    return gains

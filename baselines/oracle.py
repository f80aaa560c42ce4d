"""References that respect the torque task's constraints: a receding-horizon MPC and the
constrained periodic optimum, both on the environment's own exact maps.

The periodic LQR (:class:`baselines.controllers.PeriodicLQRPolicy`) is the optimum while
no constraint binds. Where one does (the torque bound on ``SpurGearBacklash-v0``, a rate
limit, the teeth's contact), the clipped LQR is not: these are the references there.
Both see the true state and parameters, like the LQR reference.

Constraints, in the environment's own terms: the action ``|a| <= 1``; the rate limit
``|a_t - a_(t-1)| <= d`` where the actuator has one (``Actuator.max_change``); and the
mesh force after each step ``F >= F_min``, read from the environment's fused maps
(:attr:`gear_env.envs.core.SpurGearTask.fused`: F is linear in the state and the action).
``F_min`` is 0 by default (the teeth stay in contact: on the linear-contact ids a
negative force ends the episode, and with backlash the linear maps are exact only in
drive contact), or the cost threshold ``info["cost"]`` uses (``force_floor="cost"``: the
constrained, safe-RL reference).

**MPC** (:class:`ConstrainedMPCPolicy`, ``"mpc"``). At each step, over a horizon of H
steps from the current phase, it minimises the discounted cost the reward prices,
sum_t gamma^t (z_(t+1)^T Q z_(t+1) + R a_t^2), plus gamma^H times the periodic LQR's
cost-to-go V_(j+H)(z_H), subject to the constraints; it applies the first action.
Because the terminal cost is the unconstrained problem's exact value function, the
unconstrained plan is the LQR's closed loop over the horizon: when that keeps every
constraint, the MPC takes the LQR's action itself, bit for bit (a test), with no
solver. Otherwise a convex QP in the H actions (the states eliminated: the condensed
form, built once per starting phase) is solved by OSQP. The force constraints carry
slack variables priced at :data:`SLACK_PRICE` per newton (an exact penalty), so a state
from which contact cannot be kept still gets the least-violating plan.

**Periodic optimum** (:func:`constrained_periodic_optimum`). The cheapest periodic
steady state over one period of the maps (N control phases): minimise the mean of
z_(j+1)^T Q z_(j+1) + R a_j^2 over N-periodic states and actions with the dynamics and
the constraints, a sparse convex QP (OSQP). For a convex problem with N-periodic data,
averaging any feasible kN-periodic trajectory over its k shifts gives an N-periodic one
that costs no more, so this is a lower bound on the long-run mean cost of any policy
that keeps the constraints (with backlash: of any policy that keeps drive contact).

OSQP (Stellato et al. 2020): a well-kept sparse QP solver (operator splitting),
warm-startable, whose matrices' values can be updated without a new setup: what a
per-step MPC needs; its 1.x releases have wheels for every platform the package
supports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from baselines.controllers import DEFAULT_GAMMA, PeriodicLQRPolicy, cost_weights
from gear_env.model.gearbox import Y1
from gear_env.support.validation import InputError, integer

__all__ = [
    "SLACK_PRICE",
    "ConstrainedMPCPolicy",
    "PeriodicOptimum",
    "constrained_periodic_optimum",
    "force_floor",
]

#: Cost of one newton of mesh-force violation per step, in reward units (a step of the
#: open loop costs about 1): high enough that no plan trades contact for vibration.
SLACK_PRICE = 1.0e3
#: OSQP's settings: tolerances well below the actions' float32 spacing (6e-8). No
#: polishing: in OSQP 1.x it prints a line on every solve with no active constraint,
#: whatever ``verbose`` says (osqp/osqp#785), and can accept a polished point far outside
#: the tolerances (osqp/osqp#790); the ADMM iterations reach 1e-9 on these small QPs.
OSQP_SETTINGS = {
    "verbose": False,
    "eps_abs": 1e-9,
    "eps_rel": 1e-9,
    "polishing": False,
    "max_iter": 200_000,
}
FLOORS = ("contact", "cost")


def force_floor(env: Any, which: str = "contact") -> float:
    """The least mesh force a constraint allows, N: 0 (``contact``) or the threshold of
    ``info["cost"]`` (``cost``: the task's ``cost_fraction`` of the static force)."""
    if which not in FLOORS:
        raise InputError(f"force_floor must be one of {', '.join(FLOORS)}, got {which!r}")
    return 0.0 if which == "contact" else env.unwrapped.force_floor


def _rate_limit(env: Any) -> float:
    """Largest action change per step (inf without a rate limit)."""
    e = env.unwrapped
    h = 1.0 / (e.operating_point.mesh_frequency * e.samples_per_mesh)
    return float(e.actuator.max_change(h, e.max_torque))


@dataclass(frozen=True)
class _Maps:
    """The per-phase maps in deviation coordinates z = X - X_s, and the force rows."""

    phi: NDArray[np.float64]  # (n_phases, n, n)
    gam: NDArray[np.float64]  # (n_phases, n)
    drift: NDArray[np.float64]  # (n_phases, n): z' = phi z + gam a + drift
    force_z: NDArray[np.float64]  # (n_phases, n): F = force_z . z + force_a a + force_1
    force_a: NDArray[np.float64]  # (n_phases,)
    force_1: NDArray[np.float64]  # (n_phases,)
    static: NDArray[np.float64]  # X_s
    q_y1: float  # Q's one entry, on y1
    r: float

    @classmethod
    def of(cls, env: Any) -> _Maps:
        e = env.unwrapped
        system, lay, w = e.system, e.layout, e.fused
        n = system.n_states
        xs = np.zeros(n)
        xs[: e.plant.static.size] = e.plant.static
        drift = np.einsum("jab,b->ja", system.step_state, xs) + system.step_drift - xs
        col = w[:, :, lay.y_force]  # (n_phases, z_size): F = z_full . col
        force_z = col[:, lay.z_state]
        force_1 = col[:, lay.z_one] + force_z @ xs
        q, r = cost_weights(env)
        return cls(
            system.step_state,
            system.step_action,
            drift,
            np.ascontiguousarray(force_z),
            col[:, lay.z_action].copy(),
            force_1,
            xs,
            float(q[Y1, Y1]),
            float(r),
        )


@dataclass(frozen=True)
class _Condensed:
    """The horizon's QP from one starting phase: cost a^T H a + 2 (G z0 + g)^T a + const,
    force after step t = Fa[t] a + Fz[t] z0 + f[t]."""

    hess: NDArray[np.float64]
    lin_z: NDArray[np.float64]
    lin_1: NDArray[np.float64]
    force_a: NDArray[np.float64]
    force_z: NDArray[np.float64]
    force_1: NDArray[np.float64]
    hess_inv: NDArray[np.float64]


def _condense(m: _Maps, lqr: PeriodicLQRPolicy, j0: int, horizon: int, gamma: float) -> _Condensed:
    n_ph, n = m.phi.shape[0], m.phi.shape[1]
    s_mat = np.eye(n)  # z_t = S z0 + B a + c
    b_mat = np.zeros((n, horizon))
    c_vec = np.zeros(n)
    hess = np.zeros((horizon, horizon))
    lin_z = np.zeros((horizon, n))
    lin_1 = np.zeros(horizon)
    fa = np.zeros((horizon, horizon))
    fz = np.zeros((horizon, n))
    f1 = np.zeros(horizon)
    for t in range(horizon):
        j = (j0 + t) % n_ph
        # the force after step t, from z_t and a_t
        fa[t] = m.force_z[j] @ b_mat
        fa[t, t] += m.force_a[j]
        fz[t] = m.force_z[j] @ s_mat
        f1[t] = m.force_z[j] @ c_vec + m.force_1[j]
        s_mat = m.phi[j] @ s_mat
        b_mat = m.phi[j] @ b_mat
        b_mat[:, t] += m.gam[j]
        c_vec = m.phi[j] @ c_vec + m.drift[j]
        weight = gamma**t * m.q_y1
        row = b_mat[Y1]
        hess += weight * np.outer(row, row)
        hess[t, t] += gamma**t * m.r
        lin_z += weight * np.outer(row, s_mat[Y1])
        lin_1 += weight * row * c_vec[Y1]
    jh = (j0 + horizon) % n_ph
    p_h, s_h = lqr.value_matrices[jh], lqr.value_vectors[jh]
    g_h = gamma**horizon
    hess += g_h * b_mat.T @ p_h @ b_mat
    lin_z += g_h * b_mat.T @ p_h @ s_mat
    lin_1 += g_h * b_mat.T @ (p_h @ c_vec + s_h)
    hess = 0.5 * (hess + hess.T)
    return _Condensed(hess, lin_z, lin_1, fa, fz, f1, np.linalg.inv(hess))


@dataclass(frozen=True)
class _ClosedLoop:
    """The LQR's closed loop over the horizon from one starting phase: actions
    a_t = act_z z0 + act_1 and forces after each step F_t = force_z z0 + force_1."""

    act_z: NDArray[np.float64]
    act_1: NDArray[np.float64]
    force_z: NDArray[np.float64]
    force_1: NDArray[np.float64]


def _closed_loop(m: _Maps, lqr: PeriodicLQRPolicy, j0: int, horizon: int) -> _ClosedLoop:
    n_ph, n = m.phi.shape[0], m.phi.shape[1]
    c_mat, c_vec = np.eye(n), np.zeros(n)  # z_t = C z0 + c
    act_z, act_1 = np.zeros((horizon, n)), np.zeros(horizon)
    force_z, force_1 = np.zeros((horizon, n)), np.zeros(horizon)
    for t in range(horizon):
        j = (j0 + t) % n_ph
        k, f = lqr.gains[j], lqr.feedforward[j]
        act_z[t], act_1[t] = -k @ c_mat, -k @ c_vec - f
        force_z[t] = m.force_z[j] @ c_mat + m.force_a[j] * act_z[t]
        force_1[t] = m.force_z[j] @ c_vec + m.force_a[j] * act_1[t] + m.force_1[j]
        c_mat = m.phi[j] @ c_mat + np.outer(m.gam[j], act_z[t])
        c_vec = m.phi[j] @ c_vec + m.gam[j] * act_1[t] + m.drift[j]
    return _ClosedLoop(act_z, act_1, force_z, force_1)


class _FixedPatternQP:
    """An OSQP problem whose matrices keep one sparsity pattern: P's upper triangle over
    the actions, A's structural entries (the force rows' lower triangle, which holds for
    every starting phase); values are updated in place, no new setup."""

    def __init__(self, hess: NDArray[np.float64], a_dense: NDArray[np.float64], h: int) -> None:
        n = hess.shape[0]
        p_mask = np.zeros((n, n), dtype=bool)
        p_mask[:h, :h] = np.triu(np.ones((h, h), dtype=bool))
        a_mask = a_dense != 0.0
        force_rows = slice(a_dense.shape[0] - 2 * h, a_dense.shape[0] - h)
        a_mask[force_rows, :h] |= np.tril(np.ones((h, h), dtype=bool))
        # column-major order is CSC's data order
        self._p_idx = np.nonzero(p_mask.T)[::-1]
        self._a_idx = np.nonzero(a_mask.T)[::-1]
        self.shape = (n, a_dense.shape)
        self.solver: Any = None

    def _csc(self, dense: NDArray[np.float64], idx: tuple[Any, Any]) -> sp.csc_matrix:
        return sp.csc_matrix((dense[idx], idx), shape=dense.shape)

    def setup(self, hess: Any, q: Any, a_dense: Any, lo: Any, hi: Any) -> None:
        import osqp

        self.solver = osqp.OSQP()
        self.solver.setup(
            self._csc(hess, self._p_idx),
            q,
            self._csc(a_dense, self._a_idx),
            lo,
            hi,
            **OSQP_SETTINGS,
        )

    def update(self, hess: Any, q: Any, a_dense: Any, lo: Any, hi: Any) -> None:
        self.solver.update(q=q, l=lo, u=hi, Px=hess[self._p_idx], Ax=a_dense[self._a_idx])

    def solve(self, what: str) -> NDArray[np.float64]:
        res = self.solver.solve(raise_error=False)  # the status is checked here
        if res.info.status not in ("solved", "solved inaccurate"):
            raise RuntimeError(f"{what} was not solved: OSQP says {res.info.status!r}")
        return np.asarray(res.x)


class ConstrainedMPCPolicy:
    """Receding-horizon MPC on the exact maps with the action bound, the rate limit and
    the mesh-force floor (see the module docstring).

    Parameters
    ----------
    horizon : int, optional
        Steps of look-ahead; default one mesh period (``samples_per_mesh``).
    gamma : float
        Discount, the agents' 0.99 as the LQR reference's.
    floor : {"contact", "cost"}
        The force floor (:func:`force_floor`).
    """

    name = "mpc"

    def __init__(
        self, horizon: int | None = None, gamma: float = DEFAULT_GAMMA, floor: str = "contact"
    ) -> None:
        self.horizon = None if horizon is None else integer("horizon", horizon, low=1)
        self.gamma = gamma
        if floor not in FLOORS:
            raise InputError(f"floor must be one of {', '.join(FLOORS)}, got {floor!r}")
        self.floor = floor
        if floor == "cost":
            self.name = "mpc-cost"
        self.solves = 0  # steps that needed the QP solver (the rest: the LQR's action)

    def reset(self, env: Any) -> None:
        e = env.unwrapped
        self._lqr = PeriodicLQRPolicy(self.gamma)
        self._lqr.reset(env)
        self._maps = _Maps.of(env)
        self._augmented = self._lqr.augmented
        self._h = self.horizon or int(e.samples_per_mesh)
        self._rate = _rate_limit(env)
        self._floor = force_floor(env, self.floor)
        self._cache: dict[int, _Condensed] = {}
        self._loops: dict[int, _ClosedLoop] = {}
        self._last = 0.0  # the environment's last applied action (0 after a reset)
        self._solver: Any = None
        self._plan: NDArray[np.float64] | None = None
        self.solves = 0

    def _condensed(self, j0: int) -> _Condensed:
        c = self._cache.get(j0)
        if c is None:
            c = self._cache[j0] = _condense(self._maps, self._lqr, j0, self._h, self.gamma)
        return c

    def _closed(self, j0: int) -> _ClosedLoop:
        c = self._loops.get(j0)
        if c is None:
            c = self._loops[j0] = _closed_loop(self._maps, self._lqr, j0, self._h)
        return c

    def _admissible(self, a: NDArray[np.float64], force: NDArray[np.float64]) -> bool:
        rate_ok = self._rate == math.inf or (
            abs(a[0] - self._last) <= self._rate and np.all(np.abs(np.diff(a)) <= self._rate)
        )
        return bool(np.all(np.abs(a) <= 1.0) and rate_ok and np.all(force >= self._floor))

    def plan(self, z0: NDArray[np.float64], j0: int) -> NDArray[np.float64]:
        """The H actions of the plan from deviation state ``z0`` at phase ``j0``.

        The unconstrained plan is the LQR's closed loop over the horizon (the terminal
        cost is its value function): if it keeps every constraint, its first action is
        the LQR's own, computed as the LQR computes it (the same bits). Otherwise the
        condensed QP is solved.
        """
        loop = self._closed(j0)
        a = loop.act_z @ z0 + loop.act_1
        if self._admissible(a, loop.force_z @ z0 + loop.force_1):
            a[0] = -self._lqr.gains[j0] @ z0 - self._lqr.feedforward[j0]
            return a
        self.solves += 1
        c = self._condensed(j0)
        return self._solve(c, c.lin_z @ z0 + c.lin_1, z0)

    def _solve(self, c: _Condensed, q: NDArray[np.float64], z0: NDArray[np.float64]) -> Any:
        """The constrained plan, by OSQP: one solver per episode, its matrices' values
        updated on a fixed sparsity pattern (the pattern of every starting phase)."""
        h = self._h
        rate = self._rate != math.inf
        # x = (a, slack). Rows: the bounds of a, the rate (h - 1 differences), the
        # forces with their slacks, the slacks >= 0.
        hess = np.zeros((2 * h, 2 * h))
        hess[:h, :h] = 2.0 * c.hess
        q_vec = np.concatenate([2.0 * q, np.full(h, SLACK_PRICE)])
        eye, zero = np.eye(h), np.zeros((h, h))
        blocks = [[eye, zero]]
        low, high = [-np.ones(h)], [np.ones(h)]
        if rate:
            low[0][0] = max(-1.0, self._last - self._rate)
            high[0][0] = min(1.0, self._last + self._rate)
            blocks.append([eye[1:] - eye[:-1], np.zeros((h - 1, h))])
            low.append(np.full(h - 1, -self._rate))
            high.append(np.full(h - 1, self._rate))
        blocks.append([c.force_a, eye])
        low.append(self._floor - c.force_z @ z0 - c.force_1)
        high.append(np.full(h, np.inf))
        blocks.append([zero, eye])
        low.append(np.zeros(h))
        high.append(np.full(h, np.inf))
        a_dense = np.block(blocks)
        lo, hi = np.concatenate(low), np.concatenate(high)
        if self._solver is None:
            self._solver = _FixedPatternQP(hess, a_dense, h)
            self._solver.setup(hess, q_vec, a_dense, lo, hi)
        else:
            self._solver.update(hess, q_vec, a_dense, lo, hi)
        if self._plan is not None:
            shifted = np.concatenate([self._plan[1:], self._plan[-1:], np.zeros(h)])
            self._solver.solver.warm_start(x=shifted)
        x = self._solver.solve("the MPC's QP")
        return np.clip(x[:h], -1.0, 1.0)

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        j = int(info["phase"])
        x = info["augmented_state"] if self._augmented else info["state"]
        plan = self.plan(np.asarray(x, dtype=float) - self._maps.static, j)
        self._plan = plan
        u = np.float32(plan[0])
        if self._rate != math.inf:
            # The environment rate-limits the float32 it is given: stay inside in float32.
            low, high = self._last - self._rate, self._last + self._rate
            while float(u) > high:
                u = np.nextafter(u, np.float32(-np.inf))
            while float(u) < low:
                u = np.nextafter(u, np.float32(np.inf))
        self._last = float(u)
        return np.array([u], dtype=np.float32)


@dataclass(frozen=True)
class PeriodicOptimum:
    """The constrained periodic optimum: per phase the state deviation z_j (before step
    j) and the action a_j, the mean cost per step and the y1 RMS it gives, m."""

    z: NDArray[np.float64]
    actions: NDArray[np.float64]
    mean_cost: float
    y1_rms: float
    status: str


def _rigid_directions(env: Any, n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The rigid-body directions of the state (columns) and their gauge rows."""
    model = env.unwrapped.plant.model
    r = model.rigid_body_mode
    mr = model.mass_matrix @ r
    dof = r.size
    angle, rate = np.zeros(n), np.zeros(n)
    angle[:dof], rate[dof : 2 * dof] = r, r
    g_angle, g_rate = np.zeros(n), np.zeros(n)
    g_angle[:dof], g_rate[dof : 2 * dof] = mr, mr
    if model.params.load_damping > 0.0:  # the rigid speed settles: only its angle drifts
        return angle[:, None], g_angle[None, :]
    return np.stack([angle, rate], axis=1), np.stack([g_angle, g_rate])


def constrained_periodic_optimum(env: Any, floor: str = "contact") -> PeriodicOptimum:
    """The cheapest N-periodic steady state of ``env``'s current episode (see the module
    docstring), by OSQP on the condensed QP in the N actions.

    The states are eliminated: over one period z_t = S_t z_0 + B_t a + c_t, and
    periodicity of the elastic motion, z_N = z_0 up to the rigid rotation (which moves
    neither y1 nor the mesh force), with the rigid part of z_0 fixed by the gauge
    r^T M q = 0, gives z_0 affine in a; so are every z_t, the cost and the forces.
    """
    import osqp

    m = _Maps.of(env)
    n_ph, n = m.phi.shape[0], m.phi.shape[1]
    rate = _rate_limit(env)
    fmin = force_floor(env, floor)
    s_mat, b_mat, c_vec = np.eye(n), np.zeros((n, n_ph)), np.zeros(n)
    for j in range(n_ph):
        s_mat = m.phi[j] @ s_mat
        b_mat = m.phi[j] @ b_mat
        b_mat[:, j] += m.gam[j]
        c_vec = m.phi[j] @ c_vec + m.drift[j]
    # Periodic up to the rigid rotation: z_N - z_0 may move along the rigid-body mode
    # (its angle; its rate too without load damping, where a net torque accelerates the
    # train), which neither y1 nor the mesh force sees; the gauge r^T M q = 0 (and
    # r^T M q' = 0) fixes z_0's rigid part.
    drift_dirs, gauges = _rigid_directions(env, n)
    k = drift_dirs.shape[1]
    system = np.block([[np.eye(n) - s_mat, drift_dirs], [gauges, np.zeros((k, k))]])
    inv = np.linalg.inv(system)[:n, :n]  # z_0 = inv (B_N a + c_N)
    z0_a, z0_1 = inv @ b_mat, inv @ c_vec  # z_0 = z0_a a + z0_1
    # second pass: z_t = E_t a + e_t; the y1 rows after each step, the forces
    e_mat, e_vec = z0_a.copy(), z0_1.copy()
    y1_a, y1_1 = np.zeros((n_ph, n_ph)), np.zeros(n_ph)
    f_a, f_1 = np.zeros((n_ph, n_ph)), np.zeros(n_ph)
    for j in range(n_ph):
        f_a[j] = m.force_z[j] @ e_mat
        f_a[j, j] += m.force_a[j]
        f_1[j] = m.force_z[j] @ e_vec + m.force_1[j]
        e_mat = m.phi[j] @ e_mat
        e_mat[:, j] += m.gam[j]
        e_vec = m.phi[j] @ e_vec + m.drift[j]
        y1_a[j], y1_1[j] = e_mat[Y1], e_vec[Y1]  # y1 after step j
    # mean cost = (1/N) sum_j q (y1_a[j] a + y1_1[j])^2 + r a_j^2
    hess = (m.q_y1 * y1_a.T @ y1_a + m.r * np.eye(n_ph)) / n_ph
    lin = m.q_y1 * y1_a.T @ y1_1 / n_ph
    rows, low, high = [np.eye(n_ph)], [-np.ones(n_ph)], [np.ones(n_ph)]
    rows.append(f_a)
    low.append(fmin - f_1)
    high.append(np.full(n_ph, np.inf))
    if rate != math.inf:  # cyclic differences of the actions
        rows.append(np.roll(np.eye(n_ph), 1, axis=1) - np.eye(n_ph))
        low.append(np.full(n_ph, -rate))
        high.append(np.full(n_ph, rate))
    solver = osqp.OSQP()
    solver.setup(
        sp.csc_matrix(2.0 * np.triu(0.5 * (hess + hess.T))),
        2.0 * lin,
        sp.csc_matrix(np.vstack(rows)),
        np.concatenate(low),
        np.concatenate(high),
        **OSQP_SETTINGS,
    )
    res = solver.solve(raise_error=False)  # the status is checked below
    if res.info.status not in ("solved", "solved inaccurate"):
        raise RuntimeError(
            f"the periodic optimum's QP was not solved: OSQP says {res.info.status!r}"
        )
    a = np.clip(res.x, -1.0, 1.0)
    z = np.empty((n_ph, n))
    zt = z0_a @ a + z0_1
    for j in range(n_ph):
        z[j] = zt
        zt = m.phi[j] @ zt + m.gam[j] * a[j] + m.drift[j]
    y1 = y1_a @ a + y1_1
    cost = float(np.mean(m.q_y1 * y1**2 + m.r * a**2))
    return PeriodicOptimum(z, a, cost, float(np.sqrt(np.mean(y1**2))), str(res.info.status))

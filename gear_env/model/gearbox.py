"""The 6-DOF gearbox model: mass, stiffness, damping and input matrices, state space.

The single source of the model's matrices; the simulator, the environments, the
linearised analysis and the tests all build on :class:`GearboxModel`.

Coordinates (deviations from the nominal rigid rotation at constant speed)::

    q = (y1, y2, theta_m, theta_1, theta_2, theta_b)          m, m, rad, rad, rad, rad
    x = (q, dq/dt)                                             state, shape (12,)
    u = (M1, M2)                                               motor and load torque, N m

Equations of motion, M q'' + C(k) q' + K(k) q = G u, with the mesh deflection
delta = Rb1 theta_1 - Rb2 theta_2 - y1 + y2 = e . q, and

    K(k) = K0 + k e e^T,  C(k) = C0 + mu k e e^T,  e = (-1, 1, 0, Rb1, -Rb2, 0).

K0 holds the bearings (k_r on y1 and y2) and the couplings (k_c between theta_m and
theta_1 and between theta_2 and theta_b); C0 the same with c_r and c_c. G has +1 for M1
on theta_m and -1 for M2 on theta_b. See docs/model.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gear_env.model.params import GearboxParams

__all__ = ["DOF_NAMES", "INPUT_NAMES", "STATE_NAMES", "GearboxModel", "is_oscillatory"]

DOF_NAMES = ("y1", "y2", "theta_m", "theta_1", "theta_2", "theta_b")
STATE_NAMES = DOF_NAMES + tuple(f"{n}_dot" for n in DOF_NAMES)
INPUT_NAMES = ("motor_torque", "load_torque")
N_DOF = len(DOF_NAMES)
N_STATE = len(STATE_NAMES)

Y1, Y2, TH_M, TH_1, TH_2, TH_B = range(N_DOF)


def is_oscillatory(poles: NDArray[np.complex128]) -> NDArray[np.bool_]:
    """Which poles belong to vibration modes: a complex pair, not the rigid-body zero.

    The one criterion of the package (the study's natural frequencies, the baselines'
    modal table): Im > 1e-6 |lambda| and |lambda| > 1 1/s.
    """
    lam = np.asarray(poles)
    return (np.abs(lam.imag) > 1e-6 * np.abs(lam)) & (np.abs(lam) > 1.0)


@dataclass(frozen=True)
class GearboxModel:
    """Matrices of the 6-DOF spur gearbox for one set of parameters.

    Parameters
    ----------
    params : GearboxParams
        Physical parameters.

    Examples
    --------
    >>> model = GearboxModel(GearboxParams.paper().balanced())
    >>> model.state_matrix(8e8).shape
    (12, 12)
    """

    params: GearboxParams

    # ------------------------------------------------------------------ matrices
    @cached_property
    def mass_matrix(self) -> NDArray[np.float64]:
        """M = diag(m1, m2, I_m, I_1, I_2, I_b), kg and kg m^2."""
        p = self.params
        return np.diag(
            [
                p.pinion_mass,
                p.gear_mass,
                p.motor_inertia,
                p.pinion_inertia,
                p.gear_inertia,
                p.load_inertia,
            ]
        )

    @cached_property
    def mesh_vector(self) -> NDArray[np.float64]:
        """e = d(delta)/dq = (-1, 1, 0, Rb1, -Rb2, 0), m/m and m/rad."""
        p = self.params
        e = np.zeros(N_DOF)
        e[Y1], e[Y2], e[TH_1], e[TH_2] = -1.0, 1.0, p.base_radius_pinion, -p.base_radius_gear
        return e

    def _structure(self, bearing: float, coupling: float) -> NDArray[np.float64]:
        mat = np.zeros((N_DOF, N_DOF))
        mat[Y1, Y1] = mat[Y2, Y2] = bearing
        for i, j in ((TH_M, TH_1), (TH_2, TH_B)):
            mat[i, i] += coupling
            mat[j, j] += coupling
            mat[i, j] -= coupling
            mat[j, i] -= coupling
        return mat

    @cached_property
    def structural_stiffness(self) -> NDArray[np.float64]:
        """K0: bearings and couplings, N/m and N m/rad."""
        p = self.params
        return self._structure(p.bearing_stiffness, p.coupling_stiffness)

    @cached_property
    def structural_damping(self) -> NDArray[np.float64]:
        """C0: bearings, couplings and the load's speed dependence, N s/m and N m s/rad."""
        p = self.params
        c0 = self._structure(p.bearing_damping, p.coupling_damping)
        c0[TH_B, TH_B] += p.load_damping
        return c0

    @cached_property
    def mesh_outer(self) -> NDArray[np.float64]:
        """e e^T, the shape the mesh adds to K (times k) and to C (times mu k)."""
        return np.outer(self.mesh_vector, self.mesh_vector)

    def stiffness_matrix(self, k: float) -> NDArray[np.float64]:
        """K(k) = K0 + k e e^T for mesh stiffness ``k`` (N/m); symmetric."""
        return self.structural_stiffness + k * self.mesh_outer

    def damping_matrix(self, k: float) -> NDArray[np.float64]:
        """C(k) = C0 + mu k e e^T for mesh stiffness ``k`` (N/m); symmetric."""
        return self.structural_damping + self.params.mesh_damping_factor * k * self.mesh_outer

    @cached_property
    def force_matrix(self) -> NDArray[np.float64]:
        """G, shape (6, 2): generalised forces of (M1, M2); M2 resists the rotation."""
        g = np.zeros((N_DOF, 2))
        g[TH_M, 0] = 1.0
        g[TH_B, 1] = -1.0
        return g

    @cached_property
    def nominal_input(self) -> NDArray[np.float64]:
        """u0 = (M1, M2), N m."""
        return np.array([self.params.motor_torque, self.params.load_torque])

    @cached_property
    def _minv(self) -> NDArray[np.float64]:
        return np.diag(1.0 / np.diag(self.mass_matrix))

    @cached_property
    def state_matrix_parts(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A0, A1) with A(k) = A0 + k A1: the state matrix is affine in the stiffness.

        A1 is built directly, not as A(1) - A(0): its damping entries (mu/m ~ 1e-6) would
        drown in the rounding of the coupling damping (c_c/I ~ 1e9).
        """
        z, eye = np.zeros((N_DOF, N_DOF)), np.eye(N_DOF)
        minv = self._minv
        a0 = np.block(
            [[z, eye], [-minv @ self.structural_stiffness, -minv @ self.structural_damping]]
        )
        mo = minv @ self.mesh_outer
        a1 = np.block([[z, z], [-mo, -self.params.mesh_damping_factor * mo]])
        return a0, a1

    def state_matrix(self, k: float) -> NDArray[np.float64]:
        """A(k) = [[0, I], [-M^-1 K(k), -M^-1 C(k)]], shape (12, 12), 1/s and 1/s^2."""
        a0, a1 = self.state_matrix_parts
        return a0 + k * a1

    def natural_frequencies(self, k: float) -> NDArray[np.float64]:
        """Undamped natural frequencies |lambda| / 2 pi of the vibration modes of A(k), Hz.

        One per complex pair (the upper pole), sorted; overdamped poles and the
        rigid-body pair are left out (:func:`is_oscillatory`).
        """
        lam = np.linalg.eigvals(self.state_matrix(k))
        osc = lam[is_oscillatory(lam) & (lam.imag > 0)]
        return np.sort(np.abs(osc)) / (2.0 * np.pi)

    @cached_property
    def input_matrix(self) -> NDArray[np.float64]:
        """B = [[0], [M^-1 G]], shape (12, 2), for u = (M1, M2)."""
        return np.vstack([np.zeros((N_DOF, 2)), self._minv @ self.force_matrix])

    # ------------------------------------------------------------------ rigid body
    @cached_property
    def rigid_body_mode(self) -> NDArray[np.float64]:
        """Null vector of K: the train turning rigidly, unit motor rotation.

        Also a null vector of C unless the load torque depends on speed
        (``load_damping`` > 0), which damps the rigid rotation.
        """
        r = np.zeros(N_DOF)
        ratio = self.params.base_radius_pinion / self.params.base_radius_gear
        r[TH_M], r[TH_1], r[TH_2], r[TH_B] = 1.0, 1.0, ratio, ratio
        return r

    def _rigid_rates(self, u: NDArray[np.float64]) -> tuple[float, float]:
        """(acceleration a, speed deviation w) of the rigid rotation under torques u.

        Without load damping the net torque accelerates the train uniformly
        (a = r^T G u / r^T M r, w = 0); with it the train settles at the speed deviation
        w = r^T G u / r^T C r where the load's speed dependence balances the net torque
        (a = 0).
        """
        r = self.rigid_body_mode
        torque = float(r @ self.force_matrix @ u)
        # r^T C r, exactly: the couplings' and bearings' terms cancel identically (and
        # would leave rounding of c_c ~ 5e5 if summed as a quadratic form).
        damping = self.params.load_damping * r[TH_B] ** 2
        if damping > 0.0:
            return 0.0, torque / damping
        return torque / float(r @ self.mass_matrix @ r), 0.0

    @cached_property
    def rigid_body_acceleration(self) -> float:
        """Motor-shaft angular acceleration of the whole train under u0, rad/s^2.

        Zero for balanced torques (M2 = M1 Rb2/Rb1) or with load damping; negative for
        the paper's Table 1.
        """
        return self._rigid_rates(self.nominal_input)[0]

    @cached_property
    def rigid_body_speed(self) -> float:
        """Steady motor-shaft speed deviation under u0 with load damping, rad/s (else 0)."""
        return self._rigid_rates(self.nominal_input)[1]

    def rigid_body_motion(
        self, t: ArrayLike, torques: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The rigid part x_r(t) of the steady motion under constant torques, x_r(0) = 0.

        Without load damping x_r = (r a t^2/2, r a t), a uniformly accelerating train;
        with it x_r = (r w t, 0), the angle drifting at the settled speed deviation w
        (that speed itself is part of :meth:`static_state`). In both cases the model's
        maps carry it exactly: x_r(t + h) = Phi(h) x_r(t) + x_r(h). Shape (..., 12).
        """
        u = self.nominal_input if torques is None else np.asarray(torques, dtype=float)
        r = self.rigid_body_mode
        a, w = self._rigid_rates(u)
        t = np.asarray(t, dtype=float)[..., None]
        return np.concatenate([(0.5 * a * t**2 + w * t) * r, a * t * r], axis=-1)

    def rigid_body_forcing(self, torques: ArrayLike | None = None) -> NDArray[np.float64]:
        """Constant c with z' = A z + B u - c for z = x - x_r(t), shape (12,)."""
        u = self.nominal_input if torques is None else np.asarray(torques, dtype=float)
        r = self.rigid_body_mode
        a, w = self._rigid_rates(u)
        return np.concatenate([w * r, a * r])

    # ------------------------------------------------------------------ static state
    def static_state(self, k: float, torques: ArrayLike | None = None) -> NDArray[np.float64]:
        """Quasi-static state under constant torques and constant mesh stiffness ``k``.

        Solves K(k) q = G u - M r a - C r w with r^T M q = 0, for the rigid acceleration
        a and speed deviation w of :meth:`_rigid_rates`: the elastic deflections of a
        train that turns rigidly (both zero when the torques balance, so q is then the
        static preload). Speed deviations are r w (zero but with load damping and
        unbalanced torques). The gauge r^T M q = 0 removes the rigid rotation.

        Parameters
        ----------
        k : float
            Mesh stiffness, N/m (the simulator uses the mean k_m).
        torques : array_like, optional
            (M1, M2) in N m; default the nominal torques.

        Returns
        -------
        ndarray, shape (12,)
        """
        u = self.nominal_input if torques is None else np.asarray(torques, dtype=float)
        r = self.rigid_body_mode
        a, w = self._rigid_rates(u)
        mr = self.mass_matrix @ r
        aug = np.zeros((N_DOF + 1, N_DOF + 1))
        aug[:N_DOF, :N_DOF] = self.stiffness_matrix(k)
        aug[:N_DOF, N_DOF] = mr
        aug[N_DOF, :N_DOF] = mr
        load = self.force_matrix @ u - mr * a - self.structural_damping @ r * w
        q = np.linalg.solve(aug, np.concatenate([load, [0.0]]))[:N_DOF]
        return np.concatenate([q, w * r])

    # ------------------------------------------------------------------ outputs
    def mesh_deflection(self, states: ArrayLike) -> NDArray[np.float64]:
        """delta = e . q for states of shape (..., 12), m (the DTE along the line of action)."""
        return np.asarray(states)[..., :N_DOF] @ self.mesh_vector

    def mesh_deflection_rate(self, states: ArrayLike) -> NDArray[np.float64]:
        """d(delta)/dt = e . q' for states of shape (..., 12), m/s."""
        return np.asarray(states)[..., N_DOF:] @ self.mesh_vector

    def mesh_force(self, states: ArrayLike, k: ArrayLike) -> NDArray[np.float64]:
        """Dynamic mesh force k delta + mu k delta' along the line of action, N."""
        k = np.asarray(k, dtype=float)
        return k * (
            self.mesh_deflection(states)
            + self.params.mesh_damping_factor * self.mesh_deflection_rate(states)
        )

    def _elastic_coordinates(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """(y1, y2, theta_m - theta_1, theta_2 - theta_b) for q of shape (..., 6)."""
        return np.stack(
            [q[..., Y1], q[..., Y2], q[..., TH_M] - q[..., TH_1], q[..., TH_2] - q[..., TH_B]],
            axis=-1,
        )

    def energy(self, states: ArrayLike, k: ArrayLike) -> NDArray[np.float64]:
        """Stored energy 1/2 q'^T M q' + 1/2 q^T K(k) q of the deviation motion, J.

        The potential is summed spring by spring (bearings, couplings, mesh), which
        equals 1/2 q^T K q without its cancellation when the train has turned far.
        """
        x = np.asarray(states, dtype=float)
        q, v = x[..., :N_DOF], x[..., N_DOF:]
        p = self.params
        kinetic = 0.5 * (v**2 @ np.diag(self.mass_matrix))
        s = self._elastic_coordinates(q) ** 2
        springs = p.bearing_stiffness * (s[..., 0] + s[..., 1])
        springs = springs + p.coupling_stiffness * (s[..., 2] + s[..., 3])
        return kinetic + 0.5 * (springs + np.asarray(k) * (q @ self.mesh_vector) ** 2)

    def dissipation_rate(self, states: ArrayLike, k: ArrayLike) -> NDArray[np.float64]:
        """Power dissipated q'^T C(k) q', W; summed damper by damper (never negative)."""
        x = np.asarray(states, dtype=float)
        p = self.params
        s = self._elastic_coordinates(x[..., N_DOF:]) ** 2
        rate = p.bearing_damping * (s[..., 0] + s[..., 1])
        rate = rate + p.coupling_damping * (s[..., 2] + s[..., 3])
        rate = rate + p.load_damping * x[..., N_DOF + TH_B] ** 2
        mesh = p.mesh_damping_factor * np.asarray(k) * self.mesh_deflection_rate(x) ** 2
        return rate + mesh

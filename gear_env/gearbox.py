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

from gear_env.params import GearboxParams

__all__ = ["DOF_NAMES", "INPUT_NAMES", "STATE_NAMES", "GearboxModel"]

DOF_NAMES = ("y1", "y2", "theta_m", "theta_1", "theta_2", "theta_b")
STATE_NAMES = DOF_NAMES + tuple(f"{n}_dot" for n in DOF_NAMES)
INPUT_NAMES = ("motor_torque", "load_torque")
N_DOF = len(DOF_NAMES)
N_STATE = len(STATE_NAMES)

Y1, Y2, TH_M, TH_1, TH_2, TH_B = range(N_DOF)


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
        """C0: bearings and couplings, N s/m and N m s/rad."""
        p = self.params
        return self._structure(p.bearing_damping, p.coupling_damping)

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

    @cached_property
    def input_matrix(self) -> NDArray[np.float64]:
        """B = [[0], [M^-1 G]], shape (12, 2), for u = (M1, M2)."""
        return np.vstack([np.zeros((N_DOF, 2)), self._minv @ self.force_matrix])

    # ------------------------------------------------------------------ rigid body
    @cached_property
    def rigid_body_mode(self) -> NDArray[np.float64]:
        """Null vector of K and C: the train turning rigidly, unit motor rotation."""
        r = np.zeros(N_DOF)
        ratio = self.params.base_radius_pinion / self.params.base_radius_gear
        r[TH_M], r[TH_1], r[TH_2], r[TH_B] = 1.0, 1.0, ratio, ratio
        return r

    @cached_property
    def rigid_body_acceleration(self) -> float:
        """Motor-shaft angular acceleration of the whole train under u0, rad/s^2.

        Zero for balanced torques (M2 = M1 Rb2/Rb1); negative for the seed's Table 1.
        """
        return self._rigid_acceleration(self.nominal_input)

    def _rigid_acceleration(self, u: NDArray[np.float64]) -> float:
        r = self.rigid_body_mode
        return float(r @ self.force_matrix @ u / (r @ self.mass_matrix @ r))

    def rigid_body_motion(
        self, t: ArrayLike, torques: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """Rigid rotation under constant torques from rest: x_r(t) = (r a t^2/2, r a t).

        An exact solution of the model with constant torques (it stretches no spring and
        no damper); zero for balanced torques. Shape (..., 12) for t of shape (...).
        """
        u = self.nominal_input if torques is None else np.asarray(torques, dtype=float)
        r = self.rigid_body_mode
        a = self._rigid_acceleration(u)
        t = np.asarray(t, dtype=float)[..., None]
        return np.concatenate([0.5 * a * t**2 * r, a * t * r], axis=-1)

    # ------------------------------------------------------------------ static state
    def static_state(self, k: float, torques: ArrayLike | None = None) -> NDArray[np.float64]:
        """Quasi-static state under constant torques and constant mesh stiffness ``k``.

        Solves K(k) q = G u - M r a with r^T M q = 0: the elastic deflections of a train
        that turns rigidly with acceleration a = r^T G u / (r^T M r) (zero when the
        torques balance, so q is then the static preload). Velocities are the nominal
        ones (zero deviation). The gauge r^T M q = 0 removes the rigid rotation.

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
        mr = self.mass_matrix @ self.rigid_body_mode
        aug = np.zeros((N_DOF + 1, N_DOF + 1))
        aug[:N_DOF, :N_DOF] = self.stiffness_matrix(k)
        aug[:N_DOF, N_DOF] = mr
        aug[N_DOF, :N_DOF] = mr
        rhs = np.concatenate([self.force_matrix @ u, [0.0]])
        q = np.linalg.solve(aug, rhs)[:N_DOF]
        return np.concatenate([q, np.zeros(N_DOF)])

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
        mesh = p.mesh_damping_factor * np.asarray(k) * self.mesh_deflection_rate(x) ** 2
        return rate + mesh

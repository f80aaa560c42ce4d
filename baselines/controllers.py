"""Classical controllers for ``SpurGear-v0`` torque mode, behind one interface.

Every policy is bound to an environment after its reset (``policy.reset(env)``: it reads
the operating point's exact maps from ``env.unwrapped.plant``) and then maps
``(obs, info)`` to an action in the environment's units (torque / max_torque; values
beyond +-1 are clipped by the environment and counted as saturated). Model-based
policies read the full physical state ``info["state"]`` and the mesh phase
``info["phase"]``.

- :class:`ZeroPolicy`: open loop.
- :class:`LQRPolicy`: ``control.dlqr`` on the averaged (mean-stiffness) model discretised
  at the control period (``control.c2d``, zero-order hold), with the reward's weights and
  discount: the LQR that is optimal if the stiffness did not vary.
- :class:`FeedforwardPolicy`: harmonic feed-forward locked to the mesh phase: per mesh
  harmonic, the torque that cancels the open-loop y1 harmonic through the averaged
  model's discrete frequency response (python-control), refined by fixed-point
  iterations on the exact periodic response.
- :class:`PeriodicLQRPolicy`: discrete-time periodic LQR with feed-forward on the exact
  per-phase maps, with the agents' discount: for the reward (a quadratic cost on the
  state after each step plus a quadratic action cost), with the action bound inactive,
  no policy does better.
- :class:`NominalPeriodicLQRPolicy`: the same designed on the nominal model at the
  observed contexts (hidden scales and faults at their nominal values).
"""

from __future__ import annotations

from typing import Any, Protocol

import control
import numpy as np
from numpy.typing import NDArray

from baselines.linear import averaged_system
from gear_env.dynamics.propagation import periodic_fixed_point
from gear_env.envs.actuator import AugmentedSystem, augment
from gear_env.envs.plant import Plant
from gear_env.model.gearbox import N_STATE, Y1

__all__ = [
    "POLICIES",
    "FeedforwardPolicy",
    "LQRPolicy",
    "NominalPeriodicLQRPolicy",
    "PeriodicLQRPolicy",
    "Policy",
    "ZeroPolicy",
    "periodic_response",
    "state_sizes",
]

#: Discount factor the agents train with (Stable-Baselines3's default gamma).
DEFAULT_GAMMA = 0.99
#: The periodic Riccati recursion stops when a period changes no action by more than
#: this (action units) on states of their open-loop size.
ACTION_TOLERANCE = 1e-9


class Policy(Protocol):
    """What :func:`baselines.evaluate.evaluate` needs of a controller."""

    name: str

    def reset(self, env: Any) -> None: ...

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]: ...


def cost_weights(env: Any) -> tuple[NDArray[np.float64], float]:
    """Q (on the state after a step) and R of the environment's reward."""
    e = env.unwrapped
    q = np.zeros((N_STATE, N_STATE))
    q[Y1, Y1] = e.vibration_weight / e.y1_rms_ref**2
    return q, e.action_weight


def state_sizes(p: Plant, system: AugmentedSystem) -> NDArray[np.float64]:
    """Typical size of each entry of the augmented state: the open-loop orbit's largest
    deviation from the static state, a full-scale torque for the lag, one action unit for
    a pending command."""
    size = np.ones(system.n_states)
    size[:N_STATE] = np.abs(p.orbit - p.static).max(axis=0)
    if system.actuator.n_lag:
        size[N_STATE] = p.max_torque
    return size


class ZeroPolicy:
    """Open loop: no torque correction."""

    name = "zero"

    def reset(self, env: Any) -> None:
        pass

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        return np.zeros(1, dtype=np.float32)


class LQRPolicy:
    """Discounted LQR on the averaged model at the control period.

    The stage cost is the reward's: x'^T Q x' + R a^2 on the state x' after the step,
    x' = A x + B a, i.e. x^T (A^T Q A) x + 2 x^T (A^T Q B) a + a (R + B^T Q B) a, passed
    to ``control.dlqr`` with its cross term; the discount gamma enters as sqrt(gamma)
    on A and B. The state is the deviation from the static state; the rigid rotation,
    invisible to the cost, gets no feedback.
    """

    name = "lqr"

    def __init__(self, gamma: float = DEFAULT_GAMMA) -> None:
        self.gamma = gamma
        self.gain: NDArray[np.float64] | None = None

    def discrete_model(self, env: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(A_d, B_d) of the averaged model, ZOH at the control period, B_d per unit action.

        With an actuator the model is augmented as the environment is (the lag's torque
        as a state of the continuous model before the ZOH discretisation, then the
        register of pending commands): its state is the environment's augmented state.
        """
        e = env.unwrapped
        p: Plant = e.plant
        sys = averaged_system(p.model.params, p.point.contact_ratio, p.mesh.mean)
        h = 1.0 / (p.point.mesh_frequency * p.samples_per_mesh)
        sys = sys[:, "motor_torque"]
        act = e.actuator
        if act.cutoff is not None:
            # [x; tau]' = [[A, B], [0, -w]] [x; tau] + [0; w] c: tau in N m, as in the env
            w = 2.0 * np.pi * act.cutoff
            a_c, b_c = np.asarray(sys.A), np.asarray(sys.B)
            a_aug = np.zeros((N_STATE + 1, N_STATE + 1))
            a_aug[:N_STATE, :N_STATE] = a_c
            a_aug[:N_STATE, N_STATE] = b_c[:, 0]
            a_aug[N_STATE, N_STATE] = -w
            b_aug = np.zeros((N_STATE + 1, 1))
            b_aug[N_STATE, 0] = w
            c_aug = np.hstack([np.asarray(sys.C), np.zeros((np.asarray(sys.C).shape[0], 1))])
            sys = control.ss(a_aug, b_aug, c_aug, np.zeros((c_aug.shape[0], 1)))
        d = control.c2d(sys, h, method="zoh")
        a_d, b_d = np.asarray(d.A), np.asarray(d.B)[:, 0] * p.max_torque
        n = a_d.shape[0]
        if act.delay:
            big = np.zeros((n + act.delay, n + act.delay))
            big[:n, :n] = a_d
            big[:n, n] = b_d
            for i in range(act.delay - 1):
                big[n + i, n + i + 1] = 1.0
            b_big = np.zeros(n + act.delay)
            b_big[-1] = 1.0
            a_d, b_d = big, b_big
        return a_d, b_d

    def reset(self, env: Any) -> None:
        e = env.unwrapped
        a, b = self.discrete_model(env)
        n_x = a.shape[0]
        q = np.zeros((n_x, n_x))
        q[:N_STATE, :N_STATE], r = cost_weights(env)
        b = b[:, None]
        g = np.sqrt(self.gamma)
        qe = a.T @ q @ a
        k, _, _ = control.dlqr(g * a, g * b, 0.5 * (qe + qe.T), r + b.T @ q @ b, a.T @ q @ b)
        self.gain = np.asarray(k)[0]
        self.static = np.zeros(n_x)
        self.static[:N_STATE] = e.plant.static
        self.augmented = not e.actuator.ideal

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        x = info["augmented_state"] if self.augmented else info["state"]
        u = -self.gain @ (x - self.static)
        return np.array([u], dtype=np.float32)


def periodic_response(
    p: Plant, actions: NDArray[np.float64], system: AugmentedSystem | None = None
) -> NDArray[np.float64]:
    """Periodic steady state under a phase-locked action sequence, states at each phase.

    ``actions[j]`` is held over control period j; returns x_j (start of period j),
    shape (n_phases, 12), with the rigid rotation's gauge r^T M q = 0
    (:func:`gear_env.dynamics.propagation.periodic_fixed_point`). With the ``system`` of
    an actuator (:func:`gear_env.envs.actuator.augment`) the actuator's states, which the
    plant does not feed back, are solved first for their own periodic orbit (their map
    is stable: a lag and a shift register); they then force the plant.
    """
    n = p.n_phases
    forcing = p.step_drift + actions[:, None] * p.step_action
    if system is not None and not system.actuator.ideal:
        k = system.n_plant
        phi_a = system.step_state[:, k:, k:]
        g_a = system.step_action[:, k:]
        m, c = np.eye(phi_a.shape[1]), np.zeros(phi_a.shape[1])
        for j in range(n):
            m, c = phi_a[j] @ m, phi_a[j] @ c + g_a[j] * actions[j]
        xa = np.linalg.solve(np.eye(m.shape[0]) - m, c)
        forcing = np.empty((n, N_STATE))
        for j in range(n):
            forcing[j] = (
                system.step_state[j, :k, k:] @ xa
                + system.step_drift[j, :k]
                + system.step_action[j, :k] * actions[j]
            )
            xa = phi_a[j] @ xa + g_a[j] * actions[j]
    phi, drift = np.eye(N_STATE), np.zeros(N_STATE)
    for j in range(n):
        phi = p.step_state[j] @ phi
        drift = p.step_state[j] @ drift + forcing[j]
    rigid_end = p.model.rigid_body_motion(p.mesh.period / p.point.mesh_frequency)
    z = periodic_fixed_point(phi, drift, p.model, rigid_end)
    out = np.empty((n, N_STATE))
    x = z
    for j in range(n):
        out[j] = x
        x = p.step_state[j] @ x + forcing[j]
    return out


class FeedforwardPolicy:
    """Phase-locked harmonic feed-forward that cancels the y1 harmonics.

    For mesh harmonics h = 1..``n_harmonics`` the open-loop periodic y1 has complex
    amplitudes Y_h (DFT over one period of control phases). The averaged model's
    discrete-time frequency response G(e^{i h w T}) from the action to y1
    (``control.frequency_response`` of the ZOH model) gives the action harmonic
    U_h = -Y_h / G_h. Because the real system's stiffness varies, the result is refined
    by ``iterations`` fixed-point steps on the exact periodic response:
    U_h <- U_h - Y_h(residual) / G_h.

    With an actuator, G_h includes the current loop's first-order response and the
    delay, the periodic response is the augmented system's, and the harmonics are
    weighted by the reward (``action_weighted``, by default on exactly when the actuator
    is not ideal): each step then moves U_h towards the minimiser of
    w_v |Y_h|^2 / y1_rms_ref^2 + w_a |U_h|^2, U_h <- U_h - (conj(G_h) Y_h + rho U_h) /
    (|G_h|^2 + rho), rho = w_a y1_rms_ref^2 / w_v, so that harmonics the current loop
    attenuates are not bought with torque the reward prices above their vibration. With
    the ideal actuator rho is negligible beside |G_h|^2 (the published v0 tables are
    kept unweighted).
    """

    name = "feedforward"

    def __init__(
        self, n_harmonics: int = 8, iterations: int = 20, action_weighted: bool | None = None
    ) -> None:
        self.n_harmonics = n_harmonics
        self.iterations = iterations
        self.action_weighted = action_weighted
        self.schedule: NDArray[np.float64] | None = None

    def reset(self, env: Any) -> None:
        e = env.unwrapped
        p: Plant = e.plant
        spm = p.samples_per_mesh
        n = min(self.n_harmonics, spm // 2 - 1)
        h = 1.0 / (p.point.mesh_frequency * spm)
        sys = averaged_system(p.model.params, p.point.contact_ratio, p.mesh.mean)
        sys = sys[["y1"], ["motor_torque"]]
        d = control.c2d(sys, h, method="zoh")
        omega = 2 * np.pi * p.point.mesh_frequency * np.arange(1, n + 1)
        g = control.frequency_response(d, omega=omega).complex.reshape(-1) * p.max_torque
        act = e.actuator
        if act.cutoff is not None:  # the current loop's first-order response
            g = g / (1.0 + 1j * omega / (2.0 * np.pi * act.cutoff))
        g = g * np.exp(-1j * omega * h * act.delay)  # commands act `delay` periods late
        # Mesh harmonics over all control phases (a pinion revolution with a faulted
        # tooth, whose shaft-rate sidebands this policy leaves alone).
        k = np.arange(p.n_phases)
        basis = np.exp(2j * np.pi * np.outer(np.arange(1, n + 1), k) / spm)  # (n, n_phases)
        weighted = self.action_weighted
        if weighted is None:
            weighted = not act.ideal
        rho = e.action_weight * e.y1_rms_ref**2 / e.vibration_weight if weighted else 0.0
        coeffs = np.zeros(n, dtype=complex)
        actions = np.zeros(p.n_phases)
        for _ in range(self.iterations + 1):
            y1 = periodic_response(p, actions, e.system)[:, Y1]
            resid = 2.0 * (np.conj(basis) @ y1) / p.n_phases  # complex harmonic amplitudes
            if weighted:
                coeffs -= (np.conj(g) * resid + rho * coeffs) / (np.abs(g) ** 2 + rho)
            else:
                coeffs -= resid / g
            actions = np.real(coeffs @ basis)
        self.schedule = actions

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        return np.array([self.schedule[info["phase"]]], dtype=np.float32)


class PeriodicLQRPolicy:
    """Discounted periodic LQR with feed-forward on the exact per-phase maps.

    With z = x - x_s (deviation from the static state), the environment's dynamics are
    z' = Phi_j z + Gamma_j a + d_j, d_j = Phi_j x_s + drift_j - x_s, and the reward is
    -(z'^T Q z' + R a^2). The value V_j(z) = z^T P_j z + 2 s_j^T z + c_j obeys, with
    W = Q + gamma P_{j+1},

        a = -K_j z - f_j,  K_j = (R + G^T W G)^-1 G^T W Phi,
        f_j = (R + G^T W G)^-1 G^T (W d + gamma s_{j+1}),
        P_j = Phi^T W (Phi - G K_j),  s_j = Phi^T (W (d - G f_j) + gamma s_{j+1}),

    iterated backwards over periods until P and s repeat (``tol``). For this quadratic
    reward and dynamics, and with the action bound inactive, it is the optimal policy.
    (gear_env 0.1.0 used (Phi - G K_j)^T in place of Phi^T in s_j, which drops the
    action cost's linear term R K_j^T f_j from s: the feed-forward was then suboptimal,
    by 0.003 dB on the rectangular stiffness but 5 dB on the geometric one; a test now
    checks that no perturbed policy does better.)
    With an actuator (:mod:`gear_env.envs.actuator`) the same recursion runs on the
    augmented state X = (x, lag torque, pending commands), whose static value is
    (x_s, 0, 0), and the policy reads ``info["augmented_state"]``.
    """

    name = "periodic-lqr"

    def __init__(self, gamma: float = DEFAULT_GAMMA, tol: float = 1e-11, max_periods: int = 5000):
        self.gamma = gamma
        self.tol = tol
        self.max_periods = max_periods

    def reset(self, env: Any) -> None:
        e = env.unwrapped
        self.design(env, e.plant, e.system)

    def design(self, env: Any, p: Plant, system: AugmentedSystem) -> None:
        """Solve the recursion for plant ``p`` with actuator ``system`` (the env's own, or
        a model of them: :class:`baselines.output_feedback.PeriodicLQGPolicy`)."""
        n_x = system.n_states
        q = np.zeros((n_x, n_x))
        q[:N_STATE, :N_STATE], r = cost_weights(env)
        spm, gamma = p.n_phases, self.gamma  # one period of the plant's control phases
        xs = np.zeros(n_x)
        xs[:N_STATE] = p.static
        d = np.einsum("jab,b->ja", system.step_state, xs) + system.step_drift - xs
        s_next = np.zeros(n_x)
        p_next = np.zeros((n_x, n_x))
        gains = np.zeros((spm, n_x))
        ff = np.zeros(spm)
        self.augmented = not system.actuator.ideal
        # The gains' change times the state sizes is a change of the action, checked
        # besides P and s, whose entries span 20 decades once the lag's torque (N m)
        # joins the metres.
        size = state_sizes(p, system)
        values = np.zeros((spm, n_x, n_x))
        vectors = np.zeros((spm, n_x))
        for _ in range(self.max_periods):
            p_start, s_start = p_next.copy(), s_next.copy()
            gains_start, ff_start = gains.copy(), ff.copy()
            for j in reversed(range(spm)):
                phi, g = system.step_state[j], system.step_action[j]
                w = q + gamma * p_next
                wg = w @ g
                denom = r + g @ wg
                k = (wg @ phi) / denom
                f = (wg @ d[j] + gamma * g @ s_next) / denom
                closed = phi - np.outer(g, k)
                p_next = phi.T @ w @ closed
                p_next = 0.5 * (p_next + p_next.T)
                s_next = phi.T @ (w @ (d[j] - g * f) + gamma * s_next)
                gains[j], ff[j] = k, f
                values[j], vectors[j] = p_next, s_next
            change = max(
                np.abs(p_next - p_start).max() / max(np.abs(p_next).max(), 1e-300),
                np.abs(s_next - s_start).max() / max(np.abs(s_next).max(), 1e-300),
            )
            action_change = max(
                float((np.abs(gains - gains_start) @ size).max()),
                float(np.abs(ff - ff_start).max()),
            )
            if change < self.tol and action_change < ACTION_TOLERANCE:
                break
        else:
            raise RuntimeError("periodic Riccati recursion did not converge")
        self.gains, self.feedforward, self.static = gains, ff, xs
        self.value_matrix = p_next
        # The cost-to-go from phase j, V_j(z) = z^T P_j z + 2 s_j^T z + const (z = X - X_s):
        # an MPC's terminal cost (baselines.oracle).
        self.value_matrices, self.value_vectors = values, vectors

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        j = info["phase"]
        x = info["augmented_state"] if self.augmented else info["state"]
        u = -self.gains[j] @ (x - self.static) - self.feedforward[j]
        return np.array([u], dtype=np.float32)


class NominalPeriodicLQRPolicy(PeriodicLQRPolicy):
    """The periodic LQR designed on the nominal model: what a state-feedback controller
    can have when the model is not known exactly.

    :class:`PeriodicLQRPolicy` designed at each reset on the plant of
    ``env.unwrapped.known_point()`` (the observed contexts at their values, the hidden
    ones, such as the stiffness and damping scales or a fault's size, at their nominal
    values) with the task's actuator, then acting on the true state of ``info``. Its set
    point is the nominal static state moved by the difference between the open-loop
    orbit's mean and the model's: the gearbox runs in open loop before the controller
    starts, where its full state is observed. Without that shift a hidden scale's
    static mismatch (1e-6 m, 2e-5 rad), times the large gains, separates the teeth.
    Where nothing is hidden it is the periodic LQR itself.
    """

    name = "nominal-lqr"

    def reset(self, env: Any) -> None:
        e = env.unwrapped
        p = e.model_plant(e.known_point())
        self.design(env, p, augment(p, e.actuator))
        # The set point: the nominal static state moved by the open loop's measured mean
        # less the model's (the gearbox runs in open loop before the controller starts,
        # where its full state is observed).
        shift = e.plant.orbit.mean(axis=0) - p.orbit.mean(axis=0)
        self.static = self.static.copy()
        self.static[:N_STATE] += shift


POLICIES = {
    "zero": ZeroPolicy,
    "lqr": LQRPolicy,
    "feedforward": FeedforwardPolicy,
    "periodic-lqr": PeriodicLQRPolicy,
}

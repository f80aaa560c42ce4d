"""Controllers that act on what the sensors give: a periodic LQG and a filtered-x LMS.

The full-state controllers of :mod:`baselines.controllers` read the true state and the
true plant from ``info`` and the environment. These two use only the observation and a
model a real controller can have: the nominal gearbox (Table 1) at the observed
contexts (:meth:`gear_env.envs.core.SpurGearTask.known_point`; hidden model uncertainty
stays hidden) with the environment's actuator.

- :class:`PeriodicLQGPolicy` (``lqg``, sensor observation only): the periodic LQR of
  :class:`~baselines.controllers.PeriodicLQRPolicy` on the model, fed by a periodic
  steady-state Kalman filter of the augmented state from the two encoder angles and the
  accelerometer (its Riccati equation solved by doubling over periods,
  :mod:`baselines.riccati`), with the sensors' noise model (white noise plus the encoders'
  quantisation q^2/12) and two process noises that stand for the model's mismatch: a
  white motor torque of ``torque_noise`` x max_torque and a white force along the mesh
  of ``force_noise`` x the static mesh force (how a hidden stiffness error acts: k
  differs, so k delta does). The mesh-force noise is what makes the filter robust to the
  hidden contexts: with the torque noise alone (0.02, the first version) the LQG lost
  -10.4 dB and -15.0 dB at the mismatched points of the train and heldout sets (scores
  -11.5, -33.7); with both (defaults 0.0005 and 0.003, chosen on the train set: a grid of
  torque 5e-4..2e-3 x force 1e-3..1e-2, flat in the force noise from 1e-3 up) it keeps
  0.997-1.000 of the optimum on train and 0.971-1.000 on heldout (9.9 dB at the
  mismatched heldout point, whose optimum is 12.2). Delayed measurements are filtered
  where they belong and the estimate is predicted forward over the delay with the
  actions taken.
- :class:`FxLMSPolicy` (``fxlms``, either observation): adaptive feed-forward on the
  first ``n_harmonics`` mesh harmonics, the standard of active gear-vibration control
  (filtered-x LMS, e.g. Rebbechi, Howard and Hansen 1999): the action is
  sum_h Re(W_h exp(i h phi)), and after each step W_h <- (1 - mu lambda) W_h - mu
  conj(G_h) e exp(-i h phi) / |G_h|^2, with e the error sensor (the accelerometer, or
  y1 in the full-state observation), G_h the model's response of that sensor to the
  action at harmonic h (the secondary path: actuator lag and delay included) and phi the
  mesh phase of the error sample. With the stiffness varying, harmonics couple and the
  response to sin is not a phase shift of the response to cos, so W holds the cos and
  sin coefficients and G is the model's full real (2n, 2n) harmonic matrix; its
  ridge-regularised inverse replaces conj(G_h) / |G_h|^2 (a regularised Newton step,
  which keeps the converged point, the zero of the error harmonics less the leak). It
  starts from W = 0 at each reset and learns within the episode. The default step is
  0.003 on a task with a current loop or a delay and the full-state error y1
  (``SpurGearBenchmark-v0``: scores 0.84-0.90 on ``train``, 0.70-0.91 on ``heldout``,
  0.90 on ``faults``, against 0.61-0.75 at 0.001), else 0.001: with ``SpurGear-v0``'s
  instant actuator 0.003 diverges, and with the accelerometer as error sensor
  (``SpurGearSensors-v0``) 0.003 makes the two low-speed heldout points worse (scores
  -0.73 and -0.35 against -0.21 at 0.001; the period-mean acceleration sees y1's low
  harmonics weakly there). Measured, not tuned to one set: on ``train`` the benchmark
  task scores best at 0.01 (0.93-0.96), which diverges on ``faults`` (score -20554) and
  loses heldout points; a step must keep a margin for what the train set does not
  hold. One update per mesh period from the period's exact harmonic content (the
  higher-harmonic-control form) converges lower (0.82-0.89).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.controllers import PeriodicLQRPolicy, periodic_response, state_sizes
from baselines.riccati import periodic_kalman_gains
from gear_env.envs.actuator import augment
from gear_env.envs.sensors import N_RAW, sensor_rows
from gear_env.model.gearbox import N_STATE, TH_B, TH_M, Y1
from gear_env.support.validation import InputError

__all__ = ["OUTPUT_POLICIES", "FxLMSPolicy", "PeriodicLQGPolicy"]


def _model(env: Any) -> tuple[Any, Any]:
    e = env.unwrapped
    p = e.model_plant(e.known_point())
    return p, augment(p, e.actuator)


class PeriodicLQGPolicy:
    """Periodic LQR on a periodic Kalman filter's estimate (see the module docstring)."""

    name = "lqg"

    def __init__(
        self,
        torque_noise: float = 0.0005,
        tol: float = 1e-12,
        max_doublings: int = 64,
        force_noise: float = 0.003,
    ):
        self.torque_noise = torque_noise
        self.force_noise = force_noise
        self.tol = tol
        self.max_doublings = max_doublings

    def reset(self, env: Any) -> None:
        e = env.unwrapped
        if getattr(e, "observation", "state") != "sensors":
            raise InputError("the lqg policy needs observation='sensors'")
        p, system = _model(env)
        self.lqr = PeriodicLQRPolicy()
        self.lqr.design(env, p, system)
        n_x, n = system.n_states, p.n_phases
        # The filter's state: X and the previous y1' (the accelerometer's mean over a
        # period is (y1'(X) - y1'(X_prev)) / h), so that every measurement is C X~.
        m = n_x + 1
        after, before = sensor_rows(p, n_x)
        self.phi = np.zeros((n, m, m))
        self.phi[:, :n_x, :n_x] = system.step_state
        self.phi[:, n_x, N_STATE // 2 + Y1] = 1.0  # y1' of the state before the step
        self.drift = np.zeros((n, m))
        self.drift[:, :n_x] = system.step_drift
        self.g = np.zeros((n, m))
        self.g[:, :n_x] = system.step_action
        self.c = np.zeros((N_RAW, m))
        self.c[:, :n_x] = after
        self.c[:, n_x] = -before[:, N_STATE // 2 + Y1]
        self.zero = p.static[[TH_M, TH_B]]
        self.scale = e.sensor_scale
        s = e.sensors
        quant = s.quantum**2 / 12.0
        enc = s.encoder_noise**2 + quant
        # The observation is float32: its rounding at a unit-size entry (half a spacing
        # of 2^-23, variance spacing^2 / 12) is measurement noise too. It is the floor
        # that keeps R positive definite with ideal sensors (encoder_counts=0 and no
        # noise), and at most 2e-7 of the cited sensors' variances.
        rounding = (self.scale[[0, 2, 4]] * 2.0**-23) ** 2 / 12.0
        r = np.diag(np.array([enc, enc, s.accelerometer_noise**2]) + rounding)
        # Work in scaled coordinates: the entries of the state span 20 decades.
        size = np.ones(m)
        size[:n_x] = state_sizes(p, system)
        size[:N_STATE] = np.maximum(size[:N_STATE], 1e-12)
        size[n_x] = size[N_STATE // 2 + Y1]
        d, di = np.diag(size), np.diag(1.0 / size)
        phi_s = di @ self.phi @ d
        w = self.torque_noise * (self.g @ di)  # per-step disturbance along the action
        qw = np.einsum("ja,jb->jab", w, w) + 1e-12 * np.eye(m)
        if self.force_noise > 0.0:
            # the hidden stiffness acts as a force along the mesh: white force noise of
            # force_noise x the static mesh force, entering the velocities over a step
            model = p.model
            h = 1.0 / (p.point.mesh_frequency * p.samples_per_mesh)
            f_static = float(p.mesh.mean * (p.force_row[:N_STATE] @ p.static))
            bf = np.zeros(m)
            bf[N_STATE // 2 : N_STATE] = -h * (model.mesh_vector / np.diag(model.mass_matrix))
            wf = self.force_noise * f_static * np.einsum("jab,b->ja", phi_s, bf / size)
            qw = qw + np.einsum("ja,jb->jab", wf, wf)
        meas = np.array([size[TH_M], size[TH_B], e.sensor_scale[4]])
        ci = np.diag(1.0 / meas)
        c_s = ci @ self.c @ d
        r_s = ci @ r @ ci
        # Periodic filter Riccati: the steady prior by doubling over periods, then one
        # period of P-_{j+1} = Phi_j P+_j Phi_j^T + Qw with the update (baselines.riccati).
        gains = periodic_kalman_gains(
            phi_s, qw, c_s, r_s, tol=self.tol, max_doublings=self.max_doublings
        )
        # back to physical units: X~ += D K Ci (y - C X~)
        self.kalman = np.einsum("ab,jbc,cd->jad", d, gains, ci)
        #: Typical size of each entry of the filter's state (its scaled coordinates).
        self.size = size
        self.delay = e.sensors.delay
        self.n_phases = n
        self.n_x = n_x
        self.p = p
        self.estimate: NDArray[np.float64] | None = None

    def _measurement(self, obs: NDArray[np.float32]) -> NDArray[np.float64]:
        y = np.array([obs[0], obs[2], obs[4]], dtype=np.float64) * self.scale[[0, 2, 4]]
        y[:2] += self.zero
        return y

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        n, d = self.n_phases, self.delay
        j_now = info["phase"]
        if self.estimate is None:
            # First call, at time 0: the latest measurement is of time -d; start from
            # the model's open-loop orbit there (where the env starts), no action pending.
            x = np.zeros(self.phi.shape[1])
            x[:N_STATE] = self.p.orbit[(j_now - d) % n]
            x[self.n_x] = self.p.orbit[(j_now - d - 1) % n][N_STATE // 2 + Y1]
            self.estimate = x
            # actions of times -d-1 .. -1: the open loop's
            self.history: deque[float] = deque([0.0] * (d + 1), maxlen=d + 1)
        else:
            # advance the estimate from time n-d-1 to n-d with the action taken then,
            # and filter the measurement of time n-d
            j = (j_now - d - 1) % n
            x = self.phi[j] @ self.estimate + self.drift[j] + self.g[j] * self.history[0]
            x = x + self.kalman[j] @ (self._measurement(obs) - self.c @ x)
            self.estimate = x
        # predict over the delay with the actions of times n-d .. n-1
        x = self.estimate
        for i in range(d):
            j = (j_now - d + i) % n
            x = self.phi[j] @ x + self.drift[j] + self.g[j] * self.history[i + 1]
        x = x[: self.n_x]
        u = -self.lqr.gains[j_now] @ (x - self.lqr.static) - self.lqr.feedforward[j_now]
        u = min(max(float(u), -1.0), 1.0)
        self.history.append(u)
        #: The predicted state the last action was computed from (physical units).
        self.predicted = x
        return np.array([u], dtype=np.float32)

    def record_applied(self, action: float) -> None:
        """Make the filter predict with ``action`` (in [-1, 1]) as the one applied at the
        last :meth:`act` instead of its own (a residual policy added to it)."""
        if not -1.0 <= action <= 1.0:
            raise InputError(f"an applied action must lie in [-1, 1], got {action!r}")
        self.history[-1] = float(action)


class FxLMSPolicy:
    """Filtered-x LMS adaptive feed-forward on the mesh harmonics (module docstring)."""

    name = "fxlms"

    #: Default steps (module docstring): 0.001 with the instant actuator of
    #: ``SpurGear-v0`` or the accelerometer as error sensor, 0.003 with a current loop
    #: or a delay and the full-state error y1 (``SpurGearBenchmark-v0``).
    STEP_SLOW, STEP_LAGGED = 0.001, 0.003

    def __init__(
        self,
        n_harmonics: int = 8,
        step: float | None = None,
        leak: float = 1e-4,
        ridge: float = 1e-2,
    ) -> None:
        self.n_harmonics = n_harmonics
        self.requested_step = step
        self.step = self.STEP_SLOW if step is None else step
        self.leak = leak
        self.ridge = ridge

    def reset(self, env: Any) -> None:
        e = env.unwrapped
        if self.requested_step is None:
            state = getattr(e, "observation", "state") == "state"
            self.step = self.STEP_LAGGED if state and not e.actuator.ideal else self.STEP_SLOW
        p, system = _model(env)
        spm = p.samples_per_mesh
        n = min(self.n_harmonics, spm // 2 - 1)
        self.harmonics = np.arange(1, n + 1)
        self.spm = spm
        self.sensors = getattr(e, "observation", "state") == "sensors"
        self.delay = e.sensors.delay if self.sensors else 0
        # The secondary path, from the model's periodic responses: the error sensor
        # sampled at phase m (after step m - 1) under each action harmonic cos(h 2 pi j /
        # spm) and sin(...) held over step j, resolved into the same harmonics. The
        # stiffness varies, so harmonics couple and sin is not a phase shift of cos: G
        # is the full real (2n, 2n) matrix.
        m = np.arange(p.n_phases)
        after, before = self._error_rows(p)
        angle = 2.0 * np.pi * np.outer(self.harmonics, m) / spm
        self.basis = np.vstack([np.cos(angle), np.sin(angle)])  # (2n, n_phases)

        def harmonics_of(actions: NDArray[np.float64]) -> NDArray[np.float64]:
            x = periodic_response(p, actions, system)  # x[m]: the state at phase m
            signal = x @ after - np.roll(x, 1, axis=0) @ before
            return 2.0 * self.basis @ signal / p.n_phases

        y0 = harmonics_of(np.zeros(p.n_phases))
        g = np.column_stack([harmonics_of(col) - y0 for col in self.basis])
        # Weigh each error harmonic as the y1 harmonic it stands for: the accelerometer's
        # period mean sees harmonic h of y1 times h w |1 - exp(-i 2 pi h / spm)| / h_t.
        weight = np.ones(n)
        if self.sensors:
            w_mesh = 2.0 * np.pi * p.point.mesh_frequency
            h_t = 1.0 / (p.point.mesh_frequency * spm)
            shift = np.abs(1.0 - np.exp(-2j * np.pi * self.harmonics / spm))
            weight = 1.0 / (self.harmonics * w_mesh * shift / h_t)
        weight = np.concatenate([weight, weight])[:, None]
        gw = weight * g
        scale = float(np.abs(gw).max())
        gs = gw / scale
        inverse = np.linalg.solve(gs.T @ gs + self.ridge * np.eye(2 * n), gs.T) / scale
        self.inverse = inverse * weight.T  # (2n, 2n): error harmonics -> weight change
        self.path = g  # (2n, 2n): weights -> error harmonics, the secondary path
        self.weights = np.zeros(2 * n)
        self.scale = e.sensor_scale[4] if self.sensors else e.scale[0]
        self._started = False

    def _error_rows(self, p: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The error sensor as ``after @ x_m - before @ x_(m-1)`` on the 12-state."""
        if self.sensors:
            after, before = sensor_rows(p, N_STATE)
            return after[2], before[2]
        after = np.zeros(N_STATE)
        after[Y1] = 1.0
        return after, np.zeros(N_STATE)

    def act(self, obs: NDArray[np.float32], info: dict[str, Any]) -> NDArray[np.float32]:
        j = info["phase"]
        n_p = self.basis.shape[1]
        if self._started:
            # the observation is the error measured at phase j - delay: its instantaneous
            # harmonic estimate 2 e (cos, sin)(h phi), mapped through the path's inverse
            error = float(obs[4] if self.sensors else obs[0]) * self.scale
            estimate = 2.0 * error * self.basis[:, (j - self.delay) % n_p]
            self.weights *= 1.0 - self.step * self.leak
            self.weights -= self.step * (self.inverse @ estimate)
        self._started = True
        u = float(self.weights @ self.basis[:, j % n_p])
        return np.array([min(max(u, -1.0), 1.0)], dtype=np.float32)


OUTPUT_POLICIES = {"lqg": PeriodicLQGPolicy, "fxlms": FxLMSPolicy}

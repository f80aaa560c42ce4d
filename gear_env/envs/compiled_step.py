"""The vector environment's torque step around its matrix product, compiled with Numba.

A step of :class:`gear_env.envs.vector.SpurGearVectorEnv` is one matrix product (numpy,
BLAS) and some thirty elementwise passes over the batch: the action's checks, clipping
and rate limit before it; the state's write-back, reward, ends, cost, sensors and
observation after it. In numpy each pass is a separate call of a few microseconds, which
at 1024 environments cost more than the product itself. The two kernels here make each
side one loop over the environments, with the same IEEE operations in the same order as
the numpy path (no fast-math, no fused multiply-add), so both give the same numbers bit
for bit (a test checks it in every mode).

Numba is optional (the ``fast`` extra, in ``all``): :func:`available` says whether it
imports; without it the vector environment keeps its numpy path, slower and otherwise
the same.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["available", "kernels"]

_KERNELS: tuple[Any, Any] | None = None


def available() -> bool:
    """Whether Numba imports here (the ``fast`` extra)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def kernels() -> tuple[Any, Any]:
    """The compiled ``(actions, tail)`` kernels, built (or loaded from Numba's cache) once.

    Raises
    ------
    ImportError
        Numba is not installed.
    """
    global _KERNELS
    if _KERNELS is None:
        try:
            _KERNELS = _build(cache=True)
        except RuntimeError:  # Numba finds no writable cache directory: compile per process
            _KERNELS = _build(cache=False)
    return _KERNELS


def _build(cache: bool) -> tuple[Any, Any]:
    from numba import njit

    # error_model="numpy": a division by zero gives inf or nan as numpy does, no exception.
    jit = njit(cache=cache, nogil=True, error_model="numpy")

    @jit
    def actions(
        a: Any,
        out: Any,
        clipped: Any,
        n_clipped: Any,
        limited: bool,
        last: Any,
        max_change: Any,
        rate_limited: Any,
        n_rate_limited: Any,
        x: Any,
        z_action: int,
    ) -> bool:
        """Check, clip and rate-limit the actions ``a`` (n,) into ``out`` and ``x``.

        Returns False, changing nothing, when an action is not finite.
        """
        n = a.shape[0]
        for i in range(n):
            if not np.isfinite(a[i]):
                return False
        for i in range(n):
            v = a[i]
            c = abs(v) > 1.0
            clipped[i] = c
            if c:
                v = min(max(v, -1.0), 1.0)
                n_clipped[i] += 1
            if limited:
                lo = last[i] - max_change[i]
                hi = last[i] + max_change[i]
                r = v < lo or v > hi
                rate_limited[i] = r
                v = min(max(v, lo), hi)
                if r:
                    n_rate_limited[i] += 1
                last[i] = v
            out[i] = v
            x[i, z_action] = v
        return True

    @jit
    def tail(
        y: Any,
        x: Any,
        n_state: int,
        n_obs: int,
        a: Any,
        phases: Any,
        n_phases: int,
        features: Any,
        contexts: Any,
        neg_vibration_weight: float,
        action_weight: float,
        penalty: float,
        floor: Any,
        steps: Any,
        max_steps: int,
        obs: Any,
        reward: Any,
        terminated: Any,
        truncated: Any,
        vibration: Any,
        action_cost: Any,
        force: Any,
        cost: Any,
        sensing: bool,
        noise: Any,
        bank: Any,
        sigma: Any,
        used: Any,
        speed: Any,
        h: Any,
        t: Any,
        last: Any,
        quantum: float,
        scales: Any,
        line: Any,
        head: int,
    ) -> tuple[int, int, bool, bool]:
        """Everything of a torque step after the product ``y = x @ W``.

        Writes the new state into ``x``, advances ``phases`` and ``steps`` and fills the
        outputs; with ``sensing``, measures as ``SensorState.step`` does (noise row
        ``used[i]`` of env i's bank ``bank[i]``, then ``used`` += 1; the delay ring's
        newest slot moves to ``head + 1``). Returns the largest ``used``, the ring's new
        head, whether every env is now in the same phase, and whether any env terminated
        or truncated.
        """
        n = y.shape[0]
        y_force = n_state + n_obs
        y_vibration = y_force + 1
        n_feat = features.shape[1]
        n_ctx = contexts.shape[1]
        size = line.shape[1]
        tile_size = noise.shape[3]
        new_head = (head + 1) % size
        oldest = (new_head + 1) % size
        start = 5 + n_obs - 3 if sensing else n_obs  # where the phase features begin
        used_max = 0
        aligned = True
        any_done = False
        first = 0  # env 0's new phase
        meas = np.empty(5)  # one env's five measurements
        if sensing:
            # this step's noise of every env first: a short loop of independent loads,
            # whose cache misses overlap (in the long loop below they stalled it)
            rows = np.empty((n, 3))
            for i in range(n):
                u = used[i]
                tile = u // tile_size
                row = u - tile * tile_size
                b = bank[i]
                rows[i, 0] = noise[b, tile, i, row, 0]
                rows[i, 1] = noise[b, tile, i, row, 1]
                rows[i, 2] = noise[b, tile, i, row, 2]
        else:
            rows = np.empty((0, 3))
        for i in range(n):
            for k in range(n_state):
                x[i, k] = y[i, k]
            j = phases[i] + 1  # phases lie in [0, n_phases): no integer division
            if j == n_phases:
                j = 0
            phases[i] = j
            if i == 0:
                first = j
            elif j != first:
                aligned = False
            f = y[i, y_force]
            v = y[i, y_vibration] * y[i, y_vibration]
            c = a[i] * a[i]
            r = neg_vibration_weight * v - action_weight * c
            # A non-finite state makes the force and the observation non-finite too.
            term = not f >= 0.0 or not np.isfinite(v)
            if term:
                r -= penalty
            step = steps[i] + 1
            steps[i] = step
            force[i] = f
            vibration[i] = v
            action_cost[i] = c
            reward[i] = r
            terminated[i] = term
            trunc = step >= max_steps and not term
            truncated[i] = trunc
            if term or trunc:
                any_done = True
            cost[i] = 0.0 if f >= floor[i] else 1.0
            if sensing:
                u = used[i]
                used[i] = u + 1
                if u + 1 > used_max:
                    used_max = u + 1
                ti = t[i] + 1
                t[i] = ti
                hi = h[i]
                th = ti * hi
                # the encoders: absolute angle, noise, counts, less the nominal rotation
                for k in range(2):
                    nominal = speed[i, k] * th
                    angle = nominal + y[i, n_state + k]
                    angle += rows[i, k] * sigma[k]
                    if quantum > 0.0:
                        angle = np.rint(angle / quantum) * quantum
                    angle -= nominal
                    meas[2 * k] = angle
                    meas[2 * k + 1] = (angle - last[i, k]) / hi
                    last[i, k] = angle
                meas[4] = y[i, n_state + 2] + rows[i, 2] * sigma[2]
                for k in range(5):
                    meas[k] /= scales[k]
                if size > 1:  # the delay ring: write the newest, observe the oldest
                    for k in range(5):
                        line[i, new_head, k] = meas[k]
                        obs[i, k] = line[i, oldest, k]
                else:
                    for k in range(5):
                        obs[i, k] = meas[k]
                for k in range(3, n_obs):
                    obs[i, 5 + k - 3] = y[i, n_state + k]
            else:
                for k in range(n_obs):
                    obs[i, k] = y[i, n_state + k]
            for k in range(n_feat):
                obs[i, start + k] = features[j, k]
            for k in range(n_ctx):
                obs[i, start + n_feat + k] = contexts[i, k]
        return used_max, new_head if size > 1 else head, aligned, any_done

    return actions, tail

"""Native vectorised ``SpurGear-v0``: all environments in one batched numpy array."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from gear_env.envs.plant import N_LINEAR
from gear_env.envs.spur_gear import DEFAULT_MAX_EPISODE_STEPS, SpurGearEnv
from gear_env.gearbox import Y1

__all__ = ["SpurGearVectorEnv"]


class SpurGearVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`SpurGearEnv`, stepped together.

    Torque mode keeps every state in one (num_envs, 12) array. When all environments
    share an operating point and a mesh phase (the default: no randomisation, episodes
    of a whole number of mesh periods), a step is one matrix product for all of them;
    otherwise each environment's map is gathered by its own plant and phase. Per-env
    operating points come from the same ranges and options as the single environment.
    Environment i is seeded with ``seed + i`` and behaves exactly as a single
    ``SpurGearEnv`` reset with that seed (a test checks it), with autoreset in
    Gymnasium's ``NEXT_STEP`` mode (the step after an episode ends returns the first
    observation of the next, with reward 0). Contact-ratio mode steps the copies in turn.

    Parameters
    ----------
    num_envs : int
        Number of environments.
    max_episode_steps : int
        Truncation length (default the registered 2048).
    **kwargs
        Arguments of :class:`SpurGearEnv`.
    """

    metadata = {
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self, num_envs: int = 1, max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS, **kwargs: Any
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if not isinstance(max_episode_steps, int) or max_episode_steps < 1:
            raise ValueError(
                f"max_episode_steps must be a positive integer, got {max_episode_steps!r}"
            )
        if kwargs.get("render_mode") is not None:
            raise ValueError("the vector environment does not render; use SpurGearEnv")
        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        self.envs = [SpurGearEnv(**kwargs) for _ in range(num_envs)]
        first = self.envs[0]
        self.action_mode = first.action_mode
        self.single_action_space = first.action_space
        self.single_observation_space = first.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.spm = first.samples_per_mesh
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._done = np.zeros(num_envs, dtype=bool)
        self._states = np.zeros((num_envs, 12))
        self._phases = np.zeros(num_envs, dtype=np.int64)
        self._n_clipped = np.zeros(num_envs, dtype=np.int64)
        self._shared = True

    # ------------------------------------------------------------------ batching
    def _gather(self, rows: NDArray[np.int64] | None = None) -> None:
        """Stack the per-env arrays the step uses; after a partial reset, only ``rows``."""
        envs = self.envs
        plants = [env.plant for env in envs]
        shared = all(p is plants[0] for p in plants)
        if shared:
            p = plants[0]
            self._phi, self._drift, self._act = p.step_state, p.step_drift, p.step_action
            self._k, self._rows = p.stiffness, envs[0]._rows
            self._offset, self._y1s = envs[0]._offset, envs[0]._y1_static
        elif rows is not None and not self._shared:
            for i in rows:
                p = plants[i]
                self._phi[i], self._drift[i], self._act[i] = (
                    p.step_state,
                    p.step_drift,
                    p.step_action,
                )
                self._k[i], self._rows[i] = p.stiffness, envs[i]._rows
                self._offset[i], self._y1s[i] = envs[i]._offset, envs[i]._y1_static
        else:
            self._phi = np.stack([p.step_state for p in plants])
            self._drift = np.stack([p.step_drift for p in plants])
            self._act = np.stack([p.step_action for p in plants])
            self._k = np.stack([p.stiffness for p in plants])
            self._rows = np.stack([e._rows for e in envs])
            self._offset = np.stack([e._offset for e in envs])
            self._y1s = np.array([e._y1_static for e in envs])
        self._shared = shared
        self._force_row = plants[0].force_row

    def _reset_env(
        self, i: int, seed: int | None, options: dict[str, Any] | None
    ) -> NDArray[np.float32]:
        obs, _ = self.envs[i].reset(seed=seed, options=options)
        self._steps[i] = 0
        self._n_clipped[i] = 0
        if self.action_mode == "torque":
            self._states[i] = self.envs[i]._state
            self._phases[i] = self.envs[i]._phase
        return obs

    def _observe(self) -> NDArray[np.float32]:
        obs = np.empty((self.num_envs, N_LINEAR + 2), dtype=np.float32)
        x = self._states
        if self._shared:
            obs[:, :N_LINEAR] = x @ self._rows.T - self._offset
        else:
            obs[:, :N_LINEAR] = np.einsum("nij,nj->ni", self._rows, x) - self._offset
        obs[:, N_LINEAR:] = self.envs[0]._trig[self._phases]
        return obs

    # ------------------------------------------------------------------ API
    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
            self._np_random, self._np_random_seed = seeding.np_random(seed)
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list must have {self.num_envs} entries, got {len(seeds)}")
        obs = np.stack([self._reset_env(i, s, options) for i, s in enumerate(seeds)])
        self._done[:] = False
        if self.action_mode == "torque":
            self._gather()
        return obs, {}

    def step(self, actions: Any) -> tuple[Any, NDArray[np.float64], Any, Any, dict[str, Any]]:
        if self.action_mode == "contact_ratio":
            return self._step_contact_ratio(actions)
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 1):
            raise ValueError(f"actions must have shape ({self.num_envs}, 1), got {a.shape}")
        a = a[:, 0]
        if not np.all(np.isfinite(a)):
            raise ValueError("actions must be finite (got NaN or inf)")
        clipped = np.abs(a) > 1.0
        a = np.clip(a, -1.0, 1.0)
        self._n_clipped += clipped
        x, j = self._states, self._phases
        same_phase = bool(np.all(j == j[0]))
        if self._shared and same_phase:
            j0 = int(j[0])
            x = x @ self._phi[j0].T + self._drift[j0] + a[:, None] * self._act[j0]
        elif self._shared:
            x = (
                np.einsum("nij,nj->ni", self._phi[j], x)
                + self._drift[j]
                + a[:, None] * self._act[j]
            )
        else:
            n = np.arange(self.num_envs)
            x = (
                np.einsum("nij,nj->ni", self._phi[n, j], x)
                + self._drift[n, j]
                + a[:, None] * self._act[n, j]
            )
        j = (j + 1) % self.spm
        k = self._k[j] if self._shared else self._k[np.arange(self.num_envs), j]
        force = k * (x @ self._force_row)
        vibration = ((x[:, Y1] - self._y1s) / self.envs[0].y1_rms_ref) ** 2
        action_cost = a * a
        env0 = self.envs[0]
        reward = -env0.vibration_weight * vibration - env0.action_weight * action_cost
        terminated = ~np.all(np.isfinite(x), axis=1) | (force < 0.0)
        self._steps += 1
        truncated = (self._steps >= self.max_episode_steps) & ~terminated
        self._states, self._phases = x, j
        obs = self._observe()
        infos = {
            "vibration": vibration,
            "action_cost": action_cost,
            "mesh_force": force,
            "clipped": clipped,
            "n_clipped": self._n_clipped.copy(),
        }
        # NEXT_STEP autoreset: environments that ended last step start anew now.
        restart = np.flatnonzero(self._done)
        if restart.size:
            for i in restart:
                obs[i] = self._reset_env(int(i), None, None)
            reward[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
            self._gather(restart)
        self._done = terminated | truncated
        return obs, reward, terminated, truncated, infos

    def _step_contact_ratio(
        self, actions: Any
    ) -> tuple[Any, NDArray[np.float64], Any, Any, dict[str, Any]]:
        a = np.asarray(actions)
        if a.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), got {a.shape}")
        out = [env.step(a[i]) for i, env in enumerate(self.envs)]
        obs = np.stack([o[0] for o in out])
        reward = np.array([o[1] for o in out])
        self._steps += 1
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = self._steps >= self.max_episode_steps
        restart = np.flatnonzero(self._done)
        for i in restart:
            obs[i] = self._reset_env(int(i), None, None)
            reward[i] = 0.0
            truncated[i] = False
        self._done = terminated | truncated
        infos = {"y1_rms": np.array([o[4]["y1_rms"] for o in out])}
        return obs, reward, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()

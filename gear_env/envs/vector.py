"""Native vectorised ``SpurGear-v0``: all environments in one batched numpy array."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from gear_env.envs import compiled_step
from gear_env.envs.core import SpurGearTask
from gear_env.envs.design import DesignTask
from gear_env.envs.registration import DEFAULT_MAX_EPISODE_STEPS
from gear_env.envs.sensors import N_RAW, N_SENSORS, NOISE_BLOCK, SensorState
from gear_env.envs.torque import TorqueTask
from gear_env.support.memory import check_memory
from gear_env.support.validation import InputError, integer, real_array

__all__ = ["VECTOR_ENVS", "DesignVectorEnv", "SpurGearVectorEnv"]

#: Bytes an environment of the batch holds besides its fused maps (measured: about 10 kB
#: with the maps' 90 kB counted apart; the rest of the plant is shared or small).
ENV_BYTES = 2**17


class SpurGearVectorEnv(VectorEnv):
    """``num_envs`` copies of a task (:attr:`task_class`, here :class:`TorqueTask`), stepped
    together.

    Torque mode keeps every state in one (num_envs, 12) array. When all environments
    share an operating point and a mesh phase (the default: no randomisation, episodes
    of a whole number of mesh periods), a step is one matrix product for all of them;
    otherwise each environment's map is gathered by its own plant and phase. Per-env
    operating points come from the same ranges and options as the single environment.
    Environment i is seeded with ``seed + i`` and behaves exactly as a single
    task reset with that seed (a test checks it), with autoreset in
    Gymnasium's ``NEXT_STEP`` mode (the step after an episode ends returns the first
    observation of the next, with reward 0). Contact-ratio mode steps the copies in turn.

    Parameters
    ----------
    num_envs : int
        Number of environments.
    max_episode_steps : int
        Truncation length (default the registered 2048).
    autoreset_mode : AutoresetMode
        ``NEXT_STEP`` (default) or ``SAME_STEP``: an ended environment is reset within
        the same step, its last observation in ``infos["final_obs"]`` (mask
        ``infos["_final_obs"]``), as Stable-Baselines3 expects.
    threads : int
        Threads of the sensors' noise (``observation="sensors"``), this one included
        (default 1). Each environment draws a block of noise every 1024 steps; at 1024
        environments those draws are a third of the step's time. With ``threads`` > 1 the
        other threads draw each environment's next block ahead while the current one is
        used (numpy releases the GIL while it draws), so that on a free core the step no
        longer waits for them. The numbers do not depend on it: each environment's
        generator is drawn by one thread at a time, in its order, and a block drawn ahead
        of an episode's end is undone (:meth:`SensorState.draw_ahead
        <gear_env.envs.sensors.SensorState.draw_ahead>`).
    privileged : bool
        Append each environment's privileged observation to its observation
        (``TorqueTask.privileged_observation``: what :class:`agents.privileged.Privileged`
        gives a single task), the final observations included; a torque task only.
        Default False.
    kernel : {"auto", "numba", "numpy"}
        How the torque step's elementwise work around its matrix product runs:
        ``"numba"`` compiled (:mod:`gear_env.envs.compiled_step`, the ``fast`` extra),
        ``"numpy"`` as numpy passes, ``"auto"`` (default) compiled when Numba is
        installed. Both give the same numbers bit for bit; the compiled one is about
        twice as fast at 1024 environments.
    **kwargs
        Arguments of the task (its config's fields).
    """

    #: The task each environment of the batch is.
    task_class: type[SpurGearTask] = TorqueTask

    metadata = {
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        kernel: str = "auto",
        threads: int = 1,
        privileged: bool = False,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise InputError(f"num_envs must be a positive integer, got {num_envs!r}")
        if not isinstance(max_episode_steps, int) or max_episode_steps < 1:
            raise InputError(
                f"max_episode_steps must be a positive integer, got {max_episode_steps!r}"
            )
        mode = AutoresetMode(autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise InputError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode!r}")
        self.autoreset_mode = mode
        self.threads = integer("threads", threads, low=1, high=64)
        self._pool: ThreadPoolExecutor | None = None
        self._pool_pid = 0
        if kernel not in ("auto", "numba", "numpy"):
            raise InputError(f"kernel must be 'auto', 'numba' or 'numpy', got {kernel!r}")
        if kernel == "numba" and not compiled_step.available():
            raise InputError(
                "kernel='numba' needs Numba: pip install 'gear_env[fast]' (or use 'auto')"
            )
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        if kwargs.get("render_mode") is not None:
            raise InputError("the vector environment does not render; use the task itself")
        self.num_envs = num_envs
        self.max_episode_steps = max_episode_steps
        first = self.task_class(**kwargs)
        if first.contact.backlash > 0.0:
            raise InputError(
                "the native vector env does not step the contact law yet: with backlash > 0 "
                "use gymnasium.vector.SyncVectorEnv (vectorization_mode='sync')"
            )
        # Refuse a batch that cannot fit before building it (each env holds its maps).
        check_memory(
            num_envs * (ENV_BYTES + first.fused.nbytes),
            f"SpurGearVectorEnv(num_envs={num_envs})",
            "use fewer environments",
        )
        self.envs = [first] + [self.task_class(**kwargs) for _ in range(num_envs - 1)]
        self.action_mode = first.action_mode
        self.single_action_space = first.action_space
        self.single_observation_space = first.observation_space
        if not isinstance(privileged, bool):
            raise InputError(f"privileged must be True or False, got {privileged!r}")
        self.privileged = privileged
        if privileged:
            if first.action_mode != "torque":
                raise InputError("a privileged observation needs a torque task")
            inner = first.observation_space
            extra = np.full(first.privileged_size, np.inf, dtype=np.float32)
            self.single_observation_space = spaces.Box(
                np.concatenate([inner.low, -extra]),
                np.concatenate([inner.high, extra]),
                dtype=np.float32,
            )
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.spm = first.n_phases  # the phase cycle (one period of the mesh model)
        self.layout = lay = first.layout
        self._steps = np.zeros(num_envs, dtype=np.int64)
        self._done = np.zeros(num_envs, dtype=bool)
        self._x = np.zeros((num_envs, lay.z_size))
        self._x[:, lay.z_one] = 1.0
        n_ctx = len(first.observed_contexts)
        self._contexts = np.zeros((num_envs, n_ctx))  # observed contexts, per env
        self._floor = np.zeros(num_envs)  # mesh force below which a step costs 1
        self._last = np.zeros(num_envs)  # the previous command (rate limit)
        self._max_change = np.full(num_envs, np.inf)
        self._rate_limited = np.zeros(num_envs, dtype=np.int64)
        self._sensors = None
        if first.action_mode == "torque" and first.observation == "sensors":
            banks = 1 if self.threads == 1 else 2
            self._sensors = SensorState(first.sensors, num_envs, first.sensor_scale, banks)
            if self.threads > 1:  # the other threads draw the next noise blocks ahead
                self._sensors.draw_ahead(self._workers, self.threads - 1, max_episode_steps)
        self._phases = np.zeros(num_envs, dtype=np.int64)
        self._aligned: bool | None = None  # all envs in one phase (None: not known)
        self._any_done = False
        self._n_clipped = np.zeros(num_envs, dtype=np.int64)
        self._shared = True
        self._needs_reset = True
        #: Which step runs: "numba" (compiled) or "numpy" (see ``kernel``).
        self.kernel = "numpy"
        if first.action_mode == "torque" and kernel != "numpy" and compiled_step.available():
            self.kernel = "numba"
            self._kernels = compiled_step.kernels()
            self._limited = bool(first._max_change != np.inf)
            self._used_max = 0  # the most noise rows any env has used (sensors)
            s = self._sensors
            if s is None:  # stand-ins of the sensor arrays' types (one compilation)
                s = SensorState(first.sensors, 1, np.ones(N_SENSORS))
            self._sense_args = s

    # ------------------------------------------------------------------ batching
    # The state of env n lives in self._x[n, :12]; column 12 holds 1 and column 13 the
    # action, so that one product with a (14, 25) map per phase gives the new state
    # (columns 0-11), the 11 linear observation entries (12-22), the mesh force after
    # the step (23) and (y1 - y1_static) / y1_rms_ref (24). Shared operating point:
    # one map stack W[j] for all envs. Per-env points: stacks W[j, n], laid out phase
    # first so that envs in the same phase use a contiguous slice.

    def _gather(self, rows: NDArray[np.int64] | None = None) -> None:
        """Build the fused maps; after a partial reset, update only ``rows``."""
        plants = [env.plant for env in self.envs]
        shared = all(p is plants[0] for p in plants)
        if shared:
            self._w = self.envs[0].fused
        elif rows is not None and not self._shared:
            for i in rows:
                self._w[:, i] = self.envs[i].fused
        else:
            self._w = np.stack([env.fused for env in self.envs], axis=1)
        self._shared = shared

    def _privileged(self) -> NDArray[np.float32]:
        """Every environment's privileged observation of its current state (each task's
        own arithmetic on its row: what the single task gives)."""
        x = self._x
        return np.stack([env.privileged_observation(x[i]) for i, env in enumerate(self.envs)])

    def _reset_env(
        self, i: int, seed: int | None, options: dict[str, Any] | None
    ) -> NDArray[np.float32]:
        env = self.envs[i]
        if self._sensors is not None:
            self._sensors.settle(i)  # no block drawn ahead of this reset's own draws
        obs, _ = env.reset(seed=seed, options=options)
        self._steps[i] = 0
        self._n_clipped[i] = 0
        if self.action_mode == "torque":
            self._x[i, self.layout.z_state] = env.augmented_state
            self._phases[i] = env.phase
            self._aligned = None  # a reset env may start in another phase
            self._contexts[i] = env.context_observation
            self._floor[i] = env.force_floor
            self._last[i] = 0.0
            self._max_change[i] = env.max_torque_change
            self._rate_limited[i] = 0
            if self._sensors is not None:
                self._sensors.load(i, env.sensor_state)
                self._sensors.queue([i], self._rng)
                if self.kernel == "numba":
                    self._used_max = max(self._used_max, self._sensors.used(i))
        if self.privileged:
            obs = np.concatenate([obs, env.privileged_observation()])
        return obs

    # ------------------------------------------------------------------ API
    def reset(
        self,
        *,
        seed: int | list[int] | None = None,
        options: dict[str, Any] | list[dict[str, Any]] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int) and not isinstance(seed, bool):
            integer("seed", seed, low=0)
            seeds = [seed + i for i in range(self.num_envs)]
            self._np_random, self._np_random_seed = seeding.np_random(seed)
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise InputError(f"seed list must have {self.num_envs} entries, got {len(seeds)}")
        if options is None or isinstance(options, dict):
            per_env = [options] * self.num_envs
        else:
            per_env = list(options)
            if len(per_env) != self.num_envs:
                raise InputError(f"options list must have {self.num_envs} entries")
        for i, (s, o) in enumerate(zip(seeds, per_env, strict=True)):
            self.envs[i].check_reset(s, o)  # all checked before any env changes
        pairs = enumerate(zip(seeds, per_env, strict=True))
        self._needs_reset = True  # until every env is reset (a plant may still refuse)
        obs = np.stack([self._reset_env(i, s, o) for i, (s, o) in pairs])
        self._needs_reset = False
        if self._sensors is not None:
            self._sensors.flush()
        self._done[:] = False
        self._any_done = False
        if self.action_mode == "torque":
            self._gather()
        return obs, {}

    def _advance(self, j: NDArray[np.int64], aligned: bool | None = None) -> NDArray[np.float64]:
        """The product of every env's input row with its map; ``aligned``: all in one phase
        (None: find out)."""
        x = self._x
        if aligned is None:
            aligned = bool(np.all(j == j[0]))
        if aligned:
            w = self._w[int(j[0])]
            if self._shared:
                return x @ w
            return np.matmul(x[:, None, :], w)[:, 0, :]
        if self._shared:
            return np.matmul(x[:, None, :], self._w[j])[:, 0, :]
        return np.matmul(x[:, None, :], self._w[j, np.arange(self.num_envs)])[:, 0, :]

    def step(self, actions: Any) -> tuple[Any, NDArray[np.float64], Any, Any, dict[str, Any]]:
        if self._needs_reset:
            raise ResetNeeded("call reset() before step() (and after a reset that failed)")
        if self.action_mode == "contact_ratio":
            return self._step_contact_ratio(actions)
        a = real_array("actions", actions)
        if a.shape != (self.num_envs, 1):
            raise InputError(f"actions must have shape ({self.num_envs}, 1), got {a.shape}")
        step = self._step_compiled if self.kernel == "numba" else self._step_numpy
        obs, *rest = step(a[:, 0])
        if self.privileged:
            obs = np.concatenate([obs, self._privileged()], axis=1)
        out = self._autoreset(obs, *rest)
        if self._sensors is not None:
            self._sensors.flush()  # start drawing the blocks queued by refills and resets
        return out

    def _step_numpy(self, a: NDArray[np.float64]) -> tuple[Any, ...]:
        """The torque step as numpy passes (``kernel="numpy"``); before the autoreset."""
        if not np.all(np.isfinite(a)):
            raise InputError("actions must be finite (got NaN or inf)")
        clipped = np.abs(a) > 1.0
        if clipped.any():
            a = np.clip(a, -1.0, 1.0)
            self._n_clipped += clipped
        env0 = self.envs[0]
        limited = env0.max_torque_change != np.inf
        rate_limited = None
        if limited:
            lo, hi = self._last - self._max_change, self._last + self._max_change
            rate_limited = (a < lo) | (a > hi)
            a = np.minimum(np.maximum(a, lo), hi)
            self._rate_limited += rate_limited
            self._last = a
        lay = self.layout
        self._x[:, lay.z_action] = a
        j = self._phases
        y = self._advance(j)
        self._x[:, lay.z_state] = y[:, lay.y_state]
        self._phases = j = (j + 1) % self.spm
        force = y[:, lay.y_force]
        vibration = y[:, lay.y_vibration] ** 2
        action_cost = a * a
        reward = -env0.vibration_weight * vibration - env0.action_weight * action_cost
        # A non-finite state makes the force and the observation non-finite too.
        terminated = ~(force >= 0.0) | ~np.isfinite(vibration)
        if terminated.any():
            reward[terminated] -= env0.separation_penalty
        self._steps += 1
        truncated = (self._steps >= self.max_episode_steps) & ~terminated
        features = env0.phase_features
        obs = np.empty((self.num_envs, env0.context_slice.stop), dtype=np.float32)
        if self._sensors is not None:
            raw = y[:, lay.y_obs]
            obs[:, :N_SENSORS] = self._sensors.step(raw[:, :N_RAW], self._rng)
            obs[:, N_SENSORS : env0.phase_slice.start] = raw[:, N_RAW:]
        else:
            obs[:, : lay.n_obs] = y[:, lay.y_obs]
        obs[:, env0.phase_slice] = features[j]
        obs[:, env0.context_slice] = self._contexts
        cost = (~(force >= self._floor)).astype(np.float64)
        limits = rate_limited if limited else None
        infos = self._infos(vibration, action_cost, force, clipped, cost, limits)
        return obs, reward, terminated, truncated, infos

    def _step_compiled(self, a_in: NDArray[np.float64]) -> tuple[Any, ...]:
        """The torque step with the compiled kernels (``kernel="numba"``), the same numbers."""
        n = self.num_envs
        actions, tail = self._kernels
        a = np.empty(n)
        clipped = np.empty(n, dtype=bool)
        limited = self._limited
        rate_limited = np.zeros(n if limited else 0, dtype=bool)
        lay = self.layout
        ok = actions(
            a_in,
            a,
            clipped,
            self._n_clipped,
            limited,
            self._last,
            self._max_change,
            rate_limited,
            self._rate_limited,
            self._x,
            lay.z_action,
        )
        if not ok:
            raise InputError("actions must be finite (got NaN or inf)")
        y = self._advance(self._phases, self._aligned)
        s = self._sense_args
        sensing = self._sensors is not None
        if sensing and self._used_max >= NOISE_BLOCK:
            s.refill(self._rng)
        env0 = self.envs[0]
        obs = np.empty((n, env0.context_slice.stop), dtype=np.float32)
        reward = np.empty(n)
        terminated = np.empty(n, dtype=bool)
        truncated = np.empty(n, dtype=bool)
        vibration = np.empty(n)
        action_cost = np.empty(n)
        force = np.empty(n)
        cost = np.empty(n)
        self._used_max, s._head, self._aligned, any_done = tail(
            y,
            self._x,
            lay.n_state,
            lay.n_obs,
            a,
            self._phases,
            self.spm,
            env0.phase_features,
            self._contexts,
            -env0.vibration_weight,
            env0.action_weight,
            env0.separation_penalty,
            self._floor,
            self._steps,
            self.max_episode_steps,
            obs,
            reward,
            terminated,
            truncated,
            vibration,
            action_cost,
            force,
            cost,
            sensing,
            *s.kernel_buffers(),
        )
        limits = rate_limited if limited else None
        infos = self._infos(vibration, action_cost, force, clipped, cost, limits)
        return obs, reward, terminated, truncated, infos, any_done

    def _infos(
        self,
        vibration: NDArray[np.float64],
        action_cost: NDArray[np.float64],
        force: NDArray[np.float64],
        clipped: NDArray[np.bool_],
        cost: NDArray[np.float64],
        rate_limited: NDArray[np.bool_] | None,
    ) -> dict[str, Any]:
        """A torque step's infos (``rate_limited``: None without a rate limit)."""
        infos = {
            "vibration": vibration,
            "action_cost": action_cost,
            "mesh_force": force,
            "clipped": clipped,
            "n_clipped": self._n_clipped.copy(),
            "cost": cost,
        }
        if rate_limited is not None:
            infos["rate_limited"] = rate_limited
            infos["n_rate_limited"] = self._rate_limited.copy()
        return infos

    def _autoreset(
        self,
        obs: NDArray[np.float32],
        reward: NDArray[np.float64],
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
        infos: dict[str, Any],
        any_done: bool | None = None,
    ) -> tuple[Any, NDArray[np.float64], Any, Any, dict[str, Any]]:
        """Reset the environments that ended (Gymnasium's autoreset modes).

        ``any_done``: whether any env terminated or truncated (None: find out).
        """
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if any_done is False:
                return obs, reward, terminated, truncated, infos
            done = terminated | truncated
            if done.any():
                restart = np.flatnonzero(done)
                infos["final_obs"] = obs.copy()
                infos["_final_obs"] = done
                for i in restart:
                    obs[i] = self._reset_env(int(i), None, None)
                self._gather(restart)
            return obs, reward, terminated, truncated, infos
        # NEXT_STEP autoreset: environments that ended last step start anew now.
        if self._any_done:
            restart = np.flatnonzero(self._done)
            for i in restart:
                obs[i] = self._reset_env(int(i), None, None)
            reward[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
            self._gather(restart)
        if any_done is False:  # nothing ended this step (the restarted envs included)
            if self._any_done:
                self._done[:] = False
                self._any_done = False
        else:
            self._done = terminated | truncated
            self._any_done = bool(self._done.any())
        return obs, reward, terminated, truncated, infos

    def _step_contact_ratio(
        self, actions: Any
    ) -> tuple[Any, NDArray[np.float64], Any, Any, dict[str, Any]]:
        a = np.asarray(actions)
        shape = (self.num_envs, *self.single_action_space.shape)
        if a.shape != shape:
            raise InputError(f"actions must have shape {shape}, got {a.shape}")
        # Next-step autoreset: an environment that ended last step is reset, not stepped,
        # as SyncVectorEnv does (a step would draw an operating point of its own).
        same_step = self.autoreset_mode == AutoresetMode.SAME_STEP
        restart = set() if same_step else {int(i) for i in np.flatnonzero(self._done)}
        out = [None if i in restart else env.step(a[i]) for i, env in enumerate(self.envs)]
        for i in restart:
            out[i] = (self._reset_env(i, None, None), 0.0, False, False, {"y1_rms": 0.0})
        obs = np.stack([o[0] for o in out])
        reward = np.array([o[1] for o in out])
        self._steps += 1
        self._steps[list(restart)] = 0  # a reset is not a step of the new episode
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = self._steps >= self.max_episode_steps
        infos: dict[str, Any] = {"y1_rms": np.array([o[4]["y1_rms"] for o in out])}
        if same_step:
            if truncated.any():
                infos["final_obs"] = obs.copy()
                infos["_final_obs"] = truncated.copy()
                for i in np.flatnonzero(truncated):
                    obs[i] = self._reset_env(int(i), None, None)
            return obs, reward, terminated, truncated, infos
        for i in restart:
            truncated[i] = False
        self._done = terminated | truncated
        self._any_done = bool(self._done.any())
        return obs, reward, terminated, truncated, infos

    def _rng(self, i: int) -> np.random.Generator:
        return self.envs[i].np_random

    def _workers(self) -> ThreadPoolExecutor | None:
        """The noise-drawing threads besides this one (None with ``threads=1``); made anew
        in a forked child, where the parent's threads do not run."""
        if self.threads == 1:
            return None
        if self._pool is None or self._pool_pid != os.getpid():
            self._pool = ThreadPoolExecutor(self.threads - 1, thread_name_prefix="gear_env-noise")
            self._pool_pid = os.getpid()
        return self._pool

    def close_extras(self, **kwargs: Any) -> None:
        for env in getattr(self, "envs", ()):  # none if the constructor failed
            env.close()
        pool = getattr(self, "_pool", None)
        if pool is not None and self._pool_pid == os.getpid():
            if self._sensors is not None:
                self._sensors.wait()
            pool.shutdown()
        self._pool = None


class DesignVectorEnv(SpurGearVectorEnv):
    """``num_envs`` copies of :class:`DesignTask` (the design ids' vector env), stepped in
    turn; the parameters are :class:`SpurGearVectorEnv`'s."""

    task_class = DesignTask


#: The native vector env of each task (by its ``action_mode``).
VECTOR_ENVS: dict[str, type[SpurGearVectorEnv]] = {
    "torque": SpurGearVectorEnv,
    "contact_ratio": DesignVectorEnv,
}

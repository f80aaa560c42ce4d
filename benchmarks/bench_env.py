"""Benchmark: SpurGear-v0 speed, against CartPole-v1 measured in the same run.

Targets: the single environment through gym.make at least 0.6x
CartPole-v1's steps per second; the native vector env at 1024 envs at least 10 million
env-steps per second with a shared operating point and 1.5 million with one per env, in
every mode (the benchmark and sensor ids too); a reset with a new operating point under
5 ms, 5 ms with the geometric stiffness, 15 ms with a tooth fault. Not a test: nothing
asserts a time.

    .venv/bin/python benchmarks/bench_env.py
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import gear_env  # noqa: F401  (registers SpurGear-v0)
from gear_env.envs import compiled_step
from gear_env.envs.registration import DEFAULT_MAX_EPISODE_STEPS as DEFAULT_STEPS


def steps_per_second(env: gym.Env, n: int) -> float:
    env.reset(seed=0)
    actions = [env.action_space.sample() for _ in range(n)]
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return n / (time.perf_counter() - t0)


def vector_rate(n_envs: int, n_steps: int, env_id: str = "SpurGear-v0", **kw) -> float:
    """Env-steps per second of the native vector env over ``n_steps`` steps after 1025.

    The sensors draw a noise block at reset and at steps 1024, 2048, 3072, ... of an
    episode. The 1025 warm-up steps hold the first refill: the second bank, which threads
    fill ahead, is then written once (its pages mapped), as in a long run. The 2047 steps
    after them (1023) hold the refills of steps 2048 and 3072 (2048): one per 1024 steps,
    as in a long run, and end before the episodes' truncation at 4096 steps: the rate of
    the step, resets apart (those are timed below).
    """
    venv = gym.make_vec(
        env_id,
        num_envs=n_envs,
        vectorization_mode="vector_entry_point",
        max_episode_steps=4096,
        **kw,
    )
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    # Random torques of +-1 N m: large ones separate the teeth and the run measures resets.
    actions = rng.uniform(-0.04, 0.04, (8, n_envs, 1)).astype(np.float32)
    for i in range(1025):
        venv.step(actions[i % 8])
    t0 = time.perf_counter()
    for i in range(n_steps):
        venv.step(actions[i % 8])
    rate = n_envs * n_steps / (time.perf_counter() - t0)
    venv.close()
    return rate


def episode_rate(env_id: str, n_envs: int = 1024, n_episodes: int = 2, **kw) -> float:
    """Env-steps per second of the native vector env over whole 2048-step episodes,
    their resets included: with contexts drawn per episode every reset builds a plant."""
    venv = gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **kw)
    venv.reset(seed=0)
    actions = np.zeros((n_envs, 1), dtype=np.float32)
    # NEXT_STEP autoreset: an episode's 2048 steps, then a step that resets (one reset
    # per episode in the timing, the first one before it)
    t0 = time.perf_counter()
    for _ in range(n_episodes * (DEFAULT_STEPS + 1)):
        venv.step(actions)
    rate = n_envs * n_episodes * DEFAULT_STEPS / (time.perf_counter() - t0)
    venv.close()
    return rate


def main() -> None:
    cart = max(steps_per_second(gym.make("CartPole-v1"), 20_000) for _ in range(3))
    gear = max(steps_per_second(gym.make("SpurGear-v0"), 20_000) for _ in range(3))
    print(f"CartPole-v1 via gym.make: {cart:,.0f} steps/s")
    print(
        f"SpurGear-v0 via gym.make: {gear:,.0f} steps/s, ratio {gear / cart:.2f} (target >= 0.6)"
    )

    # The vector env's step: compiled (Numba, the default when installed) and as numpy
    # passes (kernel="numpy", the fallback), best of two runs each. The sensors' noise is
    # drawn by the stepping thread, or ahead by a second one (threads=2).
    kernels = ("numba", "numpy") if compiled_step.available() else ("numpy",)
    own_points = dict(mesh_frequency_range=(400.0, 900.0), load_torque_range=(20.0, 40.0))
    fixed = dict(mesh_frequency_range=None, load_torque_range=None, model_uncertainty=None)
    for env_id, shared_kw, own_kw in (
        ("SpurGear-v0", {}, own_points),
        # the benchmark tasks: one shared point, or contexts per env (their default)
        ("SpurGearBenchmark-v0", fixed, {}),
        ("SpurGearSensors-v0", fixed, {}),
    ):
        runs = [(k, 1) for k in kernels]
        if env_id == "SpurGearSensors-v0":
            runs.insert(1, (kernels[0], 2))
        for kernel, threads in runs:
            kw = dict(kernel=kernel, threads=threads)
            shared = max(vector_rate(1024, 2047, env_id, **kw, **shared_kw) for _ in "ab")
            own = max(vector_rate(1024, 1023, env_id, **kw, **own_kw) for _ in "ab")
            label = kernel if threads == 1 else f"{kernel}, threads={threads}"
            print(
                f"{env_id} vector env ({label}), 1024 envs: shared point "
                f"{shared / 1e6:.1f} M env-steps/s (target >= 10, {shared / cart:.0f}x "
                f"CartPole), one point each {own / 1e6:.2f} M (target >= 1.5)"
            )

    # What training sees: whole episodes, each reset building the plant of new contexts
    # (1024 envs' resets in one step, as all episodes end together here).
    for env_id in ("SpurGearBenchmark-v0", "SpurGearSensors-v0"):
        rate = episode_rate(env_id)
        print(
            f"{env_id} vector env, 1024 envs, two whole episodes with their resets "
            f"(contexts per env and episode): {rate / 1e6:.2f} M env-steps/s"
        )

    env = gym.make(
        "SpurGear-v0", mesh_frequency_range=(200.0, 2000.0), contact_ratio_range=(1.6, 2.1)
    )
    env.reset(seed=0)
    times = []
    for _ in range(50):
        t0 = time.perf_counter()
        env.reset()
        times.append(time.perf_counter() - t0)
    print(
        f"reset with a new operating point: median {np.median(times) * 1e3:.2f} ms "
        f"(target < 5 ms), {np.median(times) * cart:.0f} CartPole steps"
    )
    # Resets of the benchmark's contexts with the stiffness of the geometry, and with a
    # cracked tooth whose depth is drawn per episode (SpurGearFault-v0).
    for label, env_id, kw, target in (
        ("geometric stiffness", "SpurGearBenchmark-v0", {"mesh": "potential_energy"}, 5),
        ("cracked tooth, depth drawn", "SpurGearFault-v0", {}, 15),
        ("the same, generated root", "SpurGearFault-v0", {"mesh": "potential_energy"}, 15),
    ):
        env = gym.make(env_id, **kw)
        env.reset(seed=0)
        times = []
        for i in range(20):
            t0 = time.perf_counter()
            env.reset(seed=100 + i)
            times.append(time.perf_counter() - t0)
        print(
            f"reset, {label}: median {np.median(times) * 1e3:.1f} ms (target < {target} ms), "
            f"{np.median(times) * cart:.0f} CartPole steps"
        )


if __name__ == "__main__":
    main()

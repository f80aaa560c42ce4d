"""Benchmark: the libraries' default settings on ``SpurGearBacklash-v0``.

For each algorithm: ``Algo("MlpPolicy", env)`` with nothing set but the seed and the CPU
(SB3 PPO, SAC, TD3; RLlib PPO with ``PPOConfig()`` and only the environment named), a
short training run, then the deterministic policy on 3 evaluation episodes (seeds 100
to 102) against the open loop on the same episodes: the y1 reduction in dB (positive:
the agent beats the open loop). Also printed: the episode lengths of a uniform random
policy (all 2048: nothing ends an episode early). Not a test of times; the slow test
``tests/test_agents.py::test_ppo_defaults_beat_the_open_loop_on_the_backlash_id`` runs
the PPO case.

    .venv/bin/python benchmarks/bench_defaults.py [--algos ppo,sac,td3,rllib-ppo]
        [--ppo-steps 100000] [--sac-steps 20000] [--td3-steps 40000] [--rllib-iterations 10]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import gear_env  # noqa: F401  (registers the ids)

ENV_ID = "SpurGearBacklash-v0"
EVAL_SEEDS = (100, 101, 102)


def mean_vibration(policy) -> float:
    """Mean of info['vibration'] over the evaluation episodes (open loop: about 1)."""
    env = gym.make(ENV_ID)
    out = []
    for seed in EVAL_SEEDS:
        obs, _ = env.reset(seed=seed)
        done, vib = False, []
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            vib.append(info["vibration"])
            done = terminated or truncated
        out.append(np.mean(vib))
    return float(np.mean(out))


def random_lengths(n: int = 5) -> list[int]:
    lengths = []
    for seed in range(n):
        env = gym.make(ENV_ID)
        env.reset(seed=seed)
        env.action_space.seed(seed)
        steps, done = 0, False
        while not done:
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            steps += 1
            done = terminated or truncated
        lengths.append(steps)
    return lengths


def sb3(name: str, steps: int) -> tuple[float, float]:
    import torch
    from stable_baselines3 import PPO, SAC, TD3

    torch.set_num_threads(1)
    cls = {"ppo": PPO, "sac": SAC, "td3": TD3}[name]
    model = cls("MlpPolicy", gym.make(ENV_ID), seed=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(steps)
    wall = time.perf_counter() - t0
    return mean_vibration(lambda o: model.predict(o, deterministic=True)[0]), wall


def rllib_ppo(iterations: int) -> tuple[float, float]:
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        algo = PPOConfig().environment(f"gear_env:{ENV_ID}").build_algo()
        t0 = time.perf_counter()
        for _ in range(iterations):
            algo.train()
        wall = time.perf_counter() - t0
        module = algo.get_module()

        def act(obs):
            import torch

            out = module.forward_inference({"obs": torch.as_tensor(obs[None])})
            mean = out["action_dist_inputs"][0, :1].detach().numpy()
            return np.clip(mean, -1.0, 1.0).astype(np.float32)

        return mean_vibration(act), wall
    finally:
        ray.shutdown()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--algos", default="ppo,sac,td3,rllib-ppo")
    ap.add_argument("--ppo-steps", type=int, default=100_000)
    ap.add_argument("--sac-steps", type=int, default=20_000)
    ap.add_argument("--td3-steps", type=int, default=40_000)
    ap.add_argument("--rllib-iterations", type=int, default=10)
    args = ap.parse_args()
    print(f"{ENV_ID}: uniform random policy, episode lengths {random_lengths()}")
    open_loop = mean_vibration(lambda o: np.zeros(1, np.float32))
    print(f"{'algorithm':<10} {'steps':>8} {'train [s]':>10} {'vibration':>10} {'dB':>7}")
    print(f"{'open loop':<10} {'':>8} {'':>10} {open_loop:>10.4f} {0.0:>7.2f}")
    for name in args.algos.split(","):
        if name == "rllib-ppo":
            vib, wall = rllib_ppo(args.rllib_iterations)
            steps = f"{args.rllib_iterations} it"
        else:
            n = {"ppo": args.ppo_steps, "sac": args.sac_steps, "td3": args.td3_steps}[name]
            vib, wall = sb3(name, n)
            steps = str(n)
        db = 10 * np.log10(open_loop / vib)
        print(f"{name:<10} {steps:>8} {wall:>10.0f} {vib:>10.4f} {db:>7.2f}")


if __name__ == "__main__":
    main()

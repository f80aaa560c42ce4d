"""Benchmark: training throughput of each benchmark entry, against CartPole-v1 with the
same algorithm and settings, measured in the same run.

The agents' updates, not the environment, take most of a run's time: this prints, per
entry, SB3's training steps per second (environment steps, the updates included, the
protocol's evaluations left out) through ``spurgear train``'s own pipeline
(:func:`agents.train.train`), beside CartPole-v1 trained by the same algorithm with the
same hyperparameters (its ``n_envs`` copies under ``DummyVecEnv`` and ``VecNormalize``
where the entry normalises), and the ratio. A ratio near 1 says the learner dominates; a
ratio well below 1, that the task's environment or a base controller does. Not a test:
nothing asserts a time.

    .venv/bin/python benchmarks/bench_training.py [--steps N] [--threads T] [--entries E ...]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize

import gear_env  # noqa: F401  (registers the environments)
from agents.benchmark_v2 import SPEC_V2, load_spec_v2
from agents.config import action_noise
from agents.policies import POLICIES
from agents.train import ALGOS, NOT_ALGO_KEYS, ON_POLICY, load_hyperparams, train

#: Steps of an entry as a multiple of --steps (beyond an off-policy run's learning_starts),
#: by algorithm: an off-policy or recurrent update costs more a step.
SHARE = {"sac": 0.5, "td3": 0.5, "ppo_lstm": 0.25}


def entries() -> list[tuple[str, str, str, Path, float]]:
    """Every entry of the protocol-2 table (agents/benchmark_v2.toml, the one list of
    them): label, algorithm, registered id, hyperparameter file, share of --steps."""
    spec = load_spec_v2(SPEC_V2)
    return [(n, e.algo, e.env, e.config, SHARE.get(e.algo, 1.0)) for n, e in spec.entries.items()]


def gear_rate(algo: str, env_id: str, config: Path, steps: int, threads: int) -> float:
    """Training steps per second of ``spurgear train`` on the entry (no evaluation)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        train(
            algo,
            env_id=env_id,
            timesteps=steps,
            seed=0,
            out=out,
            config=config,
            eval_freq=10 * steps,
            threads=threads,
        )
        wall = json.loads((out / "train.json").read_text())[-1]["wall_time_s"]
    return steps / wall


def vector_env(make: Callable[[], gym.Env], hp: dict[str, Any]) -> VecEnv:
    """The entry's ``n_envs`` copies of ``make()`` under ``DummyVecEnv``, and
    ``VecNormalize`` with its settings where the entry normalises."""
    venv: VecEnv = DummyVecEnv([make] * int(hp.get("n_envs", 1)))
    normalize = hp.get("normalize")
    if normalize:
        venv = VecNormalize(venv, **(normalize if isinstance(normalize, dict) else {}))
    return venv


def algorithm_kwargs(hp: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The entry's arguments of the algorithm's constructor (its exploration noise for a
    one-dimensional action included) and, apart, its ``policy_kwargs``."""
    kwargs = {k: v for k, v in hp.items() if k not in NOT_ALGO_KEYS}
    noise = action_noise(hp, 1)
    if noise is not None:
        kwargs["action_noise"] = noise
    return kwargs, dict(kwargs.pop("policy_kwargs", {}) or {})


def cartpole_rate(algo: str, env_id: str, config: Path, steps: int, threads: int) -> float:
    """Training steps per second of the same algorithm and settings on CartPole-v1 (SAC
    and TD3 on Pendulum-v1: they need a continuous action)."""
    import torch

    torch.set_num_threads(threads)
    hp = load_hyperparams(algo, env_id, config)
    reference = "CartPole-v1" if algo in ON_POLICY else "Pendulum-v1"
    venv = vector_env(lambda: gym.make(reference), hp)
    kwargs, policy_kwargs = algorithm_kwargs(hp)
    if reference == "CartPole-v1":
        policy_kwargs.pop("log_std_init", None)  # (a continuous action's setting)
    policy = hp.get("policy", "MlpPolicy")
    if policy in POLICIES:  # the package's own (an asymmetric actor-critic): SB3's MLP
        policy = "MlpPolicy"
        for key in ("actor_entries", "frame_entries"):
            policy_kwargs.pop(key, None)
    model = ALGOS[algo](policy, venv, seed=0, device="cpu", policy_kwargs=policy_kwargs, **kwargs)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - t0
    venv.close()
    return steps / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=32768, help="PPO steps an entry")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    table = entries()
    labels = [entry[0] for entry in table]
    parser.add_argument(
        "--entries", nargs="+", choices=labels, default=labels, help="entries to measure"
    )
    args = parser.parse_args()
    for label, algo, env_id, config, share in table:
        if label not in args.entries:
            continue
        # (an off-policy run first fills its buffer for learning_starts steps: past them)
        starts = int(load_hyperparams(algo, env_id, config).get("learning_starts", 0))
        steps = max(int(args.steps * share), 1024) + (starts if algo not in ON_POLICY else 0)
        ours = gear_rate(algo, env_id, config, steps, args.threads)
        ref = cartpole_rate(algo, env_id, config, steps, args.threads)
        name = "CartPole-v1" if algo in ON_POLICY else "Pendulum-v1"
        print(
            f"{label:26s} {env_id:22s} {ours:8,.0f} steps/s; {name} with its settings "
            f"{ref:8,.0f} steps/s; ratio {ours / ref:.2f} ({steps} steps, "
            f"{args.threads} torch thread{'s' if args.threads > 1 else ''})",
            flush=True,
        )


if __name__ == "__main__":
    main()

"""Benchmark: does a JAX backend (SBX, ``sbx-rl``) train the full-state entries faster
than SB3 on this machine? Not a dependency of the package: the measurement behind
docs/agents.md's "Training throughput" (it did not pay enough to ship as an extra).

Per entry, SB3's and SBX's algorithm of the same name train on the same vector env
(``n_envs`` copies of the registered task under ``DummyVecEnv`` and ``VecNormalize``,
the entry's ``env_kwargs``) with the entry's hyperparameters, one core's worth of
threads each (torch and XLA), alternately ``--repeats`` times; printed: environment
steps per second past the warm-up (PPO: one rollout; SAC and TD3: ``learning_starts``)
and the ratio SBX / SB3. Nothing asserts a time.

    .venv/bin/python -m pip install -c constraints.txt sbx-rl==0.28.0  # (jax; not in [all])
    .venv/bin/python benchmarks/bench_sbx.py [--steps N] [--repeats R]
"""

from __future__ import annotations

import argparse
import os
import time

# one XLA thread, as torch gets one (set before jax is imported)
os.environ.setdefault(
    "XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
)

import gymnasium as gym
from bench_training import algorithm_kwargs, vector_env  # (this folder: the same env, kwargs)

import gear_env  # noqa: F401  (registers the environments)
from agents.train import ALGOS, HYPERPARAMS, load_hyperparams

#: (label, algorithm, registered id, hyperparameter file, steps as a multiple of --steps)
ENTRIES = (
    ("ppo_full_state", "ppo", "SpurGearBenchmark-v0", "ppo.yml", 4.0),
    ("sac_full_state", "sac", "SpurGearBenchmark-v0", "sac.yml", 1.0),
    ("td3_full_state", "td3", "SpurGearBenchmark-v0", "td3.yml", 1.0),
)


def rate(library: str, algo: str, env_id: str, hp: dict, steps: int) -> float:
    """Environment steps per second of ``library``'s ``algo`` past its warm-up."""
    kwargs, policy_kwargs = algorithm_kwargs(hp)
    if library == "sb3":
        cls = ALGOS[algo]
    else:
        import flax.linen
        import sbx

        cls = getattr(sbx, algo.upper())
        if algo == "ppo":  # (SB3's PPO MLP is tanh; SBX's default is too, said here)
            policy_kwargs["activation_fn"] = flax.linen.tanh
    env_kwargs = dict(hp.get("env_kwargs") or {})
    venv = vector_env(lambda: gym.make(env_id, **env_kwargs), hp)
    venv.seed(0)
    model = cls("MlpPolicy", venv, seed=0, policy_kwargs=policy_kwargs, verbose=0, **kwargs)
    warm = int(hp.get("learning_starts", 0)) or int(hp["n_steps"]) * int(hp["n_envs"])
    model.learn(warm)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    wall = time.perf_counter() - t0
    venv.close()
    return steps / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=16000, help="SAC/TD3 steps an entry")
    parser.add_argument("--repeats", type=int, default=2, help="alternations per entry")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    try:
        import sbx
    except ImportError:
        raise SystemExit(
            "sbx is not installed: "
            ".venv/bin/python -m pip install -c constraints.txt sbx-rl==0.28.0"
        ) from None
    print(f"sbx {sbx.__version__}, one torch thread, one XLA thread")
    for label, algo, env_id, file, share in ENTRIES:
        hp = load_hyperparams(algo, env_id, HYPERPARAMS / file)
        steps = int(args.steps * share)
        rates: dict[str, list[float]] = {"sb3": [], "sbx": []}
        for _ in range(args.repeats):
            for library in rates:
                rates[library].append(rate(library, algo, env_id, hp, steps))
        sb3, jax = max(rates["sb3"]), max(rates["sbx"])
        print(
            f"{label:16s} SB3 {sb3:7,.0f} steps/s, SBX {jax:7,.0f} steps/s; ratio "
            f"{jax / sb3:.2f} (best of {args.repeats}, {steps} steps past the warm-up)",
            flush=True,
        )


if __name__ == "__main__":
    main()

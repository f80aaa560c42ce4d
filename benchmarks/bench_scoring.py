"""Benchmark: scoring a controller when a set's copies of a context are one episode.

On a noise-free task whose contexts the options all set, the version-2 sets' episode
seeds change nothing (``env.unwrapped.episode_key``); ``baselines.scores.run_episodes``
plays each such episode once. This times it against playing every copy with
``run_episode`` in the same run, on the first ``--episodes`` episodes of
``benchmark-validation`` (2 seeds a context) with the nominal periodic LQR, and prints
the ratio. Not a test: nothing asserts a time.

    .venv/bin/python benchmarks/bench_scoring.py [--episodes N]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

from baselines.policies import make_policy
from baselines.scores import run_episode, run_episodes
from gear_env.envs.evaluation_sets import evaluation_set


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=48, help="episodes of the set")
    args = parser.parse_args()
    frozen = evaluation_set("benchmark-validation")

    def make() -> gym.Env:
        return gym.make(frozen.env_id, **frozen.env_kwargs)

    episodes = [(o, s) for _, o, s in frozen.episodes()][: args.episodes]
    t0 = time.perf_counter()
    run_episodes(make, make_policy("nominal-lqr"), episodes)
    once = time.perf_counter() - t0
    env = make()
    t0 = time.perf_counter()
    for options, seed in episodes:
        run_episode(env, make_policy("nominal-lqr"), options, seed)
    every = time.perf_counter() - t0
    env.close()
    print(
        f"{len(episodes)} episodes of benchmark-validation, nominal LQR: each episode once "
        f"{once:.1f} s, every copy {every:.1f} s, ratio {every / once:.2f}"
    )


if __name__ == "__main__":
    main()

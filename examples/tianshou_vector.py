"""Tianshou's vector environments on SpurGear-v0, unchanged.

``DummyVectorEnv`` (and ``SubprocVectorEnv``, with the ``__main__`` guard) take factories
of Gymnasium environments; a random policy runs one short collection here.

    python examples/tianshou_vector.py [steps]
"""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
from tianshou.env import DummyVectorEnv

import gear_env  # noqa: F401  (registers the ids)


def main(steps: int = 32) -> float:
    envs = DummyVectorEnv([lambda: gym.make("SpurGearBacklash-v0") for _ in range(4)])
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    total = 0.0
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, size=(4, 1)).astype(np.float32)
        _, reward, _, _, _ = envs.step(action)
        total += float(np.mean(reward))
    envs.close()
    return total / steps


if __name__ == "__main__":
    print(f"mean reward a step: {main(int(sys.argv[1]) if len(sys.argv) > 1 else 32):.2f}")

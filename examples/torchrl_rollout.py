"""TorchRL on SpurGear-v0: ``GymEnv(id, num_envs=4)`` and a rollout, unchanged.

TorchRL runs ``num_envs`` environments as Gymnasium's ``AsyncVectorEnv`` (new processes:
keep the ``__main__`` guard) and stacks every ``info`` entry as a tensor, which works
because gear_env's ``info`` holds numbers and arrays only (the operating point as a
float64 array, docs/environment.md).

    python examples/torchrl_rollout.py [steps]
"""

from __future__ import annotations

import sys

from torchrl.envs import GymEnv

import gear_env  # noqa: F401  (registers the ids)


def main(steps: int = 16) -> dict[str, tuple[int, ...]]:
    env = GymEnv("SpurGear-v0", num_envs=4)
    try:
        rollout = env.rollout(steps, break_when_any_done=False)
    finally:
        env.close()
    return {
        "reward": tuple(rollout["next", "reward"].shape),
        "operating_point": tuple(rollout["next", "operating_point"].shape),
    }


if __name__ == "__main__":
    print(main(int(sys.argv[1]) if len(sys.argv) > 1 else 16))

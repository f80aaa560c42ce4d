"""A CleanRL-style loop on SpurGearBacklash-v0: Gymnasium's vector env with
``RecordEpisodeStatistics`` and a Gaussian policy's default exploration (std 1), as
CleanRL's ``ppo_continuous_action.py`` collects its rollouts.

With such exploration use ``SpurGearBacklash-v0``: on the linear-mesh ids, wide random
torques separate the teeth and end the episode within a few steps; here the backlash
makes separation part of the model and the action scale is 2.5 N m, so every episode
runs its 2048 steps (README, "Control the gearbox").

    python examples/cleanrl_loop.py [steps]
"""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import torch
from torch import nn

import gear_env  # noqa: F401  (registers the ids)


def make_env(env_id: str):
    def thunk():
        env = gym.make(env_id)
        env = gym.wrappers.RecordEpisodeStatistics(env)
        return gym.wrappers.ClipAction(env)

    return thunk


def main(steps: int = 128, env_id: str = "SpurGearBacklash-v0") -> dict[str, float]:
    torch.set_num_threads(1)
    envs = gym.vector.SyncVectorEnv([make_env(env_id) for _ in range(4)])
    n_obs = int(np.prod(envs.single_observation_space.shape))
    actor = nn.Sequential(nn.Linear(n_obs, 64), nn.Tanh(), nn.Linear(64, 1))
    log_std = torch.zeros(1)  # CleanRL's initial exploration: std 1
    obs, _ = envs.reset(seed=0)
    ended = 0
    rewards = []
    for _ in range(steps):
        with torch.no_grad():
            mean = actor(torch.as_tensor(obs, dtype=torch.float32))
            action = torch.normal(mean, log_std.exp().expand_as(mean)).numpy()
        obs, reward, terminated, _, _ = envs.step(action)
        ended += int(np.sum(terminated))
        rewards.append(float(np.mean(reward)))
    envs.close()
    return {"terminated": ended, "mean_reward": float(np.mean(rewards))}


if __name__ == "__main__":
    print(main(int(sys.argv[1]) if len(sys.argv) > 1 else 128))

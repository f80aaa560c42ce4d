"""Gymnasium's own wrappers and tools on the package's ids, as the README shows them."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_match import check_environments_match
from gymnasium.wrappers import (
    FrameStackObservation,
    NormalizeObservation,
    NormalizeReward,
    RecordEpisodeStatistics,
    RecordVideo,
    RescaleAction,
)

import gear_env  # noqa: F401


def test_the_common_wrappers_compose_on_the_torque_task():
    env = gym.make("SpurGearBacklash-v0", max_episode_steps=64)
    env = RecordEpisodeStatistics(env)
    env = NormalizeReward(NormalizeObservation(env))
    env = FrameStackObservation(
        RescaleAction(env, np.float32(-2.0), np.float32(2.0)), stack_size=4
    )
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4, 13)
    done, info = False, {}
    while not done:
        obs, _, terminated, truncated, info = env.step(np.array([0.5], dtype=np.float32))
        done = terminated or truncated
    assert truncated and info["episode"]["l"] == 64 and obs.shape == (4, 13)


def test_two_makes_of_an_id_match_step_for_step():
    check_environments_match(
        gym.make("SpurGearBenchmark-v0"),
        gym.make("SpurGearBenchmark-v0"),
        num_steps=200,
        seed=3,
        skip_render=True,
    )


def test_record_video_writes_an_episode(tmp_path):
    pytest.importorskip("moviepy")  # the [zoo] extra brings it
    env = gym.make("SpurGear-v0", render_mode="rgb_array", max_episode_steps=32)
    folder = tmp_path / "videos"
    env = RecordVideo(env, str(folder), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        *_, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
        done = terminated or truncated
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 10_000

"""The residual policy on the LQG (agents/residual.py)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.residual import LQGResidual
from baselines.output_feedback import PeriodicLQGPolicy
from gear_env.support.validation import InputError

ID = "SpurGearSensors-v0"
STEPS = 300


def test_a_zero_residual_is_the_lqg_closed_loop_step_for_step():
    """With a = 0 every applied action, observation and reward is the LQG's own closed
    loop on the same seed, bit for bit."""
    plain = gym.make(ID)
    lqg = PeriodicLQGPolicy()
    obs, info = plain.reset(seed=7)
    lqg.reset(plain)
    expected = []
    for _ in range(STEPS):
        u = lqg.act(obs, info)
        obs, reward, *_, info = plain.step(u)
        expected.append((float(u[0]), reward, obs.copy()))
    wrapped = LQGResidual(gym.make(ID))
    aug, info = wrapped.reset(seed=7)
    assert aug.shape == wrapped.observation_space.shape
    for u, reward, inner in expected:
        aug, r, *_, info = wrapped.step(np.zeros(1, dtype=np.float32))
        assert info["applied_action"] == u == info["lqg_action"]
        assert r == reward
        np.testing.assert_array_equal(aug[: inner.size], inner)


def test_the_filter_predicts_with_the_action_applied():
    """A constant correction: the LQG's pending action is the applied total, and the
    total is bounded by the torque bound."""
    env = LQGResidual(gym.make(ID), authority=0.5)
    env.reset(seed=3)
    for _ in range(50):
        _, _, _, _, info = env.step(np.array([0.4], dtype=np.float32))
        total = info["lqg_action"] + 0.5 * float(np.float32(0.4))
        assert info["applied_action"] == pytest.approx(min(max(total, -1.0), 1.0), abs=1e-15)
        assert env.lqg.history[-2] == info["applied_action"]
    _, _, _, _, info = env.step(np.array([3.0], dtype=np.float32))
    assert info["residual_clipped"] == 1
    assert info["applied_action"] == pytest.approx(min(info["lqg_action"] + 0.5, 1.0))


# The estimate's entries have no bound (their scale is of order one), and a wrapper is
# what is checked: the checker's advice on both is expected. 24 s (each construction
# designs an LQG): make test-all.
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:.*Box observation space m:UserWarning")
@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version:UserWarning")
def test_the_wrapped_task_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    check_env(LQGResidual(gym.make(ID)), skip_render_check=True)


def test_residual_refusals():
    with pytest.raises(InputError, match="observation='sensors'"):
        LQGResidual(gym.make("SpurGearBenchmark-v0"))
    with pytest.raises(InputError, match="authority"):
        LQGResidual(gym.make(ID), authority=0.0)
    env = LQGResidual(gym.make(ID))
    env.reset(seed=0)
    with pytest.raises(InputError, match="finite"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(InputError, match="applied action"):
        env.lqg.record_applied(1.5)

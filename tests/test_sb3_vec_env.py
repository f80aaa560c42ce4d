"""The Stable-Baselines3 VecEnv adapter: same as DummyVecEnv of single envs; PPO runs."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")  # the [agents] extra
import gear_env  # noqa: F401
from agents.vec_env import SeededDummyVecEnv, SpurGearVecEnv


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"max_torque": 40.0, "load_torque_range": (20.0, 40.0)},
        {"mesh": "potential_energy", "fault": {"kind": "spall", "length": 2e-3, "width": 4e-3}},
    ],
)
def test_adapter_equals_dummy_vec_env(kw):
    n = 3
    ours = SpurGearVecEnv(n, max_episode_steps=30, **kw)
    ref = SeededDummyVecEnv(  # SB3's DummyVecEnv, seeded from the same streams
        [lambda: gym.make("SpurGear-v0", max_episode_steps=30, **kw) for _ in range(n)]
    )
    ours.seed(5)
    ref.seed(5)
    np.testing.assert_allclose(ours.reset(), ref.reset(), rtol=1e-5, atol=1e-5)
    rng = np.random.default_rng(1)
    for _ in range(80):
        actions = np.sign(rng.uniform(-1, 1, (n, 1))).astype(np.float32)
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = ref.step(actions)
        np.testing.assert_allclose(o1, o2, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(r1, r2, rtol=1e-6, atol=1e-6)
        np.testing.assert_array_equal(d1, d2)
        for a, b in zip(i1, i2, strict=True):
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            if "terminal_observation" in b:
                np.testing.assert_allclose(
                    a["terminal_observation"], b["terminal_observation"], rtol=1e-5, atol=1e-5
                )


def test_ppo_trains_on_the_adapter():
    import torch
    from stable_baselines3 import PPO

    venv = SpurGearVecEnv(4, max_episode_steps=64)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    before = [t.detach().clone() for t in model.policy.parameters()]
    model.learn(256)
    # The updates reached the network, the rollouts came from the env's reward, and
    # the policy still acts in the action space.
    assert any(
        not torch.equal(a, b) for a, b in zip(before, model.policy.parameters(), strict=False)
    )
    assert model.num_timesteps == 256
    assert np.isfinite(model.logger.name_to_value["train/value_loss"])
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 1) and np.all(np.isfinite(action))

"""tools/exploration_cost.py: the cost of exploring torques, and the learner's log."""

from __future__ import annotations

import pytest

from tools.exploration_cost import LearnerLog, torque_costs

ID = "SpurGearBenchmark-v0"


def test_exploring_torques_cost_more_the_wider_they_are():
    rows = torque_costs(ID, n_envs=2, steps=200, seed=0, std=0.2)
    assert rows["zero"]["abs_action"] == 0.0
    assert 0.14 < rows["gaussian"]["abs_action"] < 0.18  # E|N(0, 0.2)| = 0.16
    with pytest.raises(ValueError, match="std must be a positive number"):
        torque_costs(ID, std=0.0)
    assert rows["zero"]["mean"] > rows["gaussian"]["mean"] > rows["uniform"]["mean"]


def test_the_learner_log_sees_the_raw_reward_by_window(tmp_path):
    from agents.train import train

    config = tmp_path / "sac.yml"
    config.write_text(
        f"{ID}:\n  n_envs: 2\n  learning_starts: 32\n"
        "  normalize: \"{'norm_obs': True, 'norm_reward': True}\"\n"
        '  policy_kwargs: "dict(net_arch=[16, 16])"\n'
    )
    log = LearnerLog(window=32)
    train(
        "sac",
        env_id=ID,
        timesteps=96,
        seed=0,
        out=tmp_path / "run",
        config=config,
        eval_freq=10**6,
        callbacks=[log],
    )
    assert [r["timesteps"] for r in log.rows] == [32, 64, 96]
    for row in log.rows:
        # raw rewards (the task's: a step costs at least the action's share, <= 0)
        assert row["mean"] < 0 and 0 < row["abs_action"] <= 1
        assert row["return_std"] is not None and row["return_std"] > 0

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


def test_checkpoint_actions_read_a_quiet_actor_as_the_open_loop(tmp_path):
    """A TD3 actor started quiet and not yet trained (its warm-up longer than the run)
    acts 0 at every step: no action at the bound, no separation (the whole episode)."""
    from agents.train import train
    from tools.exploration_cost import checkpoint_actions

    config = tmp_path / "td3.yml"
    config.write_text(
        f"{ID}:\n  n_envs: 2\n  learning_starts: 1000\n  quiet_start: true\n"
        '  policy_kwargs: "dict(net_arch=[16, 16])"\n'
    )
    run = tmp_path / "run"
    train("td3", env_id=ID, timesteps=64, seed=0, out=run, config=config, eval_freq=32)
    rows = checkpoint_actions(run, [32, 64], episodes=1)
    assert [(r["timesteps"], r["episode"]) for r in rows] == [(32, 0), (64, 0)]
    for r in rows:
        assert r["abs_action"] == 0.0 and r["at_bound"] == 0.0 and r["steps"] == 2048
    # the periodic LQR on the same episode: a torque, within the bound, never separating
    from tools.exploration_cost import controller_actions

    (lqr,) = controller_actions("periodic-lqr", ID, episodes=1)
    assert lqr["steps"] == 2048 and 0.0 < lqr["abs_action"] < 0.5 and lqr["at_bound"] == 0.0
    with pytest.raises(ValueError, match="episodes"):
        controller_actions("periodic-lqr", ID, episodes=0)

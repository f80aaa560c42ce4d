"""Agents: train end to end, save, load, resume, evaluate (a few thousand steps)."""

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

import gear_env  # noqa: F401
from agents.evaluate import contact_ratio_regret, evaluate_run
from agents.train import HYPERPARAMS, load_agent, load_hyperparams, train
from baselines.evaluate import evaluate


@pytest.fixture(scope="module")
def torque_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("agents") / "ppo"
    train("ppo", "torque", timesteps=2048, n_envs=2, seed=0, out=out, eval_freq=1024)
    return out


def test_hyperparameter_files_parse_and_name_registered_envs():
    for name in ("ppo", "sac"):
        data = yaml.safe_load((HYPERPARAMS / f"{name}.yml").read_text())
        for env_id, entry in data.items():
            assert env_id in gym.registry, env_id
            assert entry["policy"] == "MlpPolicy" and entry["n_timesteps"] > 0
    hp = load_hyperparams("ppo", "torque")
    assert isinstance(hp["policy_kwargs"], dict) and hp["normalize"]["norm_obs"] is True
    with pytest.raises(ValueError, match="SAC needs a continuous action"):
        load_hyperparams("sac", "contact_ratio")
    with pytest.raises(ValueError, match="algo must be one of"):
        load_hyperparams("dqn", "torque")


def test_torque_run_writes_everything(torque_run):
    for name in (
        "config.yml",
        "model.zip",
        "vecnormalize.pkl",
        "train.json",
        "best/best_model.zip",
    ):
        assert (torque_run / name).exists(), name
    assert list((torque_run / "checkpoints").glob("model_*_steps.zip"))
    assert list((torque_run / "tb").iterdir())
    lines = (torque_run / "eval" / "protocol.jsonl").read_text().splitlines()
    assert "reduction_db" in json.loads(lines[-1])
    with pytest.raises(FileExistsError):
        train("ppo", "torque", timesteps=512, n_envs=2, out=torque_run)


def test_vecnormalize_statistics_survive_save_and_load(torque_run):
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.train import make_env

    agent = load_agent(torque_run)
    stats = VecNormalize.load(str(torque_run / "vecnormalize.pkl"), make_env("torque", 1, 0, None))
    np.testing.assert_array_equal(agent.vecnormalize.obs_rms.mean, stats.obs_rms.mean)
    assert stats.obs_rms.count > 2000  # the statistics saw the training steps
    assert not np.allclose(stats.obs_rms.var, 1.0)


def test_evaluation_of_an_agent_is_deterministic(torque_run):
    a = evaluate(load_agent(torque_run), episodes=2, seed=4, max_episode_steps=64)
    b = evaluate(load_agent(torque_run), episodes=2, seed=4, max_episode_steps=64)
    assert a == b


def test_resume_continues_from_the_last_checkpoint(torque_run, tmp_path):
    import shutil

    run = tmp_path / "resumed"
    shutil.copytree(torque_run, run)
    train("ppo", "torque", timesteps=3072, n_envs=2, seed=0, out=run, resume=True, eval_freq=1024)
    history = json.loads((run / "train.json").read_text())
    assert history[-1]["resumed_from"] > 0 and history[-1]["timesteps"] >= 3072


def test_evaluate_run_compares_with_every_baseline(torque_run, tmp_path):
    path = evaluate_run(torque_run, episodes=2, seed=0, out=tmp_path)
    text = path.read_text()
    for name in ("zero", "lqr", "feedforward", "periodic-lqr", "ppo agent"):
        assert name in text, name
    assert (tmp_path / "y1_control.png").stat().st_size > 5000


def test_contact_ratio_mode_end_to_end(tmp_path):
    run = tmp_path / "cr"
    train("ppo", "contact_ratio", timesteps=256, n_envs=2, seed=0, out=run, eval_freq=256)
    agent = load_agent(run)
    r = contact_ratio_regret(agent, points=4, seed=0)
    assert r["mean_regret"] >= 0 and 0 <= r["optimal_fraction"] <= 1
    path = evaluate_run(run, episodes=4, seed=0, out=tmp_path / "ev")
    assert "always eps = 1.6456" in path.read_text()

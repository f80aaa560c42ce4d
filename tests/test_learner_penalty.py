"""The learner's own separation penalty (agents/learner_penalty.py): the training
environments' reward at a terminating step, and only there, and nothing that scores."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from stable_baselines3.common.vec_env import VecMonitor

from agents.learner_penalty import LearnerPenalty
from agents.vec_env import SpurGearVecEnv
from gear_env.support.validation import InputError

ID = "SpurGear-v0"  # full-scale random torques separate its teeth within an episode


def _rollout(venv, steps=600):
    rng = np.random.default_rng(5)
    venv.reset()
    out = []
    for _ in range(steps):
        action = rng.choice([-1.0, 1.0], size=(venv.num_envs, 1)).astype(np.float32)
        _, reward, dones, infos = venv.step(action)
        terminated = dones & ~np.array([i["TimeLimit.truncated"] for i in infos])
        returns = [i["episode"]["r"] if "episode" in i else None for i in infos]
        out.append((reward.copy(), terminated, returns))
    return out


def test_a_terminating_step_carries_the_learners_penalty_and_nothing_else_changes():
    from agents.train import make_env

    task = make_env(ID, 2, 3, None)
    learner = make_env(ID, 2, 3, None, learner_penalty=5.0)
    assert isinstance(learner, LearnerPenalty) and not isinstance(task, LearnerPenalty)
    (penalty,) = set(task.get_attr("separation_penalty"))
    a, b = _rollout(task), _rollout(learner)
    ends = 0
    for (ra, ta, returns_a), (rb, tb, returns_b) in zip(a, b, strict=True):
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(rb[~ta], ra[~ta])
        # float32 rewards near -1e3: each rounding errs by half an ulp there (3e-5)
        np.testing.assert_allclose(rb[ta], ra[ta] + penalty - 5.0, rtol=0, atol=1e-3)
        assert returns_a == returns_b  # VecMonitor below it logs the task's returns
        ends += int(ta.sum())
    assert ends > 0  # the rollout did separate the teeth


def test_a_time_limit_is_not_a_separation():
    inner = SpurGearVecEnv(2, max_episode_steps=3)
    venv = LearnerPenalty(VecMonitor(inner), 0.0)
    plain = VecMonitor(SpurGearVecEnv(2, max_episode_steps=3))
    for v in (venv, plain):
        v.seed(1)
        v.reset()
    zero = np.zeros((2, 1), dtype=np.float32)
    for _ in range(3):
        (_, r, d, i), (_, rp, _, _) = venv.step(zero), plain.step(zero)
        np.testing.assert_array_equal(r, rp)
    assert d.all() and all(x["TimeLimit.truncated"] for x in i)
    with pytest.raises(InputError, match="learner_separation_penalty"):
        LearnerPenalty(VecMonitor(SpurGearVecEnv(1)), -1.0)


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_the_setting_is_read_checked_and_reaches_the_training_environments_only(
    tmp_path: Path, algo
):
    from agents.train import _make_envs, _settings, _task, load_hyperparams

    config = tmp_path / "c.yml"
    config.write_text(f"{ID}:\n  n_envs: 2\n  learner_separation_penalty: 50\n")
    hp = load_hyperparams(algo, ID, config)
    assert hp["learner_separation_penalty"] == 50.0
    settings = _settings(
        tmp_path / "run",
        algo=algo,
        task=_task(ID),
        timesteps=64,
        n_envs=None,
        seed=0,
        config=config,
        resume=False,
        eval_freq=None,
    )
    env, eval_env = _make_envs(settings)
    assert isinstance(env, LearnerPenalty) and env.penalty == 50.0
    # EvalCallback's environment is wrapped alike (SB3 syncs VecNormalize along the
    # chain); what it reports is VecMonitor's, below the wrapper: the task's return
    assert isinstance(eval_env, LearnerPenalty) and isinstance(eval_env.venv, VecMonitor)
    assert "learner_separation_penalty" not in settings.algo_kwargs
    refused = ((-1, ">= 0, got -1"), (True, "must be a finite number"), ("'10'", "number"))
    for bad, message in refused:
        config.write_text(f"{ID}:\n  learner_separation_penalty: {bad}\n")
        with pytest.raises(InputError, match=message):
            load_hyperparams(algo, ID, config)


def test_a_run_with_the_learners_penalty_trains_evaluates_and_resumes(tmp_path):
    """EvalCallback syncs the normalisation along the wrappers; the protocol's scores
    are the task's. A few rollouts with an evaluation in each."""
    import json

    from agents.train import train

    config = tmp_path / "c.yml"
    config.write_text(
        "SpurGearBenchmark-v0:\n  n_envs: 2\n  n_steps: 32\n  batch_size: 32\n"
        "  normalize: \"{'norm_obs': True, 'norm_reward': True}\"\n"
        "  learner_separation_penalty: 20\n"
    )
    run = tmp_path / "run"
    common = dict(env_id="SpurGearBenchmark-v0", seed=0, out=run, eval_freq=64)
    train("ppo", timesteps=128, config=config, **common)
    train("ppo", timesteps=192, resume=True, **common)
    rows = (run / "eval" / "protocol.jsonl").read_text().splitlines()
    assert [json.loads(r)["timesteps"] for r in rows] == [64, 128, 192]

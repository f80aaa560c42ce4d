"""Agents: train end to end, save, load, resume, evaluate (a few thousand steps)."""

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")  # the [agents] extra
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
        "vecnormalize.npz",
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
    agent = load_agent(torque_run)
    with np.load(torque_run / "vecnormalize.npz", allow_pickle=False) as stats:
        np.testing.assert_array_equal(agent.vecnormalize.obs_rms.mean, stats["obs_mean"])
        assert stats["obs_count"] > 2000  # the statistics saw the training steps
        assert not np.allclose(stats["obs_var"], 1.0)
    assert not list(torque_run.rglob("*.pkl"))  # no pickle anywhere in a run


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
    # Each evaluation's training wall time counts the earlier sitting's too: from the
    # time of the evaluation it resumed at, which the first sitting's own time bounds.
    rows = [json.loads(x) for x in (run / "eval" / "protocol.jsonl").read_text().splitlines()]
    done = history[-1]["resumed_from"]
    earlier = [r["wall_time_s"] for r in rows if r["timesteps"] <= done]
    assert earlier == sorted(earlier) and 0 < earlier[-1] <= history[0]["wall_time_s"]
    resumed = [r["wall_time_s"] for r in rows if r["timesteps"] > done]
    assert resumed and resumed == sorted(resumed) and resumed[0] > earlier[-1]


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
    # The regret against brute force, checked on two policies whose answer is known.
    env = gym.make("SpurGearContactRatio-v0")

    class Oracle:
        def act(self, obs, info):
            point = env.unwrapped.point_from_info(info)
            return env.unwrapped.brute_force(point)["best_action"]

    class First:
        def act(self, obs, info):
            return 0

    oracle = contact_ratio_regret(Oracle(), points=4, seed=0)
    assert oracle["mean_regret"] == 0.0 and oracle["optimal_fraction"] == 1.0
    first = contact_ratio_regret(First(), points=4, seed=0)
    expected = []
    for i in range(4):
        env.reset(seed=i)
        best = env.unwrapped.brute_force()
        expected.append(best["best_reward"] - best["rewards"][0])
    assert first["mean_regret"] == pytest.approx(np.mean(expected), rel=1e-12)
    assert first["mean_regret"] > 0  # 1.6456 is never the best design
    assert r["mean_regret"] >= 0 and np.isfinite(r["mean_reward"])
    path = evaluate_run(run, episodes=4, seed=0, out=tmp_path / "ev")
    assert "always eps = 1.6456" in path.read_text()


def test_a_short_run_evaluates_and_checkpoints_sparingly(tmp_path):
    run = tmp_path / "short"
    train("ppo", "torque", timesteps=64, n_envs=2, seed=0, out=run)
    # One PPO rollout (512 x 2 steps) at least between evaluations: none inside this
    # run, and only the final model as a checkpoint.
    assert [p.name for p in (run / "checkpoints").glob("*.zip")] == ["model_1024_steps.zip"]
    assert json.loads((run / ".spurgear-run.json").read_text())["status"] == "complete"


def test_a_run_that_fails_after_parsing_leaves_nothing(tmp_path):
    config = tmp_path / "bad_env.yml"
    config.write_text("SpurGear-v0:\n  n_timesteps: 64\n  env_kwargs:\n    mesh: nope\n")
    run = tmp_path / "run"
    with pytest.raises(ValueError, match="mesh must be"):
        train("ppo", "torque", n_envs=2, out=run, config=config)
    assert not run.exists()
    with pytest.raises(ValueError, match="timesteps must be a positive integer"):
        train("ppo", "torque", timesteps=-5, out=run)
    with pytest.raises(ValueError, match="n_envs must be a positive integer"):
        train("ppo", "torque", n_envs=0, out=run)
    assert not run.exists()


def test_a_failing_resume_leaves_the_run_as_it_was(torque_run, tmp_path):
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(torque_run, run)
    before = (run / "config.yml").read_bytes()
    with pytest.raises(ValueError, match="resume it with the same"):
        train("sac", "torque", out=run, resume=True)
    with pytest.raises(ValueError, match="do not pass --config"):
        train("ppo", "torque", out=run, resume=True, config=HYPERPARAMS / "ppo.yml")
    assert (run / "config.yml").read_bytes() == before
    with pytest.raises(ValueError, match="not a spurgear train run"):
        train("ppo", "torque", out=tmp_path / "nothing", resume=True)


def test_resume_skips_a_damaged_checkpoint_and_keeps_the_history(torque_run, tmp_path):
    import shutil

    run = tmp_path / "damaged"
    shutil.copytree(torque_run, run)
    with np.load(run / "eval" / "evaluations.npz") as data:
        before = list(data["timesteps"])
    newest = run / "checkpoints" / "model_2048_steps.zip"
    newest.write_bytes(newest.read_bytes()[:1000])  # killed while saving
    with pytest.warns(UserWarning, match="model_2048_steps.zip is damaged"):
        train("ppo", "torque", timesteps=3072, out=run, resume=True, eval_freq=1024)
    history = json.loads((run / "train.json").read_text())
    assert history[-1]["resumed_from"] == 1024
    with np.load(run / "eval" / "evaluations.npz") as data:
        after = list(data["timesteps"])
    assert after[: len(before)] == before and len(after) > len(before)


def test_hyperparameter_strings_are_read_as_data():
    import torch

    from agents.config import parse_expression

    value = parse_expression(
        "dict(log_std_init=-2.0, net_arch=dict(pi=[64], vf=[64]), activation_fn=nn.Tanh)", "x"
    )
    assert value == {
        "log_std_init": -2.0,
        "net_arch": {"pi": [64], "vf": [64]},
        "activation_fn": torch.nn.Tanh,
    }
    assert parse_expression("{'norm_obs': True, 'clip_obs': 10.0}", "x")["clip_obs"] == 10.0
    for hostile in (
        "__import__('os').system('true')",
        "().__class__.__mro__[1].__subclasses__()",
        "dict(**{'a': 1})",
        "[x for x in ()]",
        "nn.__dict__",
        "1 + 1",
    ):
        with pytest.raises(ValueError, match="x: "):
            parse_expression(hostile, "x")


def test_schedules_and_rl_zoo_env_kwargs(tmp_path):
    config = tmp_path / "lin.yml"
    config.write_text(
        "SpurGear-v0:\n  learning_rate: lin_3e-4\n  clip_range: lin_0.2\n"
        "  env_kwargs:\n    phase_encoding: one_hot\n"
    )
    hp = load_hyperparams("ppo", "torque", config)
    assert hp["learning_rate"](1.0) == pytest.approx(3e-4)
    assert hp["learning_rate"](0.5) == pytest.approx(1.5e-4)
    assert hp["env_kwargs"] == {"phase_encoding": "one_hot"}
    shipped = load_hyperparams("ppo", "torque", HYPERPARAMS / "ppo_phase_one_hot.yml")
    assert shipped["env_kwargs"] == {"phase_encoding": "one_hot"}
    from agents.policies import PhaseLinearExtractor

    linear = load_hyperparams("ppo", "torque", HYPERPARAMS / "ppo_phase_linear.yml")
    assert linear["policy_kwargs"]["features_extractor_class"] is PhaseLinearExtractor
    assert linear["policy_kwargs"]["net_arch"] == {"pi": [], "vf": [128, 128]}


def test_a_normalize_mapping_may_set_the_returns_discount_and_nothing_unknown(tmp_path):
    from agents.train import make_env
    from gear_env.support.validation import InputError

    assert make_env("SpurGear-v0", 1, 0, {"norm_reward": True}).gamma == 0.99  # the default
    assert make_env("SpurGear-v0", 1, 0, {"norm_reward": True, "gamma": 0.9}).gamma == 0.9
    config = tmp_path / "c.yml"
    config.write_text("SpurGear-v0:\n  normalize: \"{'norm_obs': True, 'norm_rewards': True}\"\n")
    with pytest.raises(InputError, match=r"unknown VecNormalize argument\(s\) norm_rewards"):
        load_hyperparams("ppo", "torque", config)


@pytest.mark.slow  # 100k steps of PPO, about 70 s on one core
def test_ppo_defaults_beat_the_open_loop_on_the_backlash_id():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import bench_defaults

    assert bench_defaults.random_lengths(3) == [2048] * 3  # nothing ends an episode
    open_loop = bench_defaults.mean_vibration(lambda o: np.zeros(1, np.float32))
    vibration, _ = bench_defaults.sb3("ppo", 100_000)
    assert 10 * np.log10(open_loop / vibration) > 3.0  # measured 7.9 dB


def test_phase_linear_policy_represents_the_periodic_optimum():
    """agents.policies.PhaseLinearExtractor with no hidden policy layer: the mean action
    is a phase-scheduled affine law of the observation. The periodic optimum is one: its
    gains lie in the row space of the observation (the rigid rotation it ignores is the
    one unobserved direction; residual 1e-14), and with the weights set from them the
    policy returns what the periodic LQR does (float32 observations: 1e-8)."""
    import torch as th
    from stable_baselines3 import PPO

    from agents.config import parse_expression
    from agents.policies import PhaseLinearExtractor
    from baselines.controllers import PeriodicLQRPolicy
    from baselines.scores import run_episode

    env = gym.make("SpurGear-v0", phase_encoding="one_hot", max_episode_steps=256)
    e = env.unwrapped
    env.reset(seed=0)
    n_lin, n_ph = e.phase_slice.start, e.samples_per_mesh
    kwargs = parse_expression(
        "dict(features_extractor_class=PhaseLinearExtractor, features_extractor_kwargs="
        f"dict(n_linear={n_lin}, n_phases={n_ph}), net_arch=dict(pi=[], vf=[64, 64]))",
        "test",
    )
    assert kwargs["features_extractor_class"] is PhaseLinearExtractor
    model = PPO("MlpPolicy", env, policy_kwargs=kwargs, device="cpu", seed=0)
    lqr = PeriodicLQRPolicy()
    lqr.reset(env)
    rows = e.plant.linear_rows / e.scale[:, None]  # obs = rows (x - x_s)
    pinv = np.linalg.pinv(rows)
    weights = np.zeros((1, n_ph * (n_lin + 1)))
    for j in range(n_ph):
        w = lqr.gains[j] @ pinv
        assert np.abs(w @ rows - lqr.gains[j]).max() < 1e-12 * np.abs(lqr.gains[j]).max()
        weights[0, j * (n_lin + 1) : j * (n_lin + 1) + n_lin] = -w
        weights[0, j * (n_lin + 1) + n_lin] = -lqr.feedforward[j]
    with th.no_grad():
        model.policy.action_net.weight.copy_(th.tensor(weights, dtype=th.float32))
        model.policy.action_net.bias.zero_()

    class Agent:
        name = "phase-linear"

        def reset(self, env):
            pass

        def act(self, obs, info):
            return model.predict(obs, deterministic=True)[0]

    optimum = run_episode(env, PeriodicLQRPolicy(), {}, 0)
    got = run_episode(env, Agent(), {}, 0)
    assert got.ret == pytest.approx(optimum.ret, rel=1e-8)
    assert got.y1_rms == pytest.approx(optimum.y1_rms, rel=1e-6)
    with pytest.raises(ValueError, match="fewer than"):
        PhaseLinearExtractor(env.observation_space, n_linear=40, n_phases=32)


def test_frame_stacking_in_training_and_in_the_agent_policy_agree():
    from agents.train import AgentPolicy, make_env
    from gear_env.support.seeding import stream_seeds

    class Recorder:
        def __init__(self):
            self.seen = []

        def predict(self, x, deterministic):
            self.seen.append(np.array(x[0]))
            return np.array([[0.1]], dtype=np.float32), None

    venv = make_env("SpurGearSensors-v0", 1, 5, None, frame_stack=3)
    env = gym.make("SpurGearSensors-v0")
    recorder = Recorder()
    policy = AgentPolicy(recorder, None, env_id="SpurGearSensors-v0", frame_stack=3)
    obs_v = venv.reset()
    obs, info = env.reset(seed=stream_seeds(5, "train", 1)[0])  # the batch's environment 0
    policy.reset(env)
    for _ in range(5):
        action = policy.act(obs, info)
        np.testing.assert_array_equal(recorder.seen[-1], obs_v[0])
        obs, *_, info = env.step(action)
        obs_v, *_ = venv.step(np.array([action]))
    assert obs_v.shape[1] == 3 * env.observation_space.shape[0]
    np.testing.assert_array_equal(recorder.seen[0][: 2 * obs.shape[0]], 0.0)  # zeros first


def test_a_batch_of_episodes_sees_what_each_episode_sees_alone():
    """AgentPolicy.act_batch: row k of the batch gets the stacked frames act() builds for
    episode k alone, and the batch's actions are row k's."""
    from agents.train import AgentPolicy

    class Recorder:
        def __init__(self):
            self.seen = []

        def predict(self, x, deterministic):
            self.seen.append(np.array(x))
            return np.asarray(x[:, :1] * 0.5), None

    envs = [gym.make("SpurGearSensors-v0") for _ in range(3)]
    first = [env.reset(seed=k) for k, env in enumerate(envs)]
    alone = []
    for k, env in enumerate(envs):
        recorder = Recorder()
        policy = AgentPolicy(recorder, None, env_id="SpurGearSensors-v0", frame_stack=3)
        obs, info = env.reset(seed=k)
        policy.reset(env)
        for _ in range(4):
            action = policy.act(obs, info)
            obs, *_, info = env.step(action)
        alone.append(np.concatenate(recorder.seen))
    recorder = Recorder()
    policy = AgentPolicy(recorder, None, env_id="SpurGearSensors-v0", frame_stack=3)
    obs = np.stack([o for o, _ in (env.reset(seed=k) for k, env in enumerate(envs))])
    np.testing.assert_array_equal(obs, np.stack([o for o, _ in first]))
    policy.reset_batch(3)
    for _ in range(4):
        actions = policy.act_batch(obs)
        assert actions.shape == (3, 1)
        obs = np.stack([env.step(a)[0] for env, a in zip(envs, actions, strict=True)])
    batched = np.stack(recorder.seen)  # (steps, episodes, n)
    for k in range(3):
        np.testing.assert_array_equal(batched[:, k], alone[k])
    with pytest.raises(ValueError, match=r"act_batch takes \(3, n\)"):
        policy.act_batch(obs[:2])


def test_a_frame_stacked_normalised_run_trains_resumes_and_loads(tmp_path):
    config = tmp_path / "ppo.yml"
    config.write_text(
        "SpurGearSensors-v0:\n  n_envs: 2\n  policy: 'MlpPolicy'\n  frame_stack: 4\n"
        "  normalize: \"{'norm_obs': True, 'norm_reward': True}\"\n  n_steps: 256\n"
        "  batch_size: 256\n  n_epochs: 1\n"
    )
    out = tmp_path / "run"
    train("ppo", env_id="SpurGearSensors-v0", timesteps=512, seed=0, out=out, config=config)
    train("ppo", env_id="SpurGearSensors-v0", timesteps=1024, out=out, resume=True)
    assert json.loads((out / "train.json").read_text())[-1]["timesteps"] == 1024
    agent = load_agent(out, "best")
    assert agent.frame_stack == 4 and agent.env_id == "SpurGearSensors-v0"
    env = gym.make("SpurGearSensors-v0", max_episode_steps=8)
    obs, info = env.reset(seed=0)
    agent.reset(env)
    assert agent.act(obs, info).shape == (1,)
    with pytest.raises(ValueError, match="SpurGearSensors-v0 is a torque task"):
        train("ppo", "contact_ratio", env_id="SpurGearSensors-v0", out=tmp_path / "x")


def test_td3_trains_with_its_exploration_noise_resumes_and_loads(tmp_path):
    """TD3 with rl-zoo3's noise_type/noise_std: the model explores with that Gaussian
    noise, a resumed run gets the same noise back (rebuilt from config.yml, nothing
    unpickled), and the agent loads and acts."""
    from stable_baselines3.common.noise import NormalActionNoise

    from agents.run_files import load_model
    from agents.train import ALGOS
    from gear_env.support.validation import InputError

    out = tmp_path / "td3"
    config = tmp_path / "td3.yml"
    config.write_text(
        "SpurGearBacklash-v0:\n  policy: 'MlpPolicy'\n  learning_starts: 64\n"
        "  noise_type: 'normal'\n  noise_std: 0.2\n"
    )
    train("td3", env_id="SpurGearBacklash-v0", timesteps=256, seed=0, out=out, config=config)
    train("td3", env_id="SpurGearBacklash-v0", timesteps=384, out=out, resume=True)
    assert json.loads((out / "train.json").read_text())[-1]["timesteps"] == 384
    hp = load_hyperparams("td3", "SpurGearBacklash-v0", config)
    env = gym.make("SpurGearBacklash-v0", max_episode_steps=8)
    spaces = (env.observation_space, env.action_space)
    model = load_model(ALGOS["td3"], out / "model.zip", hyperparams=hp, spaces=spaces)
    assert isinstance(model.action_noise, NormalActionNoise)
    assert "sigma=[0.2]" in repr(model.action_noise)
    agent = load_agent(out)
    obs, info = env.reset(seed=0)
    agent.reset(env)
    assert agent.act(obs, info).shape == (1,)
    bad = {
        "noise_type: 'normal'": "noise_type and noise_std go together",
        "noise_type: 'pink'\n  noise_std: 0.1": "noise_type must be one of",
        "noise_type: 'normal'\n  noise_std: -1": "noise_std must be a positive number",
    }
    for text, message in bad.items():
        config.write_text(f"SpurGearBacklash-v0:\n  {text}\n")
        with pytest.raises(InputError, match=message):
            load_hyperparams("td3", "SpurGearBacklash-v0", config)
    config.write_text("SpurGearBacklash-v0:\n  noise_type: 'normal'\n  noise_std: 0.1\n")
    with pytest.raises(InputError, match="unknown setting"):  # PPO takes no action noise
        load_hyperparams("ppo", "SpurGearBacklash-v0", config)
    assert load_hyperparams("td3", "SpurGearBenchmark-v0")["noise_std"] == 0.1


def test_searches_are_judged_on_validation_where_the_task_has_it():
    from agents.tune import VALIDATION_METRIC, _metric

    settings = {"action_mode": "torque", "env_id": "SpurGearBenchmark-v0"}
    assert _metric("search", settings) == VALIDATION_METRIC
    assert _metric("seeds", settings) == ("score", "max")
    assert _metric("search", {**settings, "env_id": "SpurGear-v0"}) == ("score", "max")


def test_validation_is_refused_where_the_task_has_no_validation_set(tmp_path):
    from gear_env.support.validation import InputError

    with pytest.raises(InputError, match="SpurGear-v0 has no validation set"):
        train("ppo", env_id="SpurGear-v0", timesteps=64, out=tmp_path / "r", validation=True)
    from gear_env.cli import main

    argv = ["train", "--env", "SpurGear-v0", "--validation", "--out", str(tmp_path / "r")]
    assert main(argv) == 2  # the CLI's refusal
    assert not (tmp_path / "r").exists()


@pytest.mark.slow  # 64 full-length validation episodes an evaluation: about a minute
def test_a_run_scored_on_validation_reports_it_and_selects_on_train(tmp_path):
    """train(validation=True), what a search's trials run: each evaluation is scored on
    the task's validation set too, while best/ is still chosen on its train set."""
    out = tmp_path / "run"
    train(
        "ppo",
        env_id="SpurGearBenchmark-v0",
        timesteps=512,
        n_envs=2,
        seed=0,
        out=out,
        eval_freq=512,
        validation=True,
    )
    rows = [json.loads(x) for x in (out / "eval" / "protocol.jsonl").read_text().splitlines()]
    assert rows and all(np.isfinite(r["validation_score"]) for r in rows)
    chosen = json.loads((out / "best" / "selection.json").read_text())
    assert chosen["set"] == "benchmark-train"


def test_a_recurrent_agent_carries_its_state_through_the_episode_and_the_batch():
    """AgentPolicy with sb3-contrib's RecurrentPPO: the first step of an episode starts
    the LSTM from zeros (RecurrentPPO's episode_start), later steps carry the state, so
    the same observation after another history gives another action; reset starts over;
    row k of a batch acts as episode k alone."""
    from sb3_contrib import RecurrentPPO

    from agents.train import AgentPolicy

    env = gym.make("SpurGearSensors-v0")
    kwargs = dict(lstm_hidden_size=16, net_arch=dict(pi=[8], vf=[8]))
    model = RecurrentPPO("MlpLstmPolicy", env, n_steps=16, batch_size=16, seed=0,
                         policy_kwargs=kwargs, device="cpu")  # fmt: skip
    policy = AgentPolicy(model, None, env_id="SpurGearSensors-v0")
    assert policy.recurrent
    obs, info = env.reset(seed=3)
    policy.reset(env)
    first = policy.act(obs, info)
    expected, _ = model.predict(obs[None], state=None, episode_start=np.ones(1, bool),
                                deterministic=True)  # fmt: skip
    np.testing.assert_array_equal(first, expected[0])
    again = policy.act(obs, info)  # the same observation, one step of history later
    assert not np.array_equal(first, again)
    policy.reset(env)
    np.testing.assert_array_equal(policy.act(obs, info), first)
    # A batch of three episodes: each row as its episode alone.
    envs = [gym.make("SpurGearSensors-v0") for _ in range(3)]
    alone = []
    for k, e in enumerate(envs):
        o, i = e.reset(seed=k)
        policy.reset(e)
        acts = []
        for _ in range(4):
            acts.append(policy.act(o, i))
            o, *_, i = e.step(acts[-1])
        alone.append(np.stack(acts))
    obs = np.stack([e.reset(seed=k)[0] for k, e in enumerate(envs)])
    policy.reset_batch(3)
    batched = []
    for _ in range(4):
        actions = policy.act_batch(obs)
        batched.append(actions)
        obs = np.stack([e.step(a)[0] for e, a in zip(envs, actions, strict=True)])
    batched = np.stack(batched)  # (steps, episodes, m)
    for k in range(3):
        np.testing.assert_allclose(batched[:, k], alone[k], rtol=0, atol=1e-6)


@pytest.mark.slow
def test_a_recurrent_run_trains_and_loads(tmp_path):
    """spurgear train --algo ppo_lstm: a short normalised run on the sensor task selects
    its checkpoint on the train set and loads as a recurrent agent."""
    config = tmp_path / "ppo_lstm.yml"
    config.write_text(
        "SpurGearSensors-v0:\n  n_envs: 2\n  policy: 'MlpLstmPolicy'\n"
        "  normalize: \"{'norm_obs': True, 'norm_reward': True}\"\n  n_steps: 128\n"
        "  batch_size: 128\n  n_epochs: 1\n"
        '  policy_kwargs: "dict(lstm_hidden_size=16, net_arch=dict(pi=[8], vf=[8]))"\n'
    )
    out = tmp_path / "run"
    train("ppo_lstm", env_id="SpurGearSensors-v0", timesteps=256, seed=0, out=out,
          config=config)  # fmt: skip
    assert (out / "best" / "selection.json").exists()
    agent = load_agent(out, "best")
    assert agent.recurrent and agent.env_id == "SpurGearSensors-v0"
    env = gym.make("SpurGearSensors-v0", max_episode_steps=8)
    obs, info = env.reset(seed=0)
    agent.reset(env)
    assert agent.act(obs, info).shape == (1,)

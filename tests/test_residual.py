"""Residual policies on a classical controller (agents/residual.py), in training and in
scoring."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.config import env_wrapper
from agents.residual import Residual, ResidualController
from baselines.controllers import NominalPeriodicLQRPolicy, PeriodicLQRPolicy, ZeroPolicy
from baselines.output_feedback import PeriodicLQGPolicy
from gear_env.support.validation import InputError

ID = "SpurGearSensors-v0"
FULL = "SpurGearBenchmark-v0"
STEPS = 300


def _closed_loop(env_id, policy, seed, steps=STEPS):
    env = gym.make(env_id)
    obs, info = env.reset(seed=seed)
    policy.reset(env)
    out = []
    for _ in range(steps):
        u = policy.act(obs, info)
        obs, reward, *_, info = env.step(u)
        out.append((u, reward, obs.copy()))
    return out


@pytest.mark.parametrize(
    ("env_id", "base", "policy"),
    [(ID, "lqg", PeriodicLQGPolicy), (FULL, "nominal-lqr", NominalPeriodicLQRPolicy)],
)
def test_a_zero_residual_is_the_base_closed_loop_step_for_step(env_id, base, policy):
    """With a = 0 every command, observation and reward is the base controller's own
    closed loop on the same seed, bit for bit (the base's action within the bound, as
    the task would clip it)."""
    expected = _closed_loop(env_id, policy(), seed=7)
    wrapped = Residual(gym.make(env_id), base=base)
    aug, info = wrapped.reset(seed=7)
    assert aug.shape == wrapped.observation_space.shape
    for u, reward, inner in expected:
        aug, r, *_, info = wrapped.step(np.zeros(1, dtype=np.float32))
        assert info["base_action"] == min(max(float(u[0]), -1.0), 1.0)
        assert info["commanded_action"] == info["base_action"]
        assert r == reward
        np.testing.assert_array_equal(aug[: inner.size], inner)
        assert aug[inner.size] == np.float32(wrapped.controller.base_action)


def test_the_filter_predicts_with_the_action_applied():
    """A constant correction: the LQG's pending action is the applied total, which the
    task bounds; the agent's own action is bounded to [-1, 1] and counted."""
    env = Residual(gym.make(ID), authority=0.5)
    env.reset(seed=3)
    lqg = env.controller.policy
    for _ in range(50):
        _, _, _, _, info = env.step(np.array([0.4], dtype=np.float32))
        total = float(np.float32(info["base_action"] + 0.5 * float(np.float32(0.4))))
        assert info["commanded_action"] == total
        assert lqg.history[-2] == min(max(total, -1.0), 1.0)
    _, _, _, _, info = env.step(np.array([3.0], dtype=np.float32))
    assert info["residual_clipped"] == 1
    assert info["commanded_action"] == pytest.approx(info["base_action"] + 0.5)


def test_the_nominal_lqr_is_the_periodic_lqr_where_nothing_is_hidden():
    """On the nominal gearbox (no hidden scale drawn away from 1, no fault) the nominal
    design is the periodic LQR's; with hidden scales (30 % stiffer mesh, 30 % less
    damping) it differs, keeps the teeth in contact and most of the LQR's gain over the
    open loop (measured 0.87 of it on 400 steps; without its measured set point it
    separates the teeth within 5 steps), and scores no better than the LQR that knows
    the scales."""
    env = gym.make("SpurGear-v0")
    env.reset(seed=0)
    a, b = NominalPeriodicLQRPolicy(), PeriodicLQRPolicy()
    a.reset(env)
    b.reset(env)
    np.testing.assert_allclose(a.gains, b.gains, rtol=1e-12, atol=0)
    np.testing.assert_allclose(a.feedforward, b.feedforward, rtol=1e-12, atol=1e-300)
    hidden = {"mesh_stiffness_scale": 1.3, "damping_scale": 0.7}
    env = gym.make(FULL)
    env.reset(seed=0, options=hidden)
    a.reset(env)
    b.reset(env)
    assert np.abs(a.gains - b.gains).max() > 1e-3 * np.abs(b.gains).max()
    ret = {}
    for name, policy in (("nominal", a), ("oracle", b), ("open", ZeroPolicy())):
        obs, info = env.reset(seed=0, options=hidden)
        policy.reset(env)
        total = 0.0
        for _ in range(400):
            obs, reward, terminated, _, info = env.step(policy.act(obs, info))
            assert not terminated, name
            total += reward
        ret[name] = total
    assert ret["oracle"] >= ret["nominal"]
    gain = (ret["nominal"] - ret["open"]) / (ret["oracle"] - ret["open"])
    assert gain > 0.8


def test_env_wrapper_is_read_as_data():
    """rl-zoo3's forms of env_wrapper; only the package's wrapper, with its own checks."""
    name = "agents.residual.Residual"
    assert env_wrapper(name, "f") == (name, {})
    assert env_wrapper([{name: {"base": "nominal-lqr"}}], "f") == (name, {"base": "nominal-lqr"})
    assert env_wrapper({name: None}, "f") == (name, {})
    assert env_wrapper([], "f") is None
    with pytest.raises(InputError, match=r"unknown wrapper 'os\.system'"):
        env_wrapper("os.system", "f")
    with pytest.raises(InputError, match="one wrapper at most"):
        env_wrapper([name, name], "f")
    with pytest.raises(InputError, match="must name a wrapper"):
        env_wrapper(3, "f")
    with pytest.raises(InputError, match="base must be one of"):
        env_wrapper({name: {"base": "pid"}}, "f")
    with pytest.raises(InputError, match="unexpected keyword"):
        env_wrapper({name: {"gain": 2}}, "f")
    with pytest.raises(InputError, match="authority"):
        env_wrapper({name: {"authority": 0}}, "f")


# The estimate's entries have no bound (their scale is of order one), and a wrapper is
# what is checked: the checker's advice on both is expected. 24 s (each construction
# designs an LQG): make test-all.
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:.*Box observation space m:UserWarning")
@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version:UserWarning")
def test_the_wrapped_tasks_pass_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    check_env(Residual(gym.make(ID)), skip_render_check=True)
    check_env(Residual(gym.make(FULL), base="nominal-lqr"), skip_render_check=True)


def test_residual_refusals():
    with pytest.raises(InputError, match="observation='sensors'"):
        Residual(gym.make(FULL))
    with pytest.raises(InputError, match="observation='state'"):
        Residual(gym.make(ID), base="nominal-lqr")
    with pytest.raises(InputError, match="torque task"):
        ResidualController(base="nominal-lqr").check(gym.make("SpurGearContactRatio-v0"))
    with pytest.raises(InputError, match="authority"):
        ResidualController(authority=0.0)
    with pytest.raises(InputError, match="lqg settings"):
        ResidualController(base="nominal-lqr", lqg={})
    env = Residual(gym.make(ID))
    env.reset(seed=0)
    with pytest.raises(InputError, match="finite"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(InputError, match="applied action"):
        env.controller.policy.record_applied(1.5)


def test_a_residual_run_trains_loads_and_scores_on_the_raw_task(tmp_path):
    """rl-zoo3's env_wrapper in a hyperparameter file: the run trains on the wrapped task,
    its config.yml keeps the wrapper, and the loaded agent acting on the raw task commands
    what the same model commands through the wrapper, step for step."""
    from agents.train import ResidualAgentPolicy, load_agent, train

    config = tmp_path / "ppo.yml"
    config.write_text(
        f"{FULL}:\n  n_envs: 2\n  policy: 'MlpPolicy'\n"
        "  normalize: \"{'norm_obs': True, 'norm_reward': True}\"\n"
        "  env_wrapper:\n    - agents.residual.Residual:\n        base: nominal-lqr\n"
        "        authority: 0.25\n  n_steps: 64\n  batch_size: 128\n  n_epochs: 1\n"
    )
    out = tmp_path / "run"
    train("ppo", env_id=FULL, timesteps=128, seed=0, out=out, config=config, eval_freq=10**6)
    agent = load_agent(out)
    assert isinstance(agent, ResidualAgentPolicy)
    assert agent.controller.authority == 0.25
    raw = gym.make(FULL, max_episode_steps=64)
    wrapped = Residual(gym.make(FULL, max_episode_steps=64), base="nominal-lqr", authority=0.25)
    obs, info = raw.reset(seed=5)
    agent.reset(raw)
    aug, _ = wrapped.reset(seed=5)
    for _ in range(64):
        u = agent.act(obs, info)
        x = agent.vecnormalize.normalize_obs(aug[None])
        a, _ = agent.model.predict(x, deterministic=True)
        aug, _, _, _, winfo = wrapped.step(a[0])
        assert float(u[0]) == winfo["commanded_action"]
        obs, _, _, _, info = raw.step(u)
        np.testing.assert_array_equal(obs, aug[: obs.size])


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_an_off_policy_residual_starts_at_its_base(tmp_path, algo):
    """TD3's and SAC's actors are zeroed at the output (agents.residual.start_at_base):
    before any gradient step the deterministic correction is exactly 0, so the agent on
    the raw task commands its base's actions, step for step; SAC explores with the
    standard deviation exp(START_LOG_STD) before the squashing."""
    import torch

    from agents.residual import START_LOG_STD
    from agents.train import load_agent, train

    config = tmp_path / f"{algo}.yml"
    config.write_text(
        f"{FULL}:\n  n_envs: 2\n  policy: 'MlpPolicy'\n"
        "  normalize: \"{'norm_obs': True, 'norm_reward': True}\"\n"
        "  env_wrapper:\n    - agents.residual.Residual:\n        base: nominal-lqr\n"
        '  learning_starts: 100000\n  policy_kwargs: "dict(net_arch=[16, 16])"\n'
    )
    out = tmp_path / "run"
    train(algo, env_id=FULL, timesteps=64, seed=0, out=out, config=config, eval_freq=10**6)
    agent = load_agent(out)
    base = NominalPeriodicLQRPolicy()
    env = gym.make(FULL, max_episode_steps=48)
    obs, info = env.reset(seed=2)
    agent.reset(env)
    base.reset(env)
    for _ in range(48):
        u = agent.act(obs, info)
        assert float(u[0]) == float(base.act(obs, info)[0])
        obs, _, _, _, info = env.step(u)
    actor = agent.model.actor
    x = torch.zeros((3, *agent.model.observation_space.shape))
    if algo == "sac":
        _, log_std, _ = actor.get_action_dist_params(x)
        np.testing.assert_array_equal(log_std.detach().numpy(), START_LOG_STD)
    else:  # the target actor starts where the actor does
        np.testing.assert_array_equal(agent.model.actor_target(x).detach().numpy(), 0.0)


class _RowWise:
    """A deterministic stand-in for a trained model: a fixed map of each row (float64,
    row by row, so that a batch gives what one episode at a time gives bit for bit)."""

    name = "row-wise"
    model = None
    vecnormalize = None
    env_kwargs: dict = {}
    env_id = ID

    def __init__(self, n_in):
        self.w = np.random.default_rng(3).normal(scale=0.5, size=n_in)

    def reset(self, env):
        pass

    def act(self, x, info):
        return np.array([np.tanh(np.asarray(x, dtype=np.float64) @ self.w)], dtype=np.float32)

    def reset_batch(self, n, envs=None):
        pass

    def act_batch(self, x, infos=None):
        return np.stack([self.act(row, None) for row in x])


def test_a_residual_policy_scores_a_batch_as_it_scores_one_episode_at_a_time():
    """ResidualAgentPolicy.act_batch: one base controller per episode, designed at its
    environment's reset and fed its own infos; with a row-wise correction the batch's
    results equal the one-at-a-time ones exactly (noisy sensors: every seed its own
    episode; the command saturates on some steps, which the LQG's filter records, and
    some episodes end early while the others go on)."""
    from agents.train import ResidualAgentPolicy
    from baselines.scores import run_episodes

    wrapper = ("agents.residual.Residual", {"base": "lqg", "authority": 1.0})
    probe = ResidualController(base="lqg")
    env = gym.make(ID)
    env.reset(seed=0)
    probe.reset(env)
    n_in = env.observation_space.shape[0] + probe.n_extra
    batched = ResidualAgentPolicy(_RowWise(n_in), wrapper)

    class OneAtATime:
        name = "one"

        def __init__(self):
            self.inner = ResidualAgentPolicy(_RowWise(n_in), wrapper)

        def reset(self, env):
            self.inner.reset(env)

        def act(self, obs, info):
            return self.inner.act(obs, info)

    def make():
        return gym.make(ID, max_episode_steps=200)

    episodes = [({}, seed) for seed in range(4)]
    together = run_episodes(make, batched, episodes)
    alone = run_episodes(make, OneAtATime(), episodes)
    assert together == alone
    assert len({r.ret for r in alone}) == 4 and len(batched._batch) == 4  # (the batch path)
    assert all(r.saturated > 0 for r in alone)
    assert {r.terminated for r in alone} == {True, False}  # (ended ones keep a batch slot)
    with pytest.raises(InputError, match="needs its 2 environments"):
        batched.reset_batch(2)
    batched.reset_batch(1, [make()])
    with pytest.raises(InputError, match="as many infos"):
        batched.act_batch(np.zeros((1, n_in - probe.n_extra), dtype=np.float32))


@pytest.mark.parametrize("algo", ["td3", "sac"])
def test_quiet_start_starts_a_plain_off_policy_agent_at_the_open_loop(tmp_path, algo):
    """``quiet_start: true`` zeroes a plain TD3 or SAC actor's output as a residual's:
    before any gradient step the deterministic torque is 0 at every observation (SAC's
    standard deviation exp(START_LOG_STD)); without it, PyTorch's initialisation is not
    0. The key is the package's own: refused for PPO, and when it is not a bool."""
    import torch

    from agents.residual import START_LOG_STD
    from agents.train import load_agent, load_hyperparams, train

    def actions(quiet):
        config = tmp_path / f"{algo}_{quiet}.yml"
        config.write_text(
            f"{FULL}:\n  n_envs: 2\n  policy: 'MlpPolicy'\n  learning_starts: 100000\n"
            f'  quiet_start: {str(quiet).lower()}\n  policy_kwargs: "dict(net_arch=[16, 16])"\n'
        )
        out = tmp_path / f"run_{quiet}"
        train(algo, env_id=FULL, timesteps=64, seed=0, out=out, config=config, eval_freq=10**6)
        agent = load_agent(out)
        x = torch.randn((5, *agent.model.observation_space.shape))
        if algo == "sac" and quiet:
            _, log_std, _ = agent.model.actor.get_action_dist_params(x)
            np.testing.assert_array_equal(log_std.detach().numpy(), START_LOG_STD)
        return agent.model.actor(x, deterministic=True) if algo == "sac" else agent.model.actor(x)

    np.testing.assert_array_equal(actions(True).detach().numpy(), 0.0)
    assert np.abs(actions(False).detach().numpy()).max() > 1e-3
    bad = tmp_path / "bad.yml"
    bad.write_text(f"{FULL}:\n  quiet_start: 1\n")
    with pytest.raises(InputError, match="quiet_start must be true or false, got 1"):
        load_hyperparams(algo, FULL, bad)
    bad.write_text(f"{FULL}:\n  quiet_start: true\n")
    with pytest.raises(InputError, match="quiet_start: unknown setting"):
        load_hyperparams("ppo", FULL, bad)


def test_a_quiet_sac_start_may_set_its_log_standard_deviation(tmp_path):
    """``start_log_std`` sets SAC's initial log standard deviation at a quiet start; it
    is SAC's alone, and means nothing without a quiet (or residual) start."""
    import torch

    from agents.train import load_agent, load_hyperparams, train

    config = tmp_path / "sac.yml"
    config.write_text(
        f"{FULL}:\n  n_envs: 2\n  learning_starts: 100000\n  quiet_start: true\n"
        "  start_log_std: -4\n"
    )
    out = tmp_path / "run"
    train("sac", env_id=FULL, timesteps=64, seed=0, out=out, config=config, eval_freq=10**6)
    model = load_agent(out).model
    _, log_std, _ = model.actor.get_action_dist_params(
        torch.randn((3, *model.observation_space.shape))
    )
    np.testing.assert_array_equal(log_std.detach().numpy(), -4.0)
    for text, message in (
        ("  start_log_std: -4\n", "needs quiet_start: true"),
        ("  quiet_start: true\n  start_log_std: 3\n", "<= 2"),
        ("  quiet_start: true\n  start_log_std: '-4'\n", "must be a finite number"),
    ):
        config.write_text(f"{FULL}:\n{text}")
        with pytest.raises(InputError, match=message):
            load_hyperparams("sac", FULL, config)
    config.write_text(f"{FULL}:\n  quiet_start: true\n  start_log_std: -4\n")
    with pytest.raises(InputError, match="start_log_std: unknown setting"):
        load_hyperparams("td3", FULL, config)

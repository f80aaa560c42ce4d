"""The asymmetric actor-critic: a privileged observation that only the critic reads."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")  # the [agents] extra

import torch as th
from stable_baselines3 import PPO, SAC

from agents.config import env_wrapper, resolve_entry
from agents.policies import ActorView, AsymmetricActorCriticPolicy, policy_argument
from agents.privileged import Privileged, PrivilegedAgentPolicy
from gear_env.support.validation import InputError

SENSORS = "SpurGearSensors-v0"
WRAPPER = "agents.privileged.Privileged"


def test_the_privileged_observation_is_the_full_state_tasks():
    """On the sensor task it is what SpurGearBenchmark-v0 (the same gearbox, actuator and
    contexts, observed in full) observes, step for step, then the hidden scales mapped
    from their ranges. The two compute the state's entries by different products (the
    scaled state from the 12 states, the fused one-step maps): float32 rounding apart."""
    sensors = gym.make(SENSORS).unwrapped
    full = gym.make("SpurGearBenchmark-v0").unwrapped
    options = dict(
        mesh_frequency=600.0,
        load_torque=33.0,
        mesh_stiffness_scale=1.05,
        damping_scale=0.9,
        bearing_stiffness_scale=1.0,
    )
    sensors.reset(seed=1, options=options)
    obs, _ = full.reset(seed=1, options=options)
    assert sensors.privileged_contexts == (
        "mesh_stiffness_scale",
        "damping_scale",
        "bearing_stiffness_scale",
    )
    n = full.phase_slice.start  # the 11 state entries and the actuator's 2
    assert sensors.privileged_size == n + 3
    rng = np.random.default_rng(0)
    for _ in range(200):
        p = sensors.privileged_observation()
        assert p.dtype == np.float32 and p.shape == (sensors.privileged_size,)
        np.testing.assert_allclose(p[:n], obs[:n], rtol=0, atol=1e-6 * np.abs(obs[:n]).max())
        np.testing.assert_allclose(p[n:], [0.5, -0.5, 0.0], atol=1e-6)
        a = rng.uniform(-0.3, 0.3, 1).astype(np.float32)
        sensors.step(a)
        obs, *_ = full.step(a)
    # the hidden entries are the episode's
    sensors.reset(seed=2, options=dict(options, mesh_stiffness_scale=0.9))
    np.testing.assert_allclose(sensors.privileged_observation()[n:], [-1.0, -0.5, 0.0], atol=1e-6)
    fault = gym.make("SpurGearFault-v0").unwrapped
    fault.reset(seed=0)
    assert "fault_size" in fault.privileged_contexts
    assert fault.privileged_observation().shape == (fault.privileged_size,)
    wrapped = Privileged(gym.make(SENSORS))
    seen, _ = wrapped.reset(seed=1, options=options)
    assert wrapped.observation_space.shape == (10 + n + 3,)
    np.testing.assert_array_equal(seen[10:], wrapped.unwrapped.privileged_observation())
    with pytest.raises(InputError, match="torque task"):
        Privileged(gym.make("SpurGearContactRatio-v0"))


def _policy(**kwargs):
    space = gym.spaces.Box(-np.inf, np.inf, (3 * 7,), np.float32)
    action = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    return AsymmetricActorCriticPolicy(space, action, lambda _: 3e-4, **kwargs)


def test_the_actor_does_not_read_the_privileged_entries():
    """Three stacked frames of 4 task entries and 3 privileged ones: changing the
    privileged entries (to inf and nan too) leaves the actor's action distribution bit
    for bit, and moves the critic's value."""
    policy = _policy(actor_entries=4, frame_entries=7, net_arch=dict(pi=[16], vf=[16]))
    assert isinstance(policy.pi_features_extractor, ActorView)
    assert policy.vf_features_extractor is not policy.pi_features_extractor
    x = th.randn(6, 21)
    y = x.clone()
    privileged = y.view(6, 3, 7)[:, :, 4:]
    privileged.copy_(th.randn(6, 3, 3))
    with th.no_grad():
        mean_x = policy.get_distribution(x).distribution.mean
        assert th.equal(mean_x, policy.get_distribution(y).distribution.mean)
        assert not th.allclose(policy.predict_values(x), policy.predict_values(y))
        privileged[0, 0, 0], privileged[1, 2, 2] = float("inf"), float("nan")
        assert th.equal(mean_x, policy.get_distribution(y).distribution.mean)
        # and a task entry does move it
        y[:, 0] += 1.0
        assert not th.equal(mean_x, policy.get_distribution(y).distribution.mean)
    # The mask is not a saved tensor: the state dict is an MlpPolicy's.
    assert not any("mask" in k for k in policy.state_dict())


def test_asymmetric_refusals():
    with pytest.raises(InputError, match="leaves the critic nothing"):
        _policy(actor_entries=7, frame_entries=7)
    with pytest.raises(InputError, match="not whole frames"):
        _policy(actor_entries=4, frame_entries=8)
    with pytest.raises(InputError, match="cannot share"):
        _policy(actor_entries=4, frame_entries=7, share_features_extractor=True)
    assert policy_argument(PPO, "MlpPolicy") == "MlpPolicy"
    assert policy_argument(PPO, "AsymmetricMlpPolicy") is AsymmetricActorCriticPolicy
    with pytest.raises(InputError, match="serves PPO only"):
        policy_argument(SAC, "AsymmetricMlpPolicy")
    with pytest.raises(InputError, match="is not one of PPO's"):
        policy_argument(PPO, "CustomPolicy")
    # The wrapper and the policy go together; the wrapper takes no arguments.
    from agents.config import PRIVILEGED_WRAPPER
    from agents.wrappers import WRAPPERS

    assert WRAPPERS[PRIVILEGED_WRAPPER] is Privileged and PRIVILEGED_WRAPPER == WRAPPER
    import agents.residual

    with pytest.warns(DeprecationWarning, match="agents.wrappers.WRAPPERS"):
        old = agents.residual.WRAPPERS  # the old name, for one release
    assert old == {k: v for k, v in WRAPPERS.items() if v is not Privileged}
    assert env_wrapper(WRAPPER, "f") == (WRAPPER, {})
    with pytest.raises(InputError, match="takes no arguments"):
        env_wrapper({WRAPPER: {"base": "lqg"}}, "f")
    params = {"policy_kwargs"}
    with pytest.raises(InputError, match="go together"):
        resolve_entry({"env_wrapper": WRAPPER, "policy": "MlpPolicy"}, "f", params)
    with pytest.raises(InputError, match="go together"):
        resolve_entry({"policy": "AsymmetricMlpPolicy"}, "f", params)


def _config(tmp_path, actor_entries=10, frame_entries=26):
    config = tmp_path / "ppo.yml"
    config.write_text(
        f"{SENSORS}:\n  n_envs: 2\n  policy: 'AsymmetricMlpPolicy'\n"
        "  normalize: \"{'norm_obs': True, 'norm_reward': True}\"\n  frame_stack: 2\n"
        f"  env_wrapper: {WRAPPER}\n  n_steps: 64\n  batch_size: 128\n  n_epochs: 1\n"
        f'  policy_kwargs: "dict(actor_entries={actor_entries}, '
        f'frame_entries={frame_entries}, net_arch=[16])"\n'
    )
    return config


def test_an_asymmetric_run_trains_loads_and_scores_on_the_raw_task(tmp_path):
    """The run trains on the privileged task; the loaded agent on the raw task (its
    privileged entries zeros) commands what the model commands from the stacked frames
    with the true privileged entries, step for step, one episode or a batch; plain SB3
    loads the model."""
    from agents.train import load_agent, train

    with pytest.raises(InputError, match="must give actor_entries=10, frame_entries=26"):
        train("ppo", env_id=SENSORS, timesteps=128, out=tmp_path / "bad",
              config=_config(tmp_path, actor_entries=9), eval_freq=10**6)  # fmt: skip
    out = tmp_path / "run"
    config = _config(tmp_path)
    train("ppo", env_id=SENSORS, timesteps=128, seed=0, out=out, config=config, eval_freq=10**6)
    agent = load_agent(out)
    assert isinstance(agent, PrivilegedAgentPolicy) and agent.n_privileged == 16
    raw = gym.make(SENSORS, max_episode_steps=64)
    wrapped = Privileged(gym.make(SENSORS, max_episode_steps=64))
    obs, info = raw.reset(seed=5)
    agent.reset(raw)
    agent.reset_batch(2)
    seen, _ = wrapped.reset(seed=5)
    frames = np.zeros((1, 52), dtype=np.float32)
    moved = 0.0
    for _ in range(64):
        u = agent.act(obs, info)
        batch = agent.act_batch(np.stack([obs, obs]))
        frames = np.roll(frames, -26, axis=1)
        frames[:, 26:] = agent.vecnormalize.normalize_obs(seen[None])
        a, _ = agent.model.predict(frames, deterministic=True)
        np.testing.assert_array_equal(u, a[0])
        # a batch's matrix products sum in another order: float32 rounding of the
        # network's O(1) activations (eps 1.2e-7), not another action
        np.testing.assert_allclose(batch, np.stack([u, u]), rtol=0, atol=1e-6)
        moved = max(moved, float(np.abs(seen[10:]).max()))
        obs, _, _, _, info = raw.step(u)
        seen, *_ = wrapped.step(u)
        np.testing.assert_array_equal(obs, seen[:10])
    assert moved > 0.1  # the privileged entries the actor ignored were not zeros
    model = PPO.load(out / "model.zip", device="cpu")
    assert isinstance(model.policy, AsymmetricActorCriticPolicy)
    assert model.policy.actor_entries == 10 and model.policy.frame_entries == 26


def test_the_shipped_file_fits_its_task(tmp_path):
    """agents/hyperparams/ppo_asymmetric.yml's actor_entries and frame_entries are the
    sensor task's (spurgear train refuses them otherwise): one rollout trains."""
    from pathlib import Path

    from agents.train import load_agent, train

    config = Path(__file__).resolve().parents[1] / "agents" / "hyperparams" / "ppo_asymmetric.yml"
    out = tmp_path / "run"
    train("ppo", env_id=SENSORS, timesteps=1024, n_envs=2, out=out, config=config, eval_freq=10**6)
    agent = load_agent(out)
    assert agent.n_privileged == 16 and agent.model.policy.frame_entries == 56


def test_the_native_batch_gives_the_privileged_tasks():
    """spurgear train steps the privileged task as the native batch
    (``SpurGearVecEnv(..., privileged=True)``) in place of SB3's DummyVecEnv of wrapped
    tasks: the same observations, terminal ones included, and rewards. The batch's
    one-step product differs from the single task's by rounding: the sensor entries as
    tests/test_benchmark_env.py bounds them, the privileged ones to float32 rounding of
    their O(1-10) size."""
    from agents.train import resolve_task
    from agents.vec_env import SeededDummyVecEnv, SpurGearVecEnv

    n, steps = 3, 40
    kwargs = resolve_task(env_id=SENSORS).kwargs
    native = SpurGearVecEnv(n, max_episode_steps=steps, privileged=True, **kwargs)
    dummy = SeededDummyVecEnv([lambda: Privileged(gym.make(SENSORS, max_episode_steps=steps))] * n)
    assert native.observation_space == dummy.observation_space
    native.seed(7)
    dummy.seed(7)
    obs_n, obs_d = native.reset(), dummy.reset()
    np.testing.assert_allclose(obs_n, obs_d, rtol=1e-5, atol=1e-5)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(2 * steps + 5):
        actions = rng.uniform(-0.3, 0.3, (n, 1)).astype(np.float32)
        native.step_async(actions)
        dummy.step_async(actions)
        (obs_n, r_n, done_n, info_n), (obs_d, r_d, done_d, info_d) = (
            native.step_wait(),
            dummy.step_wait(),
        )
        np.testing.assert_array_equal(done_n, done_d)
        np.testing.assert_allclose(obs_n, obs_d, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(r_n, r_d, rtol=1e-6, atol=1e-9)
        for i in np.flatnonzero(done_n):
            ends += 1
            np.testing.assert_allclose(
                info_n[i]["terminal_observation"],
                info_d[i]["terminal_observation"],
                rtol=1e-5,
                atol=1e-5,
            )
    assert ends == 2 * n
    with pytest.raises(InputError, match="torque task"):
        SpurGearVecEnv(1, action_mode="contact_ratio", privileged=True)

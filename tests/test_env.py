"""SpurGear-v0: API checks, exactness, determinism, errors, rendering, vectorisation."""

import dataclasses
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gear_env
from gear_env import simulate
from gear_env.envs import DesignConfig, DesignTask, SpurGearTask, TorqueConfig, TorqueTask
from gear_env.envs.plant import OperatingPoint
from gear_env.envs.spur_gear import SpurGearEnv
from gear_env.support.validation import InputError

#: A pinion with a 2 mm root crack on the stiffness from the geometry.
CRACKED = dict(mesh="potential_energy", fault={"kind": "crack", "depth": 2e-3})


def _no_warnings(fn, *args):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fn(*args)
    messages = [str(w.message) for w in caught]
    assert messages == [], messages


@pytest.mark.parametrize("env_id", ["SpurGear-v0", "SpurGearContactRatio-v0"])
def test_gymnasium_and_sb3_checkers_pass_without_warnings(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    _no_warnings(check_env, gym.make(env_id).unwrapped)
    _no_warnings(sb3_check_env, gym.make(env_id))


def test_spaces_and_registration():
    env = gym.make("SpurGear-v0")
    assert env.spec.max_episode_steps == 2048
    assert env.action_space == gym.spaces.Box(-1, 1, (1,), np.float32)
    obs, info = env.reset(seed=1)
    assert obs.dtype == np.float32 and obs.shape == (13,)
    assert info["state"].shape == (12,)
    cr = gym.make("SpurGearContactRatio-v0")
    assert cr.action_space == gym.spaces.Discrete(9)
    assert cr.reset(seed=0)[0].shape == (2,)


@pytest.mark.physics
def test_zero_action_trajectory_equals_the_exact_simulation():
    env = gym.make("SpurGear-v0").unwrapped
    env.reset(seed=0)
    states = [env._state.copy()]
    for _ in range(3 * 32):
        _, _, terminated, _, info = env.step(np.zeros(1, np.float32))
        assert not terminated
        states.append(info["state"])
    p = env.plant.model.params
    sim = simulate(
        p,
        contact_ratio=1.6456,
        mesh_frequency=570.0,
        duration=3 / 570,
        samples_per_mesh=32,
        initial_state="periodic",
    )
    scale = np.abs(sim.states).max(axis=0) + 1e-30
    assert np.all(np.abs(np.array(states) - sim.states) <= 1e-9 * scale)


def test_open_loop_reward_is_minus_one_on_average_and_normalised():
    env = gym.make("SpurGear-v0")
    obs, _ = env.reset(seed=0)
    rewards, observations = [], []
    for _ in range(320):
        obs, r, *_ = env.step(np.zeros(1, np.float32))
        rewards.append(r)
        observations.append(obs)
    assert np.mean(rewards) == pytest.approx(-1.0, rel=1e-6)
    peaks = np.abs(np.array(observations)).max(axis=0)
    assert np.all(peaks[[0, 1, 2, 5, 6, 7, 8, 9]] == pytest.approx(1.0, rel=1e-3))


def test_reward_components_and_action_cost():
    env = gym.make("SpurGear-v0", action_weight=0.5).unwrapped
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.array([0.4], np.float32))
    assert r == pytest.approx(-info["vibration"] - 0.5 * 0.16, rel=1e-6)
    assert info["action_cost"] == pytest.approx(0.16, rel=1e-6)


def test_clipping_is_counted_and_bad_actions_raise():
    env = gym.make("SpurGear-v0").unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([3.0], np.float32))
    assert info["clipped"] and info["n_clipped"] == 1
    assert info["action_cost"] == 1.0
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], np.float32))
    with pytest.raises(ValueError, match=r"shape \(1,\)"):
        env.step(np.zeros(2, np.float32))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_torque": 0.0}, "max_torque must be positive"),
        ({"mesh_frequency": -1.0}, "mesh_frequency must be positive"),
        ({"load_damping": -1.0}, "load_damping must be finite and >= 0"),
        ({"control_periods_per_mesh": 1}, "control_periods_per_mesh must be an integer >= 2"),
        ({"vibration_weight": float("nan")}, "vibration_weight must be a finite number"),
        ({"mesh_frequency_range": (900.0, 100.0)}, "mesh_frequency_range must satisfy"),
        ({"contact_ratio_range": (0.5, 1.5)}, "contact_ratio_range must satisfy"),
        ({"render_mode": "ascii"}, "render_mode must be one of"),
        ({"params": "paper"}, "params must be a GearboxParams"),
        ({"contact_ratios": (1.7, 1.8)}, "contact_ratios applies to action_mode='contact_ratio'"),
    ],
)
def test_bad_constructor_arguments_name_the_argument(kwargs, message):
    with pytest.raises(InputError, match=message):
        TorqueTask(**kwargs)


def test_each_task_takes_its_own_arguments_and_the_old_call_still_works():
    with pytest.raises(InputError, match="contact_ratios must hold at least 2"):
        DesignTask(contact_ratios=(1.5,))
    with pytest.raises(InputError, match="max_torque applies to action_mode='torque'"):
        DesignTask(max_torque=10.0)
    # an unknown keyword is a TypeError too, as Python's own (TorchRL probes keywords so)
    with pytest.raises(TypeError, match=r"keyword argument 'action_mode' \(each task is its"):
        gym.make("SpurGear-v0", action_mode="contact_ratio")
    with pytest.raises(InputError, match="config must be a TorqueConfig"):
        TorqueTask(DesignConfig())
    # the config and the overrides give the same task; the config is frozen
    config = TorqueConfig(load_torque=20.0, observed_contexts=["load_torque"])
    assert config.observed_contexts == ("load_torque",)
    assert TorqueTask(config, max_torque=10.0).config == TorqueConfig(
        load_torque=20.0, observed_contexts=("load_torque",), max_torque=10.0
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.load_torque = 1.0  # type: ignore[misc]
    assert config.overrides() == {"load_torque": 20.0, "observed_contexts": ("load_torque",)}
    # the old factory: the same tasks, with a warning
    with pytest.warns(DeprecationWarning, match="TorqueTask"):
        old = SpurGearEnv(load_torque=20.0)
    assert isinstance(old, TorqueTask) and old.config == TorqueConfig(load_torque=20.0)
    with pytest.warns(DeprecationWarning, match="DesignTask"):
        assert isinstance(SpurGearEnv(action_mode="contact_ratio"), DesignTask)
    with pytest.raises(InputError, match="action_mode must be"):
        SpurGearEnv(action_mode="speed")
    with pytest.warns(DeprecationWarning, match="use TorqueTask"):
        assert gear_env.envs.TorqueControlEnv is TorqueTask
    assert isinstance(gym.make("SpurGearContactRatio-v0").unwrapped, SpurGearTask)


def test_bad_reset_options():
    env = TorqueTask()
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"speed": 1})
    with pytest.raises(ValueError, match="phase must be an integer"):
        env.reset(options={"phase": 32})


def test_determinism_under_a_seed_and_randomised_operating_points():
    kw = dict(
        mesh_frequency_range=(400.0, 900.0),
        load_torque_range=(20.0, 40.0),
        contact_ratio_range=(1.6, 1.9),
    )
    runs = []
    for _ in range(2):
        env = gym.make("SpurGear-v0", **kw)
        obs, _ = env.reset(seed=7)
        traj = [obs]
        env.action_space.seed(7)
        for _ in range(50):
            obs, *_ = env.step(env.action_space.sample())
            traj.append(obs)
        runs.append((np.array(traj), env.unwrapped.operating_point))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]
    point = runs[0][1]
    assert 400 <= point.mesh_frequency <= 900 and 1.6 <= point.contact_ratio <= 1.9
    env = gym.make("SpurGear-v0", **kw)
    env.reset(seed=7, options={"mesh_frequency": 650.0, "contact_ratio": 1.7})
    assert env.unwrapped.operating_point.mesh_frequency == 650.0


def test_speed_stays_bounded_under_a_sustained_full_torque():
    env = gym.make("SpurGear-v0").unwrapped
    env.reset(seed=0)
    speeds = []
    for _ in range(2048):
        _, _, terminated, _, info = env.step(np.ones(1, np.float32))
        assert not terminated
        speeds.append(info["state"][8])
    p = env.plant.model.params
    ratio = p.base_radius_pinion / p.base_radius_gear
    settled = env.max_torque / (p.load_damping * ratio**2)
    assert max(speeds) < 1.05 * settled
    assert speeds[-1] == pytest.approx(settled, rel=0.01)


def test_tooth_separation_terminates_with_the_penalty():
    env = gym.make("SpurGear-v0", max_torque=40.0).unwrapped
    env.reset(seed=0)
    for i in range(2048):
        _, r, terminated, _, info = env.step(np.array([1.0 if (i // 3) % 2 else -1.0], np.float32))
        if terminated:
            break
    assert terminated and info["tooth_separation"] and info["mesh_force"] < 0
    assert r < -env.separation_penalty + 1


def test_contact_ratio_mode_rewards_and_brute_force():
    env = gym.make("SpurGearContactRatio-v0").unwrapped
    env.reset(seed=3)
    point = env._point
    best = env.brute_force()
    _, r, terminated, truncated, info = env.step(best["best_action"])
    assert r == pytest.approx(best["best_reward"]) and not terminated and not truncated
    ref = env.design_vibration(OperatingPoint(point.mesh_frequency, point.load_torque, 1.6456))
    assert best["rewards"][0] == pytest.approx(-1.0)
    assert info["y1_rms_reference"] == pytest.approx(ref)
    assert env._point != point  # each step draws the next operating point
    with pytest.raises(ValueError, match="action must be in"):
        env.step(9)


def test_pickle_round_trip_continues_identically():
    env = gym.make("SpurGear-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([0.3], np.float32))
    env.render()
    clone = pickle.loads(pickle.dumps(env))
    a = env.step(np.array([-0.2], np.float32))[0]
    b = clone.step(np.array([-0.2], np.float32))[0]
    np.testing.assert_array_equal(a, b)


def _frames(seed, steps=40, action=0.2):
    env = gym.make("SpurGear-v0", render_mode="rgb_array")
    env.reset(seed=seed)
    first = env.render()
    for _ in range(steps):
        env.step(np.full(1, action, np.float32))
    return first, env.render(), env


def test_render_rgb_array():
    first, frame, env = _frames(0)
    for f in (first, frame):
        assert f.dtype == np.uint8 and f.shape == (480, 640, 3)
        assert f.std() > 5  # something is drawn, on the reset frame too
    assert not np.array_equal(first, frame)  # the moving part moved
    again = _frames(0)[1]
    np.testing.assert_array_equal(frame, again)  # deterministic
    env.close()
    plain = TorqueTask()
    plain.reset(seed=0)
    assert plain._history is None  # nothing recorded when not rendering


def test_design_mode_frame_shows_the_choice():
    env = gym.make("SpurGearContactRatio-v0", render_mode="rgb_array")
    env.reset(seed=0)
    before = env.render()
    env.step(3)
    after = env.render()
    assert after.shape == (480, 640, 3) and after.std() > 5
    assert not np.array_equal(before, after)
    # Red marks the chosen design.
    red = (after[..., 0] > 180) & (after[..., 1] < 80) & (after[..., 2] < 80)
    assert red.sum() > 500


def test_render_leaves_the_users_matplotlib_backend_alone():
    import subprocess
    import sys

    code = (
        "import matplotlib, gymnasium as gym, gear_env, numpy as np\n"
        "env = gym.make('SpurGear-v0', render_mode='rgb_array'); env.reset(seed=0)\n"
        "env.step(np.zeros(1, np.float32)); env.render()\n"
        "print(matplotlib.get_backend())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**__import__("os").environ, "MPLBACKEND": "svg"},
    )
    assert out.stdout.strip() == "svg"


@pytest.mark.parametrize("case", ["shared", "randomised", "separating", "cracked"])
def test_vector_env_equals_n_single_envs(case):
    kw = {
        "shared": {},
        "randomised": dict(mesh_frequency_range=(400.0, 900.0), load_torque_range=(20.0, 40.0)),
        "separating": dict(max_torque=40.0, load_torque_range=(20.0, 40.0)),
        "cracked": dict(load_torque_range=(20.0, 40.0), **CRACKED),
    }[case]
    n, steps = 4, 100
    venv = gym.make_vec(
        "SpurGear-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        max_episode_steps=40,
        **kw,
    )
    singles = [gym.make("SpurGear-v0", max_episode_steps=40, **kw) for _ in range(n)]
    obs_v, _ = venv.reset(seed=11)
    obs_s = [e.reset(seed=11 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_allclose(obs_v, np.array(obs_s), rtol=1e-5, atol=1e-6)
    rng = np.random.default_rng(0)
    done = [False] * n
    ended = 0
    for _ in range(steps):
        actions = rng.uniform(-0.1, 0.1, (n, 1)).astype(np.float32)
        if case == "separating":
            actions = np.sign(actions)
        obs_v, r_v, te_v, tr_v, _ = venv.step(actions)
        for i, e in enumerate(singles):
            if done[i]:  # NEXT_STEP autoreset: this step only resets
                o, r, te, tr = e.reset()[0], 0.0, False, False
            else:
                o, r, te, tr, _ = e.step(actions[i])
            done[i] = te or tr
            ended += te
            np.testing.assert_allclose(obs_v[i], o, rtol=1e-5, atol=1e-5)
            assert r_v[i] == pytest.approx(r, rel=1e-9, abs=1e-12)
            assert (te_v[i], tr_v[i]) == (te, tr)
    assert (ended > 0) == (case == "separating")
    venv.close()


def test_vector_env_bad_actions():
    venv = gym.make_vec("SpurGear-v0", num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 1\)"):
        venv.step(np.zeros((3,), np.float32))
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.full((3, 1), np.nan, np.float32))


def test_package_registers_once():
    import importlib

    importlib.reload(gear_env)
    assert "SpurGear-v0" in gym.registry


def test_one_hot_phase_encoding():
    env = gym.make("SpurGear-v0", phase_encoding="one_hot")
    obs, _ = env.reset(seed=0, options={"phase": 5})
    assert obs.shape == (11 + 32,) and env.observation_space.shape == (43,)
    np.testing.assert_array_equal(obs[11:], np.eye(32)[5])
    obs, *_ = env.step(np.zeros(1, np.float32))
    np.testing.assert_array_equal(obs[11:], np.eye(32)[6])
    plain = gym.make("SpurGear-v0")
    ref, _ = plain.reset(seed=0, options={"phase": 5})
    ref, *_ = plain.step(np.zeros(1, np.float32))
    np.testing.assert_array_equal(obs[:11], ref[:11])
    venv = gym.make_vec(
        "SpurGear-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        phase_encoding="one_hot",
    )
    vobs, _ = venv.reset(seed=0)
    assert vobs.shape == (2, 43)
    vobs, *_ = venv.step(np.zeros((2, 1), np.float32))
    np.testing.assert_array_equal(vobs[:, 11:], np.eye(32)[[1, 1]])
    _no_warnings(check_env, gym.make("SpurGear-v0", phase_encoding="one_hot").unwrapped)
    with pytest.raises(ValueError, match="phase_encoding must be"):
        TorqueTask(phase_encoding="binary")


# ---------------------------------------------------------------- geometric mesh, faults
def test_geometric_and_cracked_envs_pass_the_checkers():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    for kw in (dict(mesh="potential_energy"), CRACKED):
        _no_warnings(check_env, gym.make("SpurGear-v0", **kw).unwrapped)
        _no_warnings(sb3_check_env, gym.make("SpurGear-v0", **kw))


def test_cracked_env_cycles_over_a_pinion_revolution_and_matches_simulate():
    from gear_env.stiffness.faults import RootCrack

    env = gym.make("SpurGear-v0", **CRACKED).unwrapped
    assert env.fault == RootCrack(2e-3)
    n = 32 * 19
    assert env.n_phases == n and env.plant.mesh.period == 19
    obs, _ = env.reset(seed=0, options={"phase": n - 3})
    # 11 linear entries, sin/cos of the mesh phase, sin/cos of the pinion's revolution.
    assert obs.shape == (15,) and env.observation_space.shape == (15,)
    states = []
    for _ in range(6):
        _, _, terminated, _, info = env.step(np.zeros(1, np.float32))
        states.append(info["state"])
        assert not terminated
    assert info["phase"] == 3  # wrapped around the revolution
    np.testing.assert_allclose(states[-1], env.plant.orbit[3], rtol=1e-8, atol=1e-15)
    # The open-loop orbit is the simulator's periodic state of the same geometry: a
    # contact ratio means the same teeth in both (here the params' own, within 1e-4).
    sim = simulate(
        env.plant.model.params,
        contact_ratio=1.6456,
        mesh="potential_energy",
        fault=RootCrack(2e-3),
        duration=19 / 570,
        samples_per_mesh=32,
        initial_state="periodic",
    )
    scale = np.abs(sim.states).max(axis=0) + 1e-30
    # The env interpolates its piece maps in k (2e-12 of each map, propagation.piece_maps);
    # the periodic state's solve through the slow coupling mode amplifies that to 1.1e-7
    # of the angles with the generated root (5e-8 with the radial flank; the simulator
    # exponentiates every piece).
    assert np.all(np.abs(sim.states[:n] - env.plant.orbit) <= 2e-7 * scale)
    with pytest.raises(ValueError, match=r"phase must be an integer in \[0, 608\)"):
        env.reset(options={"phase": n})


def test_periodic_lqr_runs_on_the_cracked_env():
    from baselines.evaluate import evaluate
    from baselines.policies import make_policy

    result = evaluate(
        make_policy("periodic-lqr"), episodes=2, env_kwargs=CRACKED, max_episode_steps=608
    )
    assert result.reduction_db > 10.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(fault={"kind": "crack", "depth": 1e-3}), "needs mesh='potential_energy'"),
        (dict(mesh="fem"), "mesh must be one of rectangular, fourier, potential_energy"),
        (dict(mesh="potential_energy", contact_ratio=2.1), "out of reach of the geometry"),
        (
            dict(
                env_id="SpurGearContactRatio-v0",
                mesh="potential_energy",
                contact_ratios=(1.7, 2.1),
            ),
            "contact_ratios",
        ),
    ],
)
def test_geometric_env_refuses_what_the_geometry_cannot_do(kwargs, message):
    kwargs = dict(kwargs)
    with pytest.raises(ValueError, match=message):
        gym.make(kwargs.pop("env_id", "SpurGear-v0"), **kwargs)


def test_contact_ratio_mode_with_geometric_stiffness():
    # The generated teeth reach eps 1.9516 (the 19-tooth pinion's undercut meets the
    # active flank beyond); the radial flank of the old model reaches tip interference.
    env = gym.make("SpurGearContactRatio-v0", mesh="potential_energy").unwrapped
    assert env.contact_ratios == (1.6456, 1.7056, 1.7656, 1.8256, 1.8856, 1.9456)
    env.reset(seed=0)
    best = env.brute_force()
    assert len(best["rewards"]) == 6 and best["rewards"][0] == pytest.approx(-1.0)
    old = gym.make("SpurGearContactRatio-v0", mesh="potential_energy_radial")
    assert old.unwrapped.contact_ratios[-1] == 2.0056


def test_design_mode_action_masks_and_maskable_ppo():
    """action_masks() marks designs whose open-loop orbit would lose contact; sb3-contrib's
    MaskablePPO takes the environment as it is.

    On the paper's model no design loses contact in open loop (the orbit's mesh force stays
    above 0.36 of the static force from 100 to 5000 Hz, on every design), so the mask is
    all True; a mask that refuses is checked by making every design infeasible by hand.
    """
    from sb3_contrib import MaskablePPO
    from sb3_contrib.common.maskable.utils import get_action_masks

    env = gym.make("SpurGearContactRatio-v0")
    env.reset(seed=0)
    mask = env.unwrapped.action_masks()
    assert mask.dtype == bool and mask.shape == (9,) and mask.all()
    model = MaskablePPO("MlpPolicy", env, n_steps=64, batch_size=32, seed=0)
    model.learn(128)
    assert get_action_masks(env).shape == (9,)
    # infeasible designs are masked: a plant whose orbit reverses the force
    e = env.unwrapped
    real = e._plant

    def flipped(point):
        p = real(point)
        if point.contact_ratio > 1.9:
            return dataclasses.replace(p, force_row=-p.force_row)
        return p

    e._plant = flipped
    m = e.action_masks()
    assert list(m) == [c <= 1.9 for c in e.contact_ratios]


def test_fast_action_sampler_draws_what_gymnasiums_box_draws():
    from gymnasium import spaces

    from gear_env.envs.spaces import BoundedBox

    env = gym.make("SpurGear-v0")
    assert isinstance(env.action_space, BoundedBox)
    reference = spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert env.action_space == reference
    env.action_space.seed(7)
    reference.seed(7)
    ours = np.array([env.action_space.sample() for _ in range(2000)])
    theirs = np.array([reference.sample() for _ in range(2000)])
    np.testing.assert_array_equal(ours, theirs)
    assert ours.dtype == np.float32
    with pytest.raises(ValueError, match="finite bounds"):
        BoundedBox(-np.inf, 1.0, (1,), np.float32)
    with pytest.raises(gym.error.Error, match="mask"):
        env.action_space.sample(mask=np.ones(1))


class ConstantDesign:
    """A design policy that always takes the action ``a`` (for the regret tests)."""

    env_kwargs: dict = {}

    def __init__(self, a):
        self.a = a

    def act(self, obs, info):
        return np.array([self.a], np.float32)


def test_continuous_design_task():
    """SpurGearDesign-v0: a Box action mapped onto the feasible contact ratios, the
    stiffness of the geometry, the regret against the fine grid's brute force."""
    from baselines.evaluate import contact_ratio_regret

    env = gym.make("SpurGearDesign-v0")
    e = env.unwrapped
    assert e.design_bounds == (1.2, 2.05) and env.action_space.shape == (1,)
    assert e.design_of(np.array([-1.0], np.float32))[0] == 1.2
    assert e.design_of(np.array([1.0], np.float32))[0] == pytest.approx(2.05)
    assert e.design_of(np.array([0.0], np.float32))[0] == pytest.approx(1.625)
    env.reset(seed=3)
    _, reward, *_, info = env.step(np.array([0.0], np.float32))
    assert info["contact_ratio"] == pytest.approx(1.625) and reward < 0
    with pytest.raises(ValueError, match="one number"):
        env.step(np.array([1, 2], np.int64))
    with pytest.raises(InputError, match="design_space='grid'"):
        e.action_masks()

    # the brute force's own best design has no regret; another design has some
    best_at_2 = contact_ratio_regret(
        ConstantDesign(2 * (2.0 - 1.2) / 0.85 - 1), 2, 0, "SpurGearDesign-v0"
    )
    low = contact_ratio_regret(ConstantDesign(-1.0), 2, 0, "SpurGearDesign-v0")
    assert 0 <= best_at_2["mean_regret"] < low["mean_regret"]
    with pytest.raises(InputError, match="design_bounds"):
        gym.make("SpurGearDesign-v0", design_bounds=(1.9, 1.5))
    with pytest.raises(InputError, match="action_mode='contact_ratio'"):
        gym.make("SpurGear-v0", design_space="continuous")


def test_design_task_with_mesh_losses_has_an_answer_that_moves_with_the_context():
    """SpurGearDesignEfficiency-v0: -y1 RMS / reference - 0.5 x the mesh's sliding loss
    over the reference design's at the nominal point. The loss grows with the contact
    ratio (longer addenda slide more) and with the transmitted power, so the best design
    is the quietest at low speed and load and the most efficient at high: the answer
    moves with the context (the vibration-only task's stays at its upper bound)."""
    from baselines.evaluate import contact_ratio_regret
    from gear_env.envs.plant import OperatingPoint

    env = gym.make("SpurGearDesignEfficiency-v0")
    e = env.unwrapped
    assert e.design_bounds[1] == pytest.approx(1.9506, abs=1e-4)  # the generated teeth
    best = {}
    for f, load in ((200.0, 15.0), (570.0, 15.0), (2000.0, 45.0), (1200.0, 45.0)):
        bf = e.brute_force(OperatingPoint(f, load, 1.6456))
        best[(f, load)] = e.contact_ratios[bf["best_action"]]
    assert best[(570.0, 15.0)] > 1.9 and best[(200.0, 15.0)] > 1.85
    assert best[(2000.0, 45.0)] < 1.3 and best[(1200.0, 45.0)] < 1.5
    quiet = gym.make("SpurGearDesign-v0", mesh="potential_energy").unwrapped
    at_power = quiet.brute_force(OperatingPoint(2000.0, 45.0, 1.6456))
    assert quiet.contact_ratios[at_power["best_action"]] > 1.9  # no losses: stays high
    # the reward's parts, in info
    env.reset(seed=0, options={"mesh_frequency": 570.0, "load_torque": e.nominal.load_torque})
    _, reward, *_, info = env.step(np.array([-1.0], np.float32))  # eps 1.2
    loss = info["mesh_loss_ratio"]
    assert reward == pytest.approx(-info["y1_rms"] / info["y1_rms_reference"] - 0.5 * loss)
    assert 0.5 < loss < 1.0  # shorter teeth than the reference slide less
    # the loss is the power ratio times the loss factors' ratio (friction cancels)
    p_ref = e.design_loss(OperatingPoint(570.0, e.nominal.load_torque, 1.6456))
    assert p_ref == pytest.approx(1.0, rel=1e-12)
    doubled = e.design_loss(OperatingPoint(1140.0, e.nominal.load_torque, 1.6456))
    assert doubled == pytest.approx(2.0, rel=1e-12)

    high = contact_ratio_regret(ConstantDesign(1.0), 16, 0, "SpurGearDesignEfficiency-v0")
    low = contact_ratio_regret(ConstantDesign(-1.0), 16, 0, "SpurGearDesignEfficiency-v0")
    assert high["mean_regret"] > 0 and low["mean_regret"] > 0  # no constant design wins
    with pytest.raises(InputError, match="loss_weight applies to action_mode"):
        gym.make("SpurGear-v0", loss_weight=0.5)
    with pytest.raises(InputError, match="loss_weight needs a geometric mesh"):
        gym.make("SpurGearContactRatio-v0", loss_weight=0.5)

"""The benchmark task: actuator (lag, delay, rate limit), contexts, the safety cost."""

import dataclasses
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy.integrate import solve_ivp

import gear_env  # noqa: F401
from gear_env.dynamics.propagation import period_maps
from gear_env.envs.actuator import Actuator
from gear_env.envs.plant import fused_maps
from gear_env.envs.registration import BENCHMARK, IDS
from gear_env.model.gearbox import N_STATE, Y1
from gear_env.support.validation import InputError


def _no_warnings(fn, *args):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fn(*args)
    assert [str(w.message) for w in caught] == []


def test_benchmark_id_passes_both_checkers_and_v0_does_not_warn():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    _no_warnings(check_env, gym.make("SpurGearBenchmark-v0").unwrapped)
    _no_warnings(sb3_check_env, gym.make("SpurGearBenchmark-v0"))
    _no_warnings(gym.make, "SpurGear-v0")  # no "out of date" warning: v0 is not superseded


def test_lag_is_exact_against_an_independent_ode_solver():
    """The lagged env's [x; tau] against Radau on x' = A(k) x + B (M + tau), tau' = w (c - tau)."""
    cutoff = 1500.0
    env = gym.make("SpurGear-v0", actuator={"cutoff": cutoff}).unwrapped
    env.reset(seed=0)
    p = env.plant
    model, f = p.model, p.point.mesh_frequency
    maps = period_maps(model, p.mesh, f, p.samples_per_mesh, p.mesh.default_substeps)
    omega = 2 * math.pi * cutoff
    b = model.input_matrix
    u0 = model.nominal_input
    actions = [0.8, -0.5, 0.3, 1.0, -1.0, 0.0, 0.6, -0.2]
    x = np.concatenate([env.state, [0.0]])
    for j, a in enumerate(actions):
        env.step(np.array([a], dtype=np.float32))
        a32 = float(np.float32(a))
        lo, hi = j / p.samples_per_mesh, (j + 1) / p.samples_per_mesh
        inner = [t for t in maps.breaks if lo < t < hi]
        for t0, t1 in zip([lo, *inner], [*inner, hi], strict=True):
            k = float(p.mesh.at_phase(0.5 * (t0 + t1)))
            a_mat = model.state_matrix(k)

            def rhs(_t, s, a_mat=a_mat, a32=a32):
                out = np.empty(N_STATE + 1)
                out[:N_STATE] = a_mat @ s[:N_STATE] + b @ (u0 + np.array([s[N_STATE], 0.0]))
                out[N_STATE] = omega * (a32 * p.max_torque - s[N_STATE])
                return out

            sol = solve_ivp(rhs, (t0 / f, t1 / f), x, method="Radau", rtol=1e-12, atol=1e-18)
            x = sol.y[:, -1]
        got = env.augmented_state
        # Deviations from the static state, relative to their size: the rigid rotation
        # (~1e-2 rad over the run) is exact in both and would hide the vibration.
        dev = x[:N_STATE] - p.static
        scale = np.maximum(np.abs(dev), 1e-3 * np.abs(dev).max())
        assert np.all(np.abs(got[:N_STATE] - x[:N_STATE]) / scale < 1e-6), j
        assert got[N_STATE] == pytest.approx(x[N_STATE], rel=1e-9, abs=1e-12)


def test_a_plant_built_with_its_lag_equals_the_plant_without_and_pays_one_exponential(
    monkeypatch,
):
    # One exponential per piece of [x; tau] gives both the plant's maps (its blocks) and
    # the lag's; they equal the 12-state system's own to the exponential's rounding.
    from gear_env.dynamics import propagation
    from gear_env.envs.actuator import augment
    from gear_env.envs.plant import plant

    env = gym.make("SpurGearBenchmark-v0", mesh="potential_energy").unwrapped
    env.reset(seed=3)
    lagged = env.plant
    args = (env.base_params, lagged.point, env.samples_per_mesh, env.max_torque, env.mesh)
    plain = plant(*args, env.fault_of(lagged.point), None)
    assert plain is not lagged
    for name in ("step_state", "step_drift", "step_action"):
        a, b = getattr(lagged, name), getattr(plain, name)
        scale = np.abs(b).max(axis=tuple(range(b.ndim - 1)), keepdims=True)  # per column
        np.testing.assert_allclose(a / scale, b / scale, rtol=0, atol=1e-11, err_msg=name)
    # The orbit's periodic solve amplifies the maps' rounding through the slightly damped
    # coupling mode (its eigenvalue over a period is near 1): the orbits' observations
    # agree to 2e-8 here (2e-7 with a tooth fault), about a float32 observation's digit.
    rows = lagged.linear_rows / env.scale[:, None]
    np.testing.assert_allclose(lagged.orbit @ rows.T, plain.orbit @ rows.T, rtol=0, atol=1e-6)
    calls = []
    original = propagation.balanced_expm
    monkeypatch.setattr(
        propagation, "balanced_expm", lambda m: calls.append(m.shape) or original(m)
    )
    system = augment(lagged, env.actuator)
    assert calls == []  # the lag's maps came with the plant's
    np.testing.assert_array_equal(system.step_state[:, :N_STATE, :N_STATE], lagged.step_state)
    with pytest.raises(ValueError, match="lag_rate"):
        period_maps(plain.model, plain.mesh, 570.0, 32, 1, lag_rate=-1.0)


def test_lag_torque_is_the_first_order_step_response():
    cutoff = 800.0
    env = gym.make("SpurGear-v0", actuator={"cutoff": cutoff}).unwrapped
    env.reset(seed=0)
    h = 1.0 / (570.0 * 32)
    for n in range(1, 6):
        env.step(np.ones(1, dtype=np.float32))
        expected = 25.0 * (1 - math.exp(-2 * math.pi * cutoff * h * n))
        # expm of the 13-state piece maps: rounding of order 1e-12 relative
        assert env.augmented_state[N_STATE] == pytest.approx(expected, rel=1e-10)


def test_delay_shifts_the_actions_exactly():
    d = 3
    delayed = gym.make("SpurGear-v0", actuator={"delay": d}).unwrapped
    ideal = gym.make("SpurGear-v0").unwrapped
    delayed.reset(seed=0)
    ideal.reset(seed=0)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-0.3, 0.3, (40, 1)).astype(np.float32)
    shifted = np.concatenate([np.zeros((d, 1), np.float32), actions[:-d]])
    for a, s in zip(actions, shifted, strict=True):
        o_d, _, _, _, info_d = delayed.step(a)
        _, _, _, _, info_i = ideal.step(s)
        np.testing.assert_allclose(delayed.state, ideal.state, rtol=1e-12, atol=1e-18)
        # the vibration follows the delayed command; the action cost is the agent's action's
        assert info_d["vibration"] == pytest.approx(info_i["vibration"], rel=1e-10)
        assert info_d["action_cost"] == pytest.approx(float(a[0]) ** 2, rel=1e-6)
        # the pending commands are observed after the 11 plant entries
        np.testing.assert_array_equal(o_d[11 : 11 + d], np.float32(delayed.augmented_state[12:]))
    assert delayed.observation_space.shape == (13 + d,)


def test_rate_limit_clips_the_command_change_and_counts_it():
    rate = 2.0e5  # N m/s: 25 N m in 0.125 ms, about 2.3 control periods at 570 Hz
    env = gym.make("SpurGear-v0", actuator={"rate_limit": rate}).unwrapped
    _, info = env.reset(seed=0)
    dmax = rate / (570.0 * 32) / 25.0
    assert env._max_change == pytest.approx(dmax)
    _, _, _, _, info = env.step(np.ones(1, dtype=np.float32))
    assert info["rate_limited"] and info["n_rate_limited"] == 1
    assert env._last_action == pytest.approx(dmax)
    _, _, _, _, info = env.step(np.array([dmax * 1.5], dtype=np.float32))
    assert not info["rate_limited"] and info["n_rate_limited"] == 1


@pytest.mark.parametrize(
    "actuator, message",
    [
        ({"cutoff": -1.0}, "cutoff"),
        ({"delay": 1.5}, "delay"),
        ({"rate_limit": 0.0}, "rate_limit"),
        ({"bandwidth": 1.0}, "unknown actuator field"),
        ("fast", "mapping"),
    ],
)
def test_bad_actuators_are_refused_by_name(actuator, message):
    with pytest.raises(InputError, match=message):
        gym.make("SpurGear-v0", actuator=actuator)


def test_ideal_actuator_is_v0():
    assert Actuator().ideal and Actuator.from_value(None) == Actuator()
    with pytest.raises(InputError, match="torque"):
        gym.make("SpurGearContactRatio-v0", actuator={"delay": 1})


def test_contexts_are_drawn_shown_and_settable():
    env = gym.make("SpurGearBenchmark-v0").unwrapped
    obs, info = env.reset(seed=3)
    point = env.operating_point
    assert env.point_from_info(info) == point  # info holds it as numbers
    lo, hi = BENCHMARK["mesh_frequency_range"]
    assert lo <= point.mesh_frequency <= hi
    for name in ("mesh_stiffness_scale", "bearing_stiffness_scale"):
        assert 0.9 <= getattr(point, name) <= 1.1
    assert 0.8 <= point.damping_scale <= 1.2
    # the shown contexts are the last entries, the hidden ones are not in the observation
    expected = [2 * (point.mesh_frequency - lo) / (hi - lo) - 1]
    lo_l, hi_l = BENCHMARK["load_torque_range"]
    expected.append(2 * (point.load_torque - lo_l) / (hi_l - lo_l) - 1)
    np.testing.assert_allclose(obs[-2:], expected, rtol=1e-6)
    # set exactly (even outside the training ranges) for evaluation
    options = dict(mesh_frequency=833.0, load_torque=30.0, damping_scale=1.0)
    obs, info = env.reset(seed=0, options=options)
    assert env.operating_point.mesh_frequency == 833.0
    assert obs[-2] == pytest.approx(2 * (833.0 - lo) / (hi - lo) - 1, rel=1e-6)
    # the scales reach the plant
    p = env.operating_point.params(env.base_params)
    assert (
        p.youngs_modulus
        == env.base_params.youngs_modulus * env.operating_point.mesh_stiffness_scale
    )
    with pytest.raises(InputError, match="damping_scale"):
        env.reset(options={"damping_scale": -1.0})


def test_bad_context_arguments():
    with pytest.raises(InputError, match="unknown model_uncertainty"):
        gym.make("SpurGear-v0", model_uncertainty={"mass": 0.1})
    with pytest.raises(InputError, match="below 1"):
        gym.make("SpurGear-v0", model_uncertainty={"damping": 1.0})
    with pytest.raises(InputError, match="unknown observed context"):
        gym.make("SpurGear-v0", observed_contexts=["speed"])


def test_safety_cost_flags_a_low_mesh_force():
    env = gym.make("SpurGear-v0", cost_fraction=0.9).unwrapped
    env.reset(seed=0)
    costs, forces = [], []
    for _ in range(64):
        *_, info = env.step(np.zeros(1, dtype=np.float32))
        costs.append(info["cost"])
        forces.append(info["mesh_force"])
    static = env.plant.mesh.mean * float(env.plant.force_row @ env.plant.static)
    np.testing.assert_array_equal(costs, (np.array(forces) < 0.9 * static).astype(float))
    assert 0 < sum(costs) < 64  # the open-loop force dips below 90 % of static in places


def test_vector_benchmark_env_equals_single_envs():
    n = 3
    venv = gym.make_vec(
        "SpurGearBenchmark-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        max_episode_steps=30,
        actuator={"cutoff": 1000.0, "delay": 2, "rate_limit": 3e5},
    )
    kw = dict(max_episode_steps=30, actuator={"cutoff": 1000.0, "delay": 2, "rate_limit": 3e5})
    singles = [gym.make("SpurGearBenchmark-v0", **kw) for _ in range(n)]
    obs_v, _ = venv.reset(seed=5)
    obs_s = [e.reset(seed=5 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_allclose(obs_v, np.array(obs_s), rtol=1e-6, atol=1e-6)
    rng = np.random.default_rng(0)
    done = [False] * n
    for _ in range(70):
        actions = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        obs_v, r_v, te_v, tr_v, info_v = venv.step(actions)
        for i, e in enumerate(singles):
            if done[i]:
                o, r, te, tr, c = e.reset()[0], 0.0, False, False, None
            else:
                o, r, te, tr, info = e.step(actions[i])
                c = info["cost"]
            done[i] = te or tr
            np.testing.assert_allclose(obs_v[i], o, rtol=1e-5, atol=1e-5)
            assert r_v[i] == pytest.approx(r, rel=1e-9, abs=1e-12)
            assert (te_v[i], tr_v[i]) == (te, tr)
            if c is not None:
                assert info_v["cost"][i] == c


def test_periodic_optimum_on_the_benchmark_respects_the_action_bound():
    from baselines.controllers import PeriodicLQRPolicy, ZeroPolicy

    env = gym.make("SpurGearBenchmark-v0")
    out = {}
    for policy in (ZeroPolicy(), PeriodicLQRPolicy()):
        obs, info = env.reset(seed=0, options={"load_torque": 37.5, "mesh_frequency": 450.0})
        policy.reset(env)
        y, peak = [], 0.0
        for _ in range(512):
            a = policy.act(obs, info)
            peak = max(peak, abs(float(a[0])))
            obs, _, terminated, _, info = env.step(a)
            assert not terminated
            y.append(info["state"][Y1] - env.unwrapped.plant.static[Y1])
        out[policy.name] = (np.sqrt(np.mean(np.square(y[128:]))), peak)
    assert out["periodic-lqr"][1] < 1.0  # the bound is inactive
    assert 20 * np.log10(out["zero"][0] / out["periodic-lqr"][0]) > 8.0


QUIET = {"encoder_counts": 0, "encoder_noise": 0.0, "accelerometer_noise": 0.0}


def test_sensor_id_passes_both_checkers():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    _no_warnings(check_env, gym.make("SpurGearSensors-v0").unwrapped)
    _no_warnings(sb3_check_env, gym.make("SpurGearSensors-v0"))
    env = gym.make("SpurGearSensors-v0")
    assert env.observation_space.shape == (5 + 1 + 2 + 2,)  # sensors, pending, phase, contexts


def test_noiseless_sensors_measure_the_state_and_newtons_law():
    """The accelerometer's period mean is the mean of Newton's y1'' over the period.

    Independently of the sensor rows: the mean of m1 y1'' = -(K(k) q + C(k) q')_y1 over
    the control period, integrated by Simpson's rule on 256 sub-steps of the exact
    sub-period maps (the stiffness piecewise constant: each piece integrated apart).
    """
    from scipy.integrate import simpson

    from gear_env.dynamics.propagation import zoh_map

    env = gym.make("SpurGear-v0", observation="sensors", sensors=QUIET).unwrapped
    env.reset(seed=0)
    model, p = env.plant.model, env.plant
    maps = period_maps(model, p.mesh, 570.0, 32, p.mesh.default_substeps)
    scale = env.sensor_scale
    h = 1.0 / (570.0 * 32)
    m1 = model.params.pinion_mass
    b = model.input_matrix
    u = model.nominal_input
    prev = env.state
    for j in range(12):
        a = 0.2 * math.sin(j)
        obs, *_ = env.step(np.array([a], dtype=np.float32))
        x = env.state
        torques = u + np.array([float(np.float32(a)) * 25.0, 0.0])
        lo, hi = j / 32, (j + 1) / 32
        inner = [t for t in maps.breaks if lo < t < hi]
        total, state = 0.0, prev.copy()
        for t0, t1 in zip([lo, *inner], [*inner, hi], strict=True):
            k = float(p.mesh.at_phase(0.5 * (t0 + t1)))
            dt = (t1 - t0) / 570.0
            ts = np.linspace(0.0, dt, 257)
            acc = []
            for t in ts:
                phi, gam = zoh_map(model.state_matrix(k), b, t) if t > 0 else (np.eye(12), 0 * b)
                xs = phi @ state + gam @ torques
                f = model.stiffness_matrix(k) @ xs[:6] + model.damping_matrix(k) @ xs[6:]
                acc.append(-f[0] / m1)
            total += simpson(acc, x=ts)
            phi, gam = zoh_map(model.state_matrix(k), b, dt)
            state = phi @ state + gam @ torques
        # float32 observations: 6e-8 relative; Simpson on 256 sub-steps: below 1e-6 (1e-4
        # on 64: y1'' carries the 3.7 kHz mesh mode and faster ones)
        assert obs[4] * scale[4] == pytest.approx(total / h, rel=1e-5, abs=1e-6)
        assert obs[0] * scale[0] == pytest.approx(x[2] - p.static[2], rel=1e-6, abs=1e-15)
        assert obs[3] * scale[3] == pytest.approx((x[5] - prev[5]) / h, rel=1e-5, abs=1e-9)
        prev = x


def test_sensor_noise_quantisation_and_delay():
    from gear_env.envs.sensors import Sensors

    s = Sensors()
    assert s.quantum == pytest.approx(2 * math.pi / 2**24)
    assert s.encoder_noise == pytest.approx(2 * math.pi * 2**-17)
    noisy = gym.make("SpurGear-v0", observation="sensors").unwrapped
    quiet = gym.make("SpurGear-v0", observation="sensors", sensors=QUIET).unwrapped
    late = gym.make("SpurGear-v0", observation="sensors", sensors={**QUIET, "delay": 2}).unwrapped
    for e in (noisy, quiet, late):
        e.reset(seed=4)
    errors, seen = [], []
    for j in range(600):
        a = np.array([0.1 * math.cos(0.3 * j)], dtype=np.float32)
        o_n, *_ = noisy.step(a)
        o_q, *_ = quiet.step(a)
        o_l, *_ = late.step(a)
        seen.append(o_q[:5])
        if j >= 2:
            np.testing.assert_array_equal(o_l[:5], seen[j - 2])
        errors.append((o_n[:5] - o_q[:5]) * noisy.sensor_scale)
    err = np.array(errors)
    assert np.std(err[:, 4]) == pytest.approx(s.accelerometer_noise, rel=0.1)
    # the encoder error: noise plus quantisation (q / sqrt(12), negligible here)
    assert np.std(err[:, 0]) == pytest.approx(s.encoder_noise, rel=0.1)
    # the measured absolute angle is a whole number of counts
    st = noisy.sensor_state
    absolute = st._last[0, 0] + st._speed[0, 0] * st._t[0] * st._h[0]
    assert absolute / s.quantum == pytest.approx(round(absolute / s.quantum), abs=1e-6)


def test_vector_sensor_env_equals_single_envs():
    n = 3
    kw = dict(max_episode_steps=1100)  # crosses a noise block (1024 steps)
    venv = gym.make_vec(
        "SpurGearSensors-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw
    )
    singles = [gym.make("SpurGearSensors-v0", **kw) for _ in range(n)]
    obs_v, _ = venv.reset(seed=0)
    obs_s = [e.reset(seed=i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs_v, np.array(obs_s))
    rng = np.random.default_rng(0)
    done = [False] * n
    for _ in range(1130):
        actions = rng.uniform(-0.3, 0.3, (n, 1)).astype(np.float32)
        obs_v, r_v, *_ = venv.step(actions)
        for i, e in enumerate(singles):
            if done[i]:
                o, r, te, tr = e.reset()[0], 0.0, False, False
            else:
                o, r, te, tr, _ = e.step(actions[i])
            done[i] = te or tr
            np.testing.assert_allclose(obs_v[i], o, rtol=1e-5, atol=1e-5)
            assert r_v[i] == pytest.approx(r, rel=1e-9, abs=1e-12)


def test_sensor_env_is_deterministic_under_a_seed():
    a, b = gym.make("SpurGearSensors-v0"), gym.make("SpurGearSensors-v0")
    oa, _ = a.reset(seed=9)
    ob, _ = b.reset(seed=9)
    for _ in range(300):
        act = np.array([0.05], dtype=np.float32)
        oa, *_ = a.step(act)
        ob, *_ = b.step(act)
    np.testing.assert_array_equal(oa, ob)


def test_interpolated_piece_maps_equal_the_direct_exponentials():
    """Chebyshev interpolation in k (resets of a smooth or faulted mesh) against expm."""
    from gear_env.dynamics.propagation import _share_levels, piece_maps

    env = gym.make("SpurGear-v0", mesh="potential_energy", fault={"kind": "crack", "depth": 2e-3})
    p = env.unwrapped.plant
    breaks, levels = p.mesh.piecewise_levels(32, p.mesh.default_substeps)
    levels = _share_levels(levels)
    durations = np.diff(breaks) / 570.0
    lengths = np.round(np.diff(breaks) * 1e12).astype(np.int64)
    args = (p.model.state_matrix, p.model.input_matrix, levels, durations, lengths)
    fast_a, fast_b = piece_maps(*args, interpolate=True)
    slow_a, slow_b = piece_maps(*args, interpolate=False)
    for fast, slow in ((fast_a, slow_a), (fast_b, slow_b)):
        column = np.abs(slow).max(axis=1, keepdims=True) + 1e-300
        assert (np.abs(fast - slow) / column).max() < 1e-10


def test_fault_size_is_a_context_drawn_set_and_hidden():
    env = gym.make("SpurGearFault-v0").unwrapped
    env.reset(seed=1)
    size = env.operating_point.fault_size
    assert 0.5e-3 <= size <= 3.0e-3
    assert env.observation_space.shape == (19,)  # + sin/cos of the pinion's revolution
    minima = []
    for depth in (0.5e-3, 3.0e-3):
        env.reset(seed=0, options={"fault_size": depth})
        assert env.operating_point.fault_size == depth
        minima.append(env.plant.stiffness.min())
    assert minima[1] < minima[0]  # the deeper crack is the softer tooth
    # the nominal point carries the env's own fault size; the known point hides a drawn one
    assert env.nominal.fault_size == 0.002 and env.known_point().fault_size == 0.002
    with pytest.raises(InputError, match="needs a fault"):
        gym.make("SpurGear-v0", fault_size_range=(1e-3, 2e-3))
    with pytest.raises(InputError, match="needs an environment with a fault"):
        gym.make("SpurGear-v0").reset(options={"fault_size": 1e-3})
    _no_warnings(check_env, gym.make("SpurGearFault-v0").unwrapped)


#: Two faults of different kinds, one drawn per episode with its size (test cases).
TWO_FAULTS = dict(
    fault=[{"kind": "crack", "depth": 2e-3}, {"kind": "spall", "length": 2e-3, "width": 4e-3}],
    fault_size_range=(0.5e-3, 2.5e-3),
)


def test_fault_kind_is_drawn_per_episode_and_settable():
    env = gym.make("SpurGearFault-v0", **TWO_FAULTS).unwrapped
    assert tuple(env.faults) == ("crack", "spall")
    seen = {}
    for seed in range(12):
        _, info = env.reset(seed=seed)
        point = env.operating_point
        assert env.point_from_info(info) == point
        kind = env.plant.mesh.description["fault"]["kind"]
        assert {"crack": "RootCrack", "spall": "Spall"}[point.fault_kind] == kind
        assert 0.5e-3 <= point.fault_size <= 2.5e-3
        seen.setdefault(point.fault_kind, []).append(seed)
    assert set(seen) == {"crack", "spall"}  # both kinds drawn (3 and 9 of 12 here)
    # determinism: a seed gives the same kind and size
    env.reset(seed=3)
    first = env.operating_point
    env.reset(seed=3)
    assert env.operating_point == first
    # set exactly for evaluation, with its size; the spall lowers only the Hertzian term
    _, info = env.reset(seed=0, options={"fault_kind": "spall", "fault_size": 2e-3})
    assert env.operating_point.fault_kind == "spall"
    assert env.plant.mesh.description["fault"] == {
        "kind": "Spall",
        "length": 2e-3,
        "width": 4e-3,
        "centre_radius": None,
    }
    spall_min = env.plant.stiffness.min()
    env.reset(seed=0, options={"fault_kind": "crack", "fault_size": 2e-3})
    assert env.plant.stiffness.min() < spall_min  # a 2 mm crack softens more than a spall
    # the kind is hidden: a controller knows the nominal (first) fault
    assert env.known_point().fault_kind is None and env.fault_of(env.known_point()).kind == "crack"
    with pytest.raises(InputError, match="fault_kind must be one of the environment's faults"):
        env.reset(options={"fault_kind": "pit"})
    with pytest.raises(InputError, match="fault_kind must be one of"):
        gym.make("SpurGearFault-v0").reset(options={"fault_kind": "spall"})
    with pytest.raises(InputError, match="distinct kinds"):
        gym.make("SpurGearFault-v0", fault=[{"kind": "crack", "depth": 1e-3}] * 2)
    with pytest.raises(InputError, match="fault_kind is a hidden context"):
        gym.make("SpurGearFault-v0", **TWO_FAULTS, observed_contexts=["fault_kind"])
    # one fault: no kind drawn, the random streams (and the registered id) unchanged
    one = gym.make("SpurGearFault-v0").unwrapped
    one.reset(seed=1)
    assert one.operating_point.fault_kind is None
    _no_warnings(check_env, gym.make("SpurGearFault-v0", **TWO_FAULTS).unwrapped)


def test_vector_env_with_fault_kinds_equals_single_envs():
    n = 3
    kw = dict(max_episode_steps=20, **TWO_FAULTS)
    venv = gym.make_vec(
        "SpurGearFault-v0", num_envs=n, vectorization_mode="vector_entry_point", **kw
    )
    singles = [gym.make("SpurGearFault-v0", **kw) for _ in range(n)]
    obs_v, _ = venv.reset(seed=0)
    obs_s = [e.reset(seed=i)[0] for i, e in enumerate(singles)]
    np.testing.assert_allclose(obs_v, np.array(obs_s), rtol=1e-6, atol=1e-6)
    kinds = {e.unwrapped._point.fault_kind for e in singles}
    assert kinds == {"crack", "spall"}  # the copies run different faults
    rng = np.random.default_rng(1)
    for _ in range(25):
        actions = rng.uniform(-0.2, 0.2, (n, 1)).astype(np.float32)
        obs_v, r_v, *_ = venv.step(actions)
        for i, e in enumerate(singles):
            o, r, te, tr, _ = e.step(actions[i])
            if te or tr:
                break
            np.testing.assert_allclose(obs_v[i], o, rtol=1e-5, atol=1e-5)
            assert r_v[i] == pytest.approx(r, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("env_id", [entry[0] for entry in IDS])
def test_both_checkers_are_silent_on_every_registered_id(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    _no_warnings(check_env, gym.make(env_id).unwrapped)
    _no_warnings(sb3_check_env, gym.make(env_id))


@pytest.mark.parametrize("env_id", ["SpurGearFault-v0", "SpurGearSensors-v0"])
def test_fused_maps_by_groups_of_equal_periods_are_the_same_bits(env_id):
    kw = {}
    if env_id == "SpurGearSensors-v0":
        kw = {"mesh": "potential_energy_radial", "fault": {"kind": "crack", "depth": 0.002}}
    env = gym.make(env_id, **kw).unwrapped
    env.reset(seed=3)
    p = env.plant
    n = p.n_phases
    assert n > env.samples_per_mesh  # a faulted revolution
    groups = np.unique(p.sample_group).size
    assert groups < n / 4  # most periods repeat the healthy one
    rows = np.random.default_rng(0).standard_normal((5, env._system.step_state.shape[1]))
    offset = np.arange(5.0)
    args = (rows, offset, 1e-6, 2e-7, env._system)
    grouped = fused_maps(p, *args, before=0.5 * rows)
    every = fused_maps(dataclasses.replace(p, sample_group=np.arange(n)), *args, before=0.5 * rows)
    np.testing.assert_array_equal(grouped, every)

"""Frozen evaluation sets, normalised scores and their aggregation."""

import json

import numpy as np
import pytest
from scipy import stats

from baselines.policies import make_policy
from baselines.scores import (
    aggregate,
    interquartile_mean,
    iqm_confidence_interval,
    reference_table,
    score_set,
)
from gear_env.envs.evaluation_sets import EvaluationSet, evaluation_set, evaluation_set_names
from gear_env.support.validation import InputError


def test_shipped_sets_are_versioned_and_complete():
    assert evaluation_set_names() == ("nominal", "train", "heldout", "faults")
    train, heldout = evaluation_set("train"), evaluation_set("heldout")
    for s in map(evaluation_set, evaluation_set_names()):
        assert s.version >= 1 and s.env_id == "SpurGearBenchmark-v0" and s.seeds
    # held-out points lie outside the training box in speed, load or model uncertainty
    import gymnasium as gym

    env = gym.make("SpurGearBenchmark-v0").unwrapped
    inside = [
        all(
            env.ranges[k][0] <= v <= env.ranges[k][1]
            for k, v in p.items()
            if env.ranges.get(k) is not None
        )
        for p in heldout.points
    ]
    assert not any(inside)
    assert all(
        env.ranges["mesh_frequency"][0] <= p["mesh_frequency"] <= env.ranges["mesh_frequency"][1]
        for p in train.points
    )
    with pytest.raises(InputError, match="unknown evaluation set"):
        evaluation_set("test")


def test_open_loop_scores_zero_and_the_optimum_one():
    s = evaluation_set("nominal")
    refs = reference_table(s, steps=128)
    assert refs[0].optimum_return > refs[0].open_return
    zero = score_set(make_policy("zero"), s, refs, steps=128)[0]
    best = score_set(make_policy("periodic-lqr"), s, refs, steps=128)[0]
    assert zero.score == 0.0 and zero.reduction_db == 0.0
    assert best.score == pytest.approx(1.0, abs=1e-12)
    assert best.reduction_db == pytest.approx(refs[0].optimum_reduction_db)


def test_interquartile_mean_and_its_bootstrap_interval_by_hand():
    x = [1.0, 2.0, 3.0, 4.0, 100.0, 5.0, 6.0, 7.0]
    # sorted 1..7, 100: the middle 50 % are 3, 4, 5, 6
    assert interquartile_mean(x) == pytest.approx(4.5)
    assert interquartile_mean([2.0, 2.0]) == 2.0
    lo, hi = iqm_confidence_interval(x)
    assert lo < 4.5 < hi
    # the same percentile bootstrap, by hand with the same generator
    rng = np.random.default_rng(0)
    arr = np.asarray(x)
    res = stats.bootstrap(
        (arr,),
        lambda s, axis: stats.trim_mean(s, 0.25, axis=axis),
        n_resamples=2000,
        method="percentile",
        rng=rng,
    )
    assert (lo, hi) == pytest.approx((res.confidence_interval.low, res.confidence_interval.high))
    assert iqm_confidence_interval([3.0]) is None
    assert iqm_confidence_interval([3.0, 3.0, 3.0]) is None


def test_aggregate_counts_ended_episodes():
    s = EvaluationSet(
        "x",
        "",
        1,
        "SpurGearBenchmark-v0",
        ({"mesh_frequency": 570.0, "load_torque": 30.0},),
        (0, 1),
    )
    refs = reference_table(s, steps=64)
    scores = score_set(make_policy("feedforward"), s, refs, steps=64)
    agg = aggregate(scores)
    assert agg["episodes"] == 2 and agg["terminated"] == 0
    assert agg["score_iqm"] == pytest.approx(np.mean([x.score for x in scores]))


def test_evaluate_set_command_writes_reference_and_score_tables(tmp_path, capsys):
    from gear_env.cli import main

    out = tmp_path / "ev"
    assert (
        main(["evaluate", "periodic-lqr", "--set", "nominal", "--steps", "64", "--out", str(out)])
        == 0
    )
    data = json.loads((out / "scores_nominal.json").read_text())
    assert data["aggregate"]["periodic-lqr"]["score_iqm"] == pytest.approx(1.0)
    refs = json.loads((out / "reference_nominal.json").read_text())
    assert refs[0]["open_return"] < refs[0]["optimum_return"]
    assert "| periodic-lqr | 1.000" in (out / "scores_nominal.md").read_text()
    summary = (out / "summary.md").read_text()
    assert "| `SpurGearBenchmark-v0` | optimum |" in summary
    assert "| `SpurGearBenchmark-v0` | periodic-lqr | 1.00 (" in summary
    capsys.readouterr()
    again = ["evaluate", "zero", "--set", "nominal", "--steps", "64", "--out", str(out)]
    assert main(again) != 0  # the tables are kept unless --force
    assert "pass --force" in capsys.readouterr().err
    assert "| periodic-lqr | 1.000" in (out / "scores_nominal.md").read_text()
    assert main([*again, "--force"]) == 0
    assert "| zero |" in (out / "scores_nominal.md").read_text()
    capsys.readouterr()
    assert main(["evaluate", "zero", "--set", "nominal,bogus", "--out", str(out)]) != 0
    assert "unknown evaluation set 'bogus'" in capsys.readouterr().err
    bad = ["evaluate", "zero", "--set", "nominal", "--random-operating-points", "--out", str(out)]
    assert main(bad) != 0
    assert "does not combine with --set" in capsys.readouterr().err


def test_lqg_with_quiet_sensors_and_the_true_model_reaches_the_optimum():
    """Noise-free encoders and accelerometer, no model mismatch: the filter recovers the
    state and the LQG equals the periodic optimum; with the cited noise it stays close."""
    import gymnasium as gym

    from baselines.output_feedback import PeriodicLQGPolicy
    from baselines.scores import run_episode

    point = dict(evaluation_set("nominal").points[0])
    quiet = {"encoder_counts": 0, "encoder_noise": 0.0, "accelerometer_noise": 1e-6}
    out = {}
    for name, sensors in (("quiet", quiet), ("noisy", None)):
        kw = {"max_episode_steps": 600}
        if sensors is not None:
            kw["sensors"] = {**sensors, "delay": 1}
        env = gym.make("SpurGearSensors-v0", **kw)
        out[name] = run_episode(env, PeriodicLQGPolicy(torque_noise=1e-3), point, 0)
        full = gym.make("SpurGearBenchmark-v0", max_episode_steps=600)
        out["optimum"] = run_episode(full, make_policy("periodic-lqr"), point, 0)
        out["zero"] = run_episode(full, make_policy("zero"), point, 0)
    assert out["quiet"].ret == pytest.approx(out["optimum"].ret, rel=0.02)
    span = out["optimum"].ret - out["zero"].ret
    assert (out["noisy"].ret - out["zero"].ret) / span > 0.9


def test_lqg_stays_near_the_optimum_where_the_hidden_model_differs():
    """The heldout point whose gearbox differs most from the nominal one (mesh stiffness
    0.85, damping 0.7, bearings 1.15): the LQG's filter runs on the nominal model. With
    the mesh-force process noise it keeps 0.97 of the optimum (9.9 dB of 12.2); with the
    torque noise alone (the first version's 0.02) it made the vibration worse."""
    import dataclasses

    from baselines.output_feedback import PeriodicLQGPolicy
    from baselines.scores import score_set

    s = dataclasses.replace(evaluation_set("heldout"), env_id="SpurGearSensors-v0")
    s = dataclasses.replace(s, points=(s.points[-1],))
    assert s.points[0]["mesh_stiffness_scale"] == 0.85
    robust = score_set(PeriodicLQGPolicy(), s)[0]
    assert robust.score > 0.95 and robust.reduction_db > 9.0
    fragile = score_set(PeriodicLQGPolicy(torque_noise=0.02, force_noise=0.0), s)[0]
    assert fragile.reduction_db < 0.0


def test_fxlms_converges_to_the_models_harmonic_optimum():
    import gymnasium as gym

    from baselines.controllers import periodic_response
    from baselines.output_feedback import FxLMSPolicy, _model

    env = gym.make("SpurGearBenchmark-v0", max_episode_steps=20000)
    obs, info = env.reset(seed=0, options=dict(evaluation_set("nominal").points[0]))
    pol = FxLMSPolicy()
    pol.reset(env)
    assert pol.step == FxLMSPolicy.STEP_LAGGED == 0.003  # the default with a current loop
    for env_id in ("SpurGear-v0", "SpurGearSensors-v0"):  # instant actuator, accelerometer
        other = FxLMSPolicy()
        other.reset(gym.make(env_id))
        assert other.step == FxLMSPolicy.STEP_SLOW == 0.001
    pol.reset(env)
    for _ in range(20000):  # 3000 steps leave the weakest harmonics unconverged
        obs, _, _, _, info = env.step(pol.act(obs, info))
    # the LMS's fixed point on the model: 0 = -leak w - inverse (y0 + G w)
    p, system = _model(env)
    after, before = pol._error_rows(p)
    x = periodic_response(p, np.zeros(p.n_phases), system)
    y0 = 2.0 * pol.basis @ (x @ after - np.roll(x, 1, axis=0) @ before) / p.n_phases
    n = y0.size
    best = np.linalg.solve(pol.leak * np.eye(n) + pol.inverse @ pol.path, -pol.inverse @ y0)
    np.testing.assert_allclose(pol.weights, best, atol=0.05 * np.abs(best).max())


def test_batched_episodes_equal_one_at_a_time_ended_ones_included():
    """run_episodes with a batch policy: every environment computes what it would alone
    (here bit for bit: the policy's arithmetic is the same per row), episodes that end
    early (tooth separation under random torques) stop there, the others run on."""
    import gymnasium as gym

    from baselines.scores import run_episodes

    class OneAtATime:
        name = "noise"

        def __init__(self):
            self.k = -1

        def reset(self, env):
            self.k += 1
            self.rng = np.random.default_rng(self.k)

        def act(self, obs, info):
            return self.rng.uniform(-1, 1, size=1).astype(np.float32)

    class Batched:
        name = "noise"

        def reset_batch(self, n, envs):
            assert len(envs) == n and all(e.unwrapped.plant is not None for e in envs)
            self.rngs = [np.random.default_rng(k) for k in range(n)]

        def act_batch(self, obs, infos):
            assert obs.shape == (len(self.rngs), 17)  # the benchmark observation
            assert len(infos) == len(self.rngs) and all("state" in i for i in infos)
            return np.stack([r.uniform(-1, 1, size=1).astype(np.float32) for r in self.rngs])

    episodes = [({}, seed) for seed in range(6)]

    def make():
        return gym.make("SpurGearBenchmark-v0", max_episode_steps=512)

    alone = run_episodes(make, OneAtATime(), episodes)
    together = run_episodes(make, Batched(), episodes)
    assert together == alone
    assert {r.terminated for r in alone} == {True, False}
    assert all(r.steps < 512 for r in alone if r.terminated)


def test_the_same_episode_is_played_once():
    """A version-2 set plays each context with several seeds (2 on validation, 3 on
    test). On a task with no noise
    whose contexts the options all set, the seed changes nothing: run_episodes and the
    references play such an episode once and give every copy its result, which is what
    playing each copy gives. With sensor noise each seed is its own episode."""
    import dataclasses

    import gymnasium as gym

    from baselines.scores import _make, run_episode, run_episodes

    def subset(name):
        s = evaluation_set(name)
        return dataclasses.replace(
            s, points=s.points[:2], seeds=s.seeds[:3], distributions=s.distributions[:2]
        )

    class Counted:
        def __init__(self, policy):
            self.policy, self.name, self.resets = policy, policy.name, 0

        def reset(self, env):
            self.resets += 1
            self.policy.reset(env)

        def act(self, obs, info):
            return self.policy.act(obs, info)

    full = subset("benchmark-validation")
    episodes = [(options, seed) for _, options, seed in full.episodes()]
    assert len(episodes) == 4 and len({s for _, s in episodes}) == 2
    policy = Counted(make_policy("nominal-lqr"))
    played = run_episodes(lambda: _make(full, 128), policy, episodes)
    assert policy.resets == 2
    env = gym.make(full.env_id, max_episode_steps=128, **full.env_kwargs)
    each = [run_episode(env, make_policy("nominal-lqr"), o, s) for o, s in episodes]
    assert played == each
    refs = reference_table(full, steps=128)
    assert [r.optimum_return for r in refs[:2]] == [refs[0].optimum_return] * 2
    assert refs[0].optimum_return == run_episode(env, make_policy("mpc"), *episodes[0]).ret
    sensors = subset("sensors-validation")
    policy = Counted(make_policy("zero"))
    run_episodes(lambda: _make(sensors, 64), policy, [(o, s) for _, o, s in sensors.episodes()])
    assert policy.resets == 4
    # a context left to the seed: each seed its own episode too
    task = env.unwrapped
    assert task.episode_key(0, {}) != task.episode_key(1, {})
    assert task.episode_key(0, episodes[0][0]) == task.episode_key(1, episodes[0][0])
    assert task.episode_key(None, {}) != task.episode_key(None, {})

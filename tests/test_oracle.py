"""The constrained references (baselines/oracle.py): the MPC is the periodic LQR where no
constraint binds, the periodic optimum is the steady state it claims, and where the
torque bound binds both beat the clipped LQR and the agents."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import gear_env  # noqa: F401
from baselines.controllers import PeriodicLQRPolicy, ZeroPolicy
from baselines.oracle import ConstrainedMPCPolicy, constrained_periodic_optimum
from gear_env.model.gearbox import Y1
from gear_env.support.validation import InputError

pytest.importorskip("osqp")

#: The best library-default agent on SpurGearBacklash-v0 (docs/agents.md, "Library
#: defaults": SB3 PPO, 100k steps), dB.
BEST_AGENT_DB = 7.91
#: A rate limit that binds on the benchmark task (N m/s: about 1 N m per control
#: period, where the LQR asks for several).
RATE = {"actuator": {"cutoff": 1000.0, "delay": 1, "rate_limit": 2.0e4}}


class _Periodic:
    """Plays the periodic optimum's actions by phase (an open-loop feed-forward)."""

    name = "periodic-optimum"

    def __init__(self, actions):
        self.actions = np.asarray(actions, dtype=np.float32)

    def reset(self, env):
        pass

    def act(self, obs, info):
        return self.actions[info["phase"] : info["phase"] + 1]


def _run(env, policy, steps):
    """Actions, rewards, y1 deviations, forces and impacts of one episode from seed 0."""
    obs, info = env.reset(seed=0)
    policy.reset(env)
    static = env.unwrapped.plant.static[Y1]
    out = {"a": [], "r": [], "y1": [], "force": [], "impacts": 0, "rate_limited": 0}
    for _ in range(steps):
        action = policy.act(obs, info)
        obs, reward, terminated, _, info = env.step(action)
        out["a"].append(float(action[0]))
        out["r"].append(reward)
        out["y1"].append(info["state"][Y1] - static)
        out["force"].append(info["mesh_force"])
        out["impacts"] += info.get("impacts", 0)
        assert not terminated
    out["rate_limited"] = info.get("n_rate_limited", 0)
    return {k: np.asarray(v) if isinstance(v, list) else v for k, v in out.items()}


def _tail_rms(y1, period):
    return float(np.sqrt(np.mean(y1[-period:] ** 2)))


def test_the_mpc_is_the_periodic_lqr_where_no_constraint_binds():
    """On the benchmark task nothing binds: the LQR's closed loop keeps every constraint
    over each horizon, and the MPC takes the LQR's own action, bit for bit."""
    env = gym.make("SpurGearBenchmark-v0", max_episode_steps=256)
    mpc = ConstrainedMPCPolicy()
    a, b = _run(env, PeriodicLQRPolicy(), 256), _run(env, mpc, 256)
    assert mpc.solves == 0
    np.testing.assert_array_equal(b["a"], a["a"])
    np.testing.assert_array_equal(b["r"], a["r"])


def test_the_periodic_optimum_is_the_steady_state_it_claims():
    """Played open loop in the environment, the optimum's actions settle on its orbit:
    the last period's y1 RMS is the one it reports (after 64 mesh periods the transient
    has decayed to about 1e-10 of it, measured; the float32 actions move it by less
    than 1e-8), with the bound kept and the teeth in contact."""
    env = gym.make("SpurGearBacklash-v0", max_episode_steps=2048)
    env.reset(seed=0)
    po = constrained_periodic_optimum(env)
    assert np.all(np.abs(po.actions) <= 1.0) and np.max(np.abs(po.actions)) == 1.0  # binds
    period = env.unwrapped.n_phases
    run = _run(env, _Periodic(po.actions), 64 * period)
    assert _tail_rms(run["y1"], period) == pytest.approx(po.y1_rms, rel=1e-6)
    assert run["impacts"] == 0 and run["force"].min() >= 0.0


def test_where_the_bound_binds_the_mpc_beats_the_clipped_lqr_and_every_agent():
    env = gym.make("SpurGearBacklash-v0", max_episode_steps=1024)
    period = env.unwrapped.samples_per_mesh
    zero, lqr = _run(env, ZeroPolicy(), 1024), _run(env, PeriodicLQRPolicy(), 1024)
    mpc = _run(env, ConstrainedMPCPolicy(), 1024)
    env.reset(seed=0)
    po = constrained_periodic_optimum(env)
    assert mpc["r"].sum() > lqr["r"].sum() > zero["r"].sum()
    assert np.all(np.abs(mpc["a"]) <= 1.0) and mpc["impacts"] == 0
    open_rms = _tail_rms(zero["y1"], period)
    db = 20 * np.log10(open_rms / _tail_rms(mpc["y1"], period))
    assert db > BEST_AGENT_DB
    # no policy that keeps contact does better in steady state than the periodic optimum
    # (the last period's mean cost, reward units, against the bound's)
    assert -mpc["r"][-period:].mean() >= po.mean_cost * (1 - 1e-6)
    assert db <= 20 * np.log10(open_rms / po.y1_rms) + 1e-6


def test_with_a_rate_limit_the_mpc_keeps_it_and_the_lqr_does_not():
    env = gym.make("SpurGearBenchmark-v0", max_episode_steps=256, **RATE)
    lqr, mpc = _run(env, PeriodicLQRPolicy(), 256), _run(env, ConstrainedMPCPolicy(), 256)
    assert lqr["rate_limited"] > 100 and mpc["rate_limited"] == 0
    assert mpc["r"].sum() > lqr["r"].sum()
    e = env.unwrapped
    h = 1.0 / (e.operating_point.mesh_frequency * e.samples_per_mesh)
    assert np.all(np.abs(np.diff(mpc["a"])) <= e.actuator.max_change(h, e.max_torque))


def test_bad_arguments_are_refused():
    with pytest.raises(InputError, match="floor must be one of"):
        ConstrainedMPCPolicy(floor="soft")
    with pytest.raises(InputError, match="horizon must be"):
        ConstrainedMPCPolicy(horizon=0)
    env = gym.make("SpurGearBenchmark-v0")
    env.reset(seed=0)
    with pytest.raises(InputError, match="force_floor must be one of"):
        constrained_periodic_optimum(env, "soft")


def test_version_two_references_use_the_mpc_which_is_the_lqr_where_nothing_binds():
    import dataclasses

    from baselines.scores import OPTIMUM, reference_table
    from gear_env.envs.evaluation_sets import evaluation_set

    assert OPTIMUM == {1: "periodic-lqr", 2: "mpc"}
    s = evaluation_set("benchmark-validation")
    s = dataclasses.replace(s, points=s.points[:3] + s.points[-3:], seeds=s.seeds[:1])
    mpc, lqr = reference_table(s, steps=64), reference_table(s, steps=64, optimum="periodic-lqr")
    for a, b in zip(mpc, lqr, strict=True):
        assert a.optimum_return == pytest.approx(b.optimum_return, rel=1e-6)
        assert a.open_return == b.open_return


def test_the_evaluate_command_scores_the_mpc_on_the_backlash_task(tmp_path):
    import json

    from gear_env.cli import main

    out = tmp_path / "ev"
    argv = ["evaluate", "mpc", "--set", "nominal", "--env", "SpurGearBacklash-v0"]
    assert main([*argv, "--steps", "256", "--out", str(out)]) == 0
    agg = json.loads((out / "scores_nominal.json").read_text())["aggregate"]["mpc"]
    assert agg["score_iqm"] > 1.0  # the version-1 score's 1 is the clipped LQR here

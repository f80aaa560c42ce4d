"""Linearised analysis and classical controllers (baselines/)."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("control")  # the [control] extra

from baselines.controllers import (
    FeedforwardPolicy,
    LQRPolicy,
    PeriodicLQRPolicy,
    periodic_response,
)
from baselines.evaluate import evaluate, write_table
from baselines.floquet import elastic_spectral_radius, floquet_multipliers
from baselines.linear import INPUTS, OUTPUTS, averaged_system, modal_analysis
from baselines.policies import make_policy
from gear_env import GearboxModel, mesh_stiffness_model
from gear_env.cli import main
from gear_env.model.gearbox import STATE_NAMES


def test_averaged_system_is_the_simulators_mean_stiffness_model(balanced):
    sys = averaged_system(balanced, 1.7656)
    assert list(sys.state_labels) == list(STATE_NAMES)
    assert list(sys.input_labels) == list(INPUTS) and list(sys.output_labels) == list(OUTPUTS)
    k_m = mesh_stiffness_model(balanced, 1.7656).mean
    a = GearboxModel(balanced).state_matrix(k_m)
    np.testing.assert_array_equal(sys.A, a)
    poles = np.sort_complex(sys.poles())
    np.testing.assert_allclose(poles, np.sort_complex(np.linalg.eigvals(a)), rtol=1e-9, atol=1e-6)


def test_averaged_system_takes_another_mean_stiffness(balanced):
    from gear_env.stiffness.potential_energy import potential_energy_mesh

    k_geo = potential_energy_mesh(balanced).mean
    sys = averaged_system(balanced, 1.6456, mean_stiffness=k_geo)
    np.testing.assert_array_equal(sys.A, GearboxModel(balanced).state_matrix(k_geo))
    with pytest.raises(ValueError, match="mean_stiffness must be a positive"):
        averaged_system(balanced, 1.6456, mean_stiffness=-1.0)


def test_evaluate_command_on_the_cracked_geometric_env(tmp_path, capsys):
    args = ["evaluate", "feedforward", "--episodes", "2", "--steps", "608"]
    assert (
        main([*args, "--mesh", "potential_energy", "--crack-depth", "2", "--out", str(tmp_path)])
        == 0
    )
    text = (tmp_path / "evaluate_feedforward_geometric_rootcrack_seed0.md").read_text()
    assert "'mesh': 'potential_energy'" in text and "RootCrack(depth=0.002" in text
    assert main([*args, "--crack-depth", "2", "--out", str(tmp_path)]) == 2
    assert "tooth faults need --mesh potential_energy" in capsys.readouterr().err


def test_modal_analysis_finds_the_mesh_mode_and_the_rigid_body(balanced):
    m = modal_analysis(balanced, 1.6456)
    rows = m.table()
    osc = [r for r in rows if r["kind"] == "oscillatory"]
    assert len(osc) == 1 and 3600 < osc[0]["natural_frequency_hz"] < 3800
    assert 0.2 < osc[0]["damping_ratio"] < 0.3
    assert sum(k == "rigid-body" for k in m.kind) == 2
    # With load damping the rigid body is a zero and a real pole r^T C r / r^T M r.
    damped = modal_analysis(balanced.replace(load_damping=5.0), 1.6456)
    rigid = np.sort(np.abs(damped.poles[np.array(damped.kind) == "rigid-body"]))
    r = GearboxModel(balanced).rigid_body_mode
    assert rigid[1] == pytest.approx(
        5.0 * r[-1] ** 2 / (r @ GearboxModel(balanced).mass_matrix @ r), rel=0.05
    )


def test_discretised_model_equals_the_exact_map_for_constant_stiffness():
    env = gym.make("SpurGear-v0", contact_ratio=2.0)
    env.reset(seed=0)
    a, b = LQRPolicy().discrete_model(env)
    plant = env.unwrapped.plant
    for j in range(plant.samples_per_mesh):
        np.testing.assert_allclose(a, plant.step_state[j], rtol=1e-9, atol=1e-9 * np.abs(a).max())
        np.testing.assert_allclose(b, plant.step_action[j], rtol=1e-8, atol=1e-9 * np.abs(b).max())


def test_lqr_closed_loop_is_stable():
    env = gym.make("SpurGear-v0")
    env.reset(seed=0)
    policy = LQRPolicy()
    policy.reset(env)
    a, b = policy.discrete_model(env)
    lam = np.linalg.eigvals(a - np.outer(b, policy.gain))
    mags = np.sort(np.abs(lam))
    # The rigid rotation's angle (invisible to the cost) stays at 1; all else inside.
    assert mags[-1] == pytest.approx(1.0, abs=1e-9)
    assert mags[-2] < 1.0


def test_periodic_optimum_beats_lqr_and_feedforward_on_the_same_episodes():
    results = {
        name: evaluate(make_policy(name), episodes=2, seed=3, max_episode_steps=160)
        for name in ("zero", "lqr", "feedforward", "periodic-lqr")
    }
    best = results["periodic-lqr"]
    assert best.saturated_fraction == 0.0  # the bound is inactive: the optimum applies
    assert best.mean_return >= results["lqr"].mean_return
    assert best.mean_return >= results["feedforward"].mean_return
    assert best.mean_return >= results["zero"].mean_return
    assert results["zero"].reduction_db == 0.0
    assert best.reduction_db > 10.0


def test_periodic_lqr_satisfies_its_riccati_equation():
    from baselines.controllers import cost_weights

    env = gym.make("SpurGear-v0")
    env.reset(seed=0)
    pol = PeriodicLQRPolicy()
    pol.reset(env)
    plant = env.unwrapped.plant
    q, r = cost_weights(env)
    p0 = pol.value_matrix
    # One period of the periodic Riccati recursion, written out here in its textbook
    # form, must map the policy's P back onto itself and give its gains.
    p = p0
    for j in reversed(range(plant.n_phases)):
        phi, g = plant.step_state[j], plant.step_action[j]
        w = q + pol.gamma * p
        denom = r + g @ w @ g
        gain = (g @ w @ phi) / denom
        np.testing.assert_allclose(pol.gains[j], gain, rtol=1e-7, atol=1e-9 * np.abs(gain).max())
        p = phi.T @ w @ phi - np.outer(phi.T @ w @ g, g @ w @ phi) / denom
    assert np.abs(p - p0).max() <= 1e-8 * np.abs(p0).max()
    assert np.linalg.eigvalsh(0.5 * (p0 + p0.T)).min() > -1e-9 * np.abs(p0).max()


def test_feedforward_cancels_the_harmonics_it_targets():
    env = gym.make("SpurGear-v0")
    env.reset(seed=0)
    ff = FeedforwardPolicy(n_harmonics=8)
    ff.reset(env)
    plant = env.unwrapped.plant
    spm = plant.samples_per_mesh
    basis = np.exp(2j * np.pi * np.outer(np.arange(1, 9), np.arange(spm)) / spm)
    open_h = np.abs(basis.conj() @ periodic_response(plant, np.zeros(spm))[:, 0])
    ff_h = np.abs(basis.conj() @ periodic_response(plant, ff.schedule)[:, 0])
    assert np.all(ff_h < 1e-3 * open_h.max())


def test_floquet_multipliers_of_constant_stiffness_are_exponentials(balanced):
    f = 570.0
    mu = floquet_multipliers(balanced, 2.0, f)
    k_m = mesh_stiffness_model(balanced, 2.0).mean
    lam = np.linalg.eigvals(GearboxModel(balanced).state_matrix(k_m))
    expected = np.exp(lam / f)
    # Compare as sets, by modulus and angle; the double multiplier at 1 is ill-conditioned.
    np.testing.assert_allclose(
        np.sort(np.abs(mu))[:-2], np.sort(np.abs(expected))[:-2], rtol=1e-7, atol=1e-12
    )
    assert np.abs(np.sort(np.abs(mu))[-2:] - 1).max() < 1e-4


def test_no_parametric_resonance_at_the_seeds_points(balanced):
    for f in (570.0, 833.0):
        for eps in (1.6456, 1.9456, 2.1256):
            assert elastic_spectral_radius(balanced, eps, f) < 1.0


def test_evaluate_is_deterministic_and_writes_tables(tmp_path):
    kw = dict(mesh_frequency_range=(500.0, 700.0))
    a = evaluate(
        make_policy("feedforward"), episodes=2, seed=1, env_kwargs=kw, max_episode_steps=64
    )
    b = evaluate(
        make_policy("feedforward"), episodes=2, seed=1, env_kwargs=kw, max_episode_steps=64
    )
    assert a == b
    md = write_table([a], tmp_path, "t")
    assert "feedforward" in md.read_text() and (tmp_path / "t.json").exists()
    with pytest.raises(ValueError, match="episodes must be at least 2"):
        evaluate(make_policy("zero"), episodes=1)
    with pytest.raises(ValueError, match="unknown policy"):
        make_policy("pid")


def test_cli_modal_and_evaluate(tmp_path, capsys):
    assert main(["modal", "--contact-ratio", "1.7056", "--out", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert "oscillatory" in out and "rigid-body" in out
    for name in (
        "modal.csv",
        "mode_shapes.png",
        "frequency_response.png",
        "campbell.png",
        "floquet_stability.png",
    ):
        assert (tmp_path / "m" / name).stat().st_size > 500, name
    args = ["evaluate", "zero", "--episodes", "2", "--steps", "32", "--out", str(tmp_path / "e")]
    assert main(args) == 0
    table = tmp_path / "e" / "evaluate_zero_seed0.md"
    first = table.read_text()
    # a second run keeps the table unless asked, and says so before it simulates
    assert main(args) != 0
    assert "pass --force" in capsys.readouterr().err
    assert table.read_text() == first
    assert main([*args, "--force"]) == 0
    assert table.exists()


def test_modal_table_and_study_agree_on_the_vibration_modes(balanced):
    from baselines.linear import modal_analysis
    from gear_env.study.paper_runs import natural_frequencies

    m = modal_analysis(balanced, 1.6456)
    osc = sorted(
        {
            round(f, 6)
            for f, k in zip(m.natural_frequency, m.kind, strict=True)
            if k == "oscillatory"
        }
    )
    study = natural_frequencies(balanced, 1.6456)
    np.testing.assert_allclose(osc, study, rtol=1e-9)


def test_periodic_lqr_feedforward_is_optimal_against_perturbed_policies():
    """No perturbation of the gains or of the feed-forward does better (discounted, R = 1).

    At the benchmark's action weight the feed-forward matters: the recursion of s once
    dropped the action cost's linear term, which this test catches (a 20 % change of f
    then did better). From a state on the policy's own orbit, 1200 steps (gamma^1200 =
    6e-6 of the value is cut off).
    """
    import copy

    env = gym.make("SpurGearBenchmark-v0", max_episode_steps=4000).unwrapped
    obs, info = env.reset(seed=0, options={"mesh_frequency": 600.0, "load_torque": 35.0})
    pol = PeriodicLQRPolicy()
    pol.reset(env)
    for _ in range(300):
        obs, _, _, _, info = env.step(pol.act(obs, info))

    def discounted(gains, ff):
        e, o, i = copy.deepcopy(env), obs.copy(), dict(info)
        test = copy.copy(pol)
        test.gains, test.feedforward = gains, ff
        total = 0.0
        for t in range(1200):
            o, r, terminated, _, i = e.step(test.act(o, i))
            assert not terminated
            total += pol.gamma**t * r
        return total, i["n_clipped"]

    best, clipped = discounted(pol.gains, pol.feedforward)
    assert clipped == 0  # the bound is inactive: the LQR is the optimum
    mean_ff = np.abs(pol.feedforward).mean()
    rng = np.random.default_rng(0)
    for scale in (0.8, 1.2):
        assert discounted(pol.gains, scale * pol.feedforward)[0] < best
    for scale in (0.95, 1.05):
        assert discounted(scale * pol.gains, pol.feedforward)[0] < best
    bump = rng.normal(0.0, 0.1 * mean_ff, pol.feedforward.shape)
    assert discounted(pol.gains, pol.feedforward + bump)[0] < best

"""simulate(): exact against scipy's implicit solvers, the static start, signals, saving."""

import json

import numpy as np
import pytest

import gear_env
from gear_env import FourierMeshStiffness, GearboxParams, simulate
from tests.conftest import PAPER_MESH_FREQUENCIES

#: Checks of the physics against closed forms, conservation laws or independent solvers.
pytestmark = pytest.mark.physics

SHORT = 0.02  # s: 11 to 17 mesh periods, every switch of the wave many times over


def _rel_error(a, b, name):
    x, y = a.signal(name), b.signal(name)
    return np.abs(x - y).max() / np.ptp(x)


@pytest.mark.parametrize("f", PAPER_MESH_FREQUENCIES)
@pytest.mark.parametrize("eps", [1.6456, 1.9456, 2.0056, 2.1256])
def test_exact_agrees_with_radau(balanced, eps, f):
    kw = dict(contact_ratio=eps, mesh_frequency=f, duration=SHORT)
    exact = simulate(balanced, **kw)
    radau = simulate(balanced, method="radau", rtol=1e-8, **kw)
    for name in ("y1", "dte", "mesh_force"):
        assert _rel_error(exact, radau, name) < 1e-6, name


def test_exact_agrees_with_radau_for_the_literal_unbalanced_table(paper):
    kw = dict(contact_ratio=1.7056, duration=SHORT)
    exact = simulate(paper, **kw)
    radau = simulate(paper, method="radau", rtol=1e-8, **kw)
    for name in ("y1", "dte", "mesh_force"):
        assert _rel_error(exact, radau, name) < 1e-6, name


@pytest.mark.parametrize("method", ["bdf", "lsoda"])
def test_other_scipy_methods_agree(balanced, method):
    kw = dict(contact_ratio=1.8256, duration=0.005)
    exact = simulate(balanced, **kw)
    other = simulate(balanced, method=method, rtol=1e-9, **kw)
    for name in ("y1", "dte"):
        assert _rel_error(exact, other, name) < 1e-4, name


def test_switches_on_sample_instants(balanced):
    # eps = 1.5: the switch at phase 0.5 is sample 32 of 64, and 1.25 is sample 16.
    for eps in (1.5, 2.25):
        kw = dict(contact_ratio=eps, duration=0.01)
        exact = simulate(balanced, **kw)
        radau = simulate(balanced, method="radau", rtol=1e-8, **kw)
        assert _rel_error(exact, radau, "y1") < 1e-6
        assert _rel_error(exact, radau, "mesh_force") < 1e-6


def test_odd_sample_counts_and_integer_contact_ratio(balanced):
    for spm, eps in ((7, 1.6456), (33, 2.3)):
        kw = dict(contact_ratio=eps, duration=0.01, samples_per_mesh=spm)
        exact = simulate(balanced, **kw)
        radau = simulate(balanced, method="radau", rtol=1e-8, **kw)
        assert np.abs(exact.y1 - radau.y1).max() < 1e-6 * np.ptp(exact.y1)


def test_exact_is_independent_of_the_sample_grid(balanced):
    # The same instants sampled 16 and 64 times per period: identical states.
    coarse = simulate(balanced, contact_ratio=1.7656, duration=0.01, samples_per_mesh=16)
    fine = simulate(balanced, contact_ratio=1.7656, duration=0.01, samples_per_mesh=64)
    np.testing.assert_allclose(fine.t[::4], coarse.t, rtol=1e-14)
    scale = np.abs(coarse.states).max(axis=0)
    assert np.all(np.abs(fine.states[::4] - coarse.states).max(axis=0) <= 1e-9 * scale)


def test_fourier_exact_converges_to_radau(balanced):
    mesh = FourierMeshStiffness(balanced.k_min, balanced.k_max, 1.7056, n_harmonics=10)
    radau = simulate(balanced, mesh=mesh, duration=0.01, method="radau", rtol=1e-9)
    errors = [
        _rel_error(simulate(balanced, mesh=mesh, duration=0.01, substeps=s), radau, "y1")
        for s in (1, 4, 16)
    ]
    # Piecewise means: second order, so 16x less error per 4x substeps.
    assert errors[0] / errors[1] > 8 and errors[1] / errors[2] > 8, errors
    assert errors[2] < 1e-4


def test_static_start_has_no_start_up_transient_at_constant_stiffness(balanced):
    sim = simulate(balanced, contact_ratio=2.0, duration=0.01)
    # Nothing deforms but rounding (the rigid rotation may drift by rounding alone).
    x = sim.states
    elastic = np.stack([x[:, 0], x[:, 1], x[:, 2] - x[:, 3], x[:, 4] - x[:, 5], sim.dte], axis=1)
    assert np.all(np.abs(elastic - elastic[0]) <= 1e-9 * np.abs(elastic[0]))
    assert np.abs(x[:, 6:]).max() < 1e-9
    assert np.ptp(sim.mesh_force) < 1e-9 * sim.static_mesh_force
    assert sim.metrics()["dynamic_factor"] == pytest.approx(1.0, abs=1e-9)


def test_literal_table_decelerates_as_the_closed_form_says(paper):
    sim = simulate(paper, contact_ratio=2.0, duration=0.01)
    a = sim.model.rigid_body_acceleration
    np.testing.assert_allclose(sim.states[:, 8], a * sim.t, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(
        sim.states[:, 2] - sim.states[0, 2], 0.5 * a * sim.t**2, rtol=1e-7, atol=1e-14
    )


def test_signals_and_metrics(balanced):
    sim = simulate(balanced, contact_ratio=1.6456, duration=0.2)
    n = 114 * 64 + 1
    assert sim.t.shape == (n,) and sim.states.shape == (n, 12)
    assert sim.t[1] == pytest.approx(1 / (570 * 64))
    np.testing.assert_array_equal(sim.y1, sim.states[:, 0])
    k = sim.mesh_stiffness
    assert set(np.unique(k)) == {balanced.k_min, balanced.k_max}
    m = sim.metrics()
    for key in ("y1_rms", "y1_ptp", "dte_ptp", "dynamic_factor", "y1_h1", "y1_h5"):
        assert np.isfinite(m[key]) and m[key] > 0, key
    assert m["static_mesh_force"] == pytest.approx(
        balanced.motor_torque / balanced.base_radius_pinion
    )
    assert m["mesh_force_mean"] == pytest.approx(m["static_mesh_force"], rel=0.05)
    assert m["dynamic_factor"] > 1
    assert m["y1_rms"] <= m["y1_ptp"]
    # Harmonic amplitudes from the DFT agree with a least-squares fit.
    w = sim.steady
    t, y = sim.t[w], sim.y1[w]
    cols = [np.ones_like(t)]
    for h in range(1, 6):
        cols += [np.cos(2 * np.pi * h * 570 * t), np.sin(2 * np.pi * h * 570 * t)]
    c = np.linalg.lstsq(np.array(cols).T, y, rcond=None)[0]
    fit = np.hypot(c[1::2], c[2::2])
    np.testing.assert_allclose(sim.harmonic_amplitudes("y1", 5), fit, rtol=1e-6)


def test_psd_peaks_at_mesh_harmonics(balanced):
    sim = simulate(balanced, contact_ratio=1.6456, duration=0.5)
    f, p = sim.psd("y1")
    assert f[1] - f[0] == pytest.approx(570 / 16)
    peak = f[np.argmax(p[f > 100]) + np.sum(f <= 100)]
    assert min(abs(peak - h * 570) for h in range(1, 10)) < 1e-9
    # Parseval: the PSD integrates to the variance of the dynamic part.
    y = sim.y1[sim.steady]
    assert np.trapezoid(p, f) == pytest.approx(np.var(y), rel=0.05)


def test_plots(balanced):
    sim = simulate(balanced, contact_ratio=1.6456, duration=0.02)
    ax = sim.plot(("y1", "y2"))
    assert "time [ms]" in ax.get_xlabel()
    ax = sim.plot_psd("dte")
    assert "frequency [Hz]" in ax.get_xlabel()


def test_save_is_atomic_and_refuses_to_mix(tmp_path, balanced):
    sim = simulate(balanced, contact_ratio=1.6456, duration=0.02)
    out = sim.save(tmp_path / "run")
    data = np.load(out / "signals.npz")
    np.testing.assert_array_equal(data["states"], sim.states)
    info = json.loads((out / "metrics.json").read_text())
    assert info["metrics"]["y1_ptp"] == sim.metrics()["y1_ptp"]
    assert info["mesh"]["contact_ratio"] == 1.6456
    assert GearboxParams.load(out / "params.toml") == balanced
    with pytest.raises(FileExistsError):
        sim.save(tmp_path / "run")
    sim.save(tmp_path / "run", overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_reruns_are_deterministic(balanced):
    a = simulate(balanced, contact_ratio=1.9456, duration=0.05)
    gear_env.dynamics.propagation.period_maps.cache_clear()
    b = simulate(balanced, contact_ratio=1.9456, duration=0.05)
    np.testing.assert_array_equal(a.states, b.states)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"contact_ratio": 0.8}, "contact_ratio must be a finite number >= 1"),
        ({"contact_ratio": 50.0}, "contact_ratio must be a finite number >= 1 and <= 3.8812"),
        ({"contact_ratio": "1.9"}, "contact_ratio must be a finite number"),
        ({"mesh_frequency": -570.0}, "mesh_frequency must be positive"),
        ({"mesh_frequency": float("nan")}, "mesh_frequency must be a finite number"),
        ({"duration": 0.0}, "duration must be positive"),
        ({"samples_per_mesh": 1}, "samples_per_mesh must be an integer >= 2"),
        ({"samples_per_mesh": 64.0}, "samples_per_mesh must be an integer >= 2"),
        ({"method": "rk45"}, "method must be one of exact, bdf, radau, lsoda"),
        ({"mesh": "triangle"}, "mesh must be one of rectangular, fourier"),
        ({"initial_state": "rest"}, "initial_state must be 'static', 'periodic' or an array"),
        ({"initial_state": np.zeros(6)}, r"initial_state must be .* shape \(12,\)"),
        ({"initial_state": np.full(12, np.nan)}, "initial_state must be .* finite"),
        ({"settle_time": 2.0}, r"settle_time must be in \[0, duration\)"),
        ({"substeps": 0}, "substeps must be a positive integer"),
        ({"method": "radau", "substeps": 4}, "substeps applies to method='exact' only"),
        ({"method": "radau", "rtol": -1.0}, "rtol must be positive"),
        ({"duration": 1e-6}, "shorter than one sample"),
    ],
)
def test_bad_arguments_raise_clear_errors(balanced, kwargs, message):
    with pytest.raises(ValueError, match=message):
        simulate(balanced, **{"duration": 0.01, **kwargs})


def test_unknown_keyword_is_a_type_error(balanced):
    with pytest.raises(TypeError):
        simulate(balanced, contact_rati=1.5)


def test_mesh_object_and_contact_ratio_must_agree(balanced):
    mesh = FourierMeshStiffness(balanced.k_min, balanced.k_max, 1.6)
    with pytest.raises(ValueError, match="contradicts the mesh model"):
        simulate(balanced, mesh=mesh, contact_ratio=1.7, duration=0.01)
    with pytest.raises(ValueError, match="params must be a GearboxParams"):
        simulate({"motor_torque": 1.0}, duration=0.01)


@pytest.mark.parametrize("preset", ["balanced", "paper"])
def test_periodic_start_is_periodic_and_is_where_the_static_start_settles(request, preset):
    p = request.getfixturevalue(preset)
    per = simulate(p, contact_ratio=1.7656, duration=3 / 570, initial_state="periodic")
    assert per.settle_time == 0.0
    for name in ("y1", "dte", "mesh_force"):
        x = per.signal(name)
        assert np.abs(x[64:] - x[:-64]).max() < 1e-9 * np.ptp(x), name
    # The paper's static start runs into the same orbit: 1 s, metrics on the last half.
    long = simulate(p, contact_ratio=1.7656, duration=1.0)
    mp, ml = per.metrics(), long.metrics()
    for key in ("y1_rms", "y1_ptp", "dte_ptp", "dynamic_factor", "y1_h1", "y1_h3"):
        assert mp[key] == pytest.approx(ml[key], rel=1e-8), key


def test_unbalanced_states_carry_the_rigid_rotation_and_signals_do_not(paper):
    sim = simulate(paper, contact_ratio=1.6456, duration=0.5)
    a = sim.model.rigid_body_acceleration
    # theta_m deviation after 0.5 s: a t^2 / 2 = -169 rad; the signals stay elastic.
    assert sim.states[-1, 2] == pytest.approx(0.5 * a * 0.25, abs=1e-2)
    np.testing.assert_allclose(sim.states[:, 8] - sim.elastic_states[:, 8], a * sim.t, rtol=1e-12)
    assert np.abs(sim.dte).max() < 1e-5
    np.testing.assert_allclose(sim.y1, sim.states[:, 0])


@pytest.mark.parametrize("preset", ["balanced", "paper"])
def test_load_damping_runs_agree_with_radau_and_balance_energy(request, preset):
    from gear_env.dynamics.energy import energy_balance

    p = request.getfixturevalue(preset).replace(load_damping=2.0)
    kw = dict(contact_ratio=1.7656, duration=SHORT)
    exact = simulate(p, **kw)
    radau = simulate(p, method="radau", rtol=1e-8, **kw)
    for name in ("y1", "dte", "mesh_force"):
        assert _rel_error(exact, radau, name) < 1e-6, name
    eb = energy_balance(simulate(p, initial_state=np.zeros(12), **kw))
    assert np.abs(eb.residual).max() < 1e-6 * eb.scale
    per = simulate(p, contact_ratio=1.7656, duration=2 / 570, initial_state="periodic")
    assert np.abs(per.y1[64:] - per.y1[:-64]).max() < 1e-8 * np.ptp(per.y1)


@pytest.mark.parametrize(("n", "block"), [(32, 32), (96, 32)])
def test_cumulative_maps_without_offsets_keep_the_others_bit_for_bit(n, block):
    from gear_env.dynamics.propagation import cumulative_maps

    rng = np.random.default_rng(0)
    phi = np.eye(4) + 0.1 * rng.standard_normal((n, 4, 4))
    gam = rng.standard_normal((n, 4, 2))
    full = cumulative_maps(phi, gam, block)
    lean = cumulative_maps(phi, gam, block, offset=False)
    assert lean[2] is None
    np.testing.assert_array_equal(lean[0], full[0])
    np.testing.assert_array_equal(lean[1], full[1])
    # the offset maps still follow their definition, Sigma_j+1 = Phi_j Sigma_j + I
    sigma = np.zeros((4, 4))
    for j in range(n):
        sigma = phi[j] @ sigma + np.eye(4)
        np.testing.assert_allclose(full[2][j + 1], sigma, rtol=1e-12, atol=1e-12)


def test_propagating_with_an_offset_needs_the_offset_maps(balanced):
    from gear_env.dynamics.propagation import period_maps, propagate
    from gear_env.model.gearbox import GearboxModel
    from gear_env.stiffness.registry import mesh_stiffness_model

    model = GearboxModel(balanced)
    mesh = mesh_stiffness_model(balanced, 1.6456)
    maps = period_maps(model, mesh, 570.0, 32, offset=False)
    u = model.nominal_input
    propagate(maps, np.zeros(12), 40, u)  # without an offset: fine
    with pytest.raises(ValueError, match="offset=True"):
        propagate(maps, np.zeros(12), 40, u, offset=np.ones(12))


def test_balanced_expm_is_scipys_balancing_bit_for_bit(balanced):
    from scipy.linalg import expm, matrix_balance

    from gear_env.dynamics.propagation import balanced_expm
    from gear_env.model.gearbox import GearboxModel

    model = GearboxModel(balanced)
    h = 1.0 / (570.0 * 32)
    for k in (1.0e8, 3.5e8):  # the model's own scales: metres, radians, their rates
        a = np.zeros((14, 14))
        a[:12, :12] = model.state_matrix(k) * h
        a[:12, 12:] = model.input_matrix * h
        b, (scale, _) = matrix_balance(a, permute=False, separate=True)
        np.testing.assert_array_equal(
            balanced_expm(a), expm(b) * (scale[:, None] / scale[None, :])
        )
    with pytest.raises(ValueError, match="NaN"):
        balanced_expm(np.full((3, 3), np.nan))

"""The nonlinear mesh: backlash and static transmission error (gear_env.dynamics.contact).

Checked against the linear model (no backlash), scipy's Radau with terminal events (an
independent solver of the same law), momentum conservation in free flight, and the
closed form of the static transmission error of a tip relief."""

import itertools
import math

import numpy as np
import pytest

from gear_env import GearboxParams, simulate
from gear_env.dynamics.contact import DRIVE, GAP, ContactLaw, ContactProblem
from gear_env.model.gearbox import TH_1, TH_2, TH_B, TH_M
from gear_env.stiffness.transmission_error import (
    SampledTransmissionError,
    TipRelief,
    transmission_error,
)
from gear_env.support.validation import InputError

#: Checks of the physics against closed forms, conservation laws or independent solvers.
pytestmark = pytest.mark.physics

F_SEP = 3700.0  # Hz: near the mesh mode, where a light load separates


def light(load=5.0):
    return GearboxParams.paper().balanced().at_load(load)


def relief(p, amplitude=0.3e-6, eps=1.6):
    pb = math.pi * p.module * math.cos(math.radians(p.pressure_angle_deg))
    return TipRelief.for_params(p, amplitude, 0.8 * pb, eps)


def test_no_backlash_and_no_error_is_the_linear_model_bit_for_bit(balanced):
    kw = dict(contact_ratio=1.6456, mesh_frequency=570.0, duration=0.05)
    a, b = simulate(balanced, **kw), simulate(balanced, backlash=0.0, **kw)
    assert np.array_equal(a.elastic_states, b.elastic_states) and b.contact is None
    # A zero error goes through the contact propagator: it agrees with the linear maps.
    c = simulate(balanced, transmission_error=np.zeros(8), **kw)
    scale = np.abs(a.elastic_states).max(axis=0)
    assert np.abs(c.elastic_states - a.elastic_states).max(axis=0) @ (1 / scale) < 1e-8
    assert c.event_times.size == 0 and np.all(c.regimes == DRIVE)


def test_separating_run_matches_scipy_radau_with_events():
    p = light()
    kw = dict(
        contact_ratio=1.6,
        mesh_frequency=F_SEP,
        duration=12 / F_SEP,
        initial_state="periodic",
        transmission_error=relief(p),
        backlash=50e-6,
    )
    exact = simulate(p, **kw)
    ref = simulate(p, method="radau", **kw)
    assert exact.event_times.size == ref.event_times.size >= 20  # it separates every mesh
    assert np.array_equal(exact.event_regimes, ref.event_regimes)
    # Radau's rtol 1e-10 gives 3e-10 of the peak-to-peak on the linear model; measured
    # here 5e-10 with events, whose instants agree to 1.4e-14 s (3e-9 of a sample).
    assert np.abs(exact.y1 - ref.y1).max() < 1e-8 * np.ptp(ref.y1)
    assert np.abs(exact.event_times - ref.event_times).max() < 1e-11
    a, b = exact.contact_summary(), ref.contact_summary()
    assert a["impacts_per_mesh"] == b["impacts_per_mesh"] > 0.9
    assert abs(a["gap_fraction"] - b["gap_fraction"]) < 1e-8 and a["gap_fraction"] > 0.1
    # The force law: zero in the gap, the linear force of s in contact.
    gap = exact.regimes == GAP
    assert gap.any() and np.all(exact.mesh_force[gap] == 0.0)
    s = exact.dte - exact.transmission_error
    assert np.all(s[gap] <= 1e-15) and np.all(s[gap] >= -50e-6)


def test_free_flight_conserves_each_side_angular_momentum():
    p = GearboxParams.paper().balanced()
    assert p.load_damping == 0.0
    from gear_env.model.gearbox import GearboxModel

    model = GearboxModel(p)
    x0 = model.static_state(8e8)
    backlash = 1e-3
    delta = float(model.mesh_deflection(x0))
    x0[TH_2] += (delta + backlash / 2) / p.base_radius_gear  # the middle of the gap
    sim = simulate(
        p,
        contact_ratio=1.6456,
        mesh_frequency=570.0,
        duration=2e-3,
        initial_state=x0,
        backlash=backlash,
    )
    assert sim.event_times.size == 0 and np.all(sim.regimes == GAP)
    w = sim.states[:, 6:]
    i = np.diag(model.mass_matrix)
    h_pinion = i[TH_M] * w[:, TH_M] + i[TH_1] * w[:, TH_1]
    h_gear = i[TH_2] * w[:, TH_2] + i[TH_B] * w[:, TH_B]
    # Without mesh force the couplings are internal: each side's momentum changes only
    # by its external torque (motor M1, load -M2).
    scale = p.motor_torque * sim.t[-1]
    np.testing.assert_allclose(h_pinion - h_pinion[0], p.motor_torque * sim.t, atol=1e-9 * scale)
    np.testing.assert_allclose(h_gear - h_gear[0], -p.load_torque * sim.t, atol=1e-9 * scale)


def test_tip_relief_closed_form_and_low_load_static_transmission_error():
    p = light(1.0)
    te = relief(p, amplitude=1e-6)
    phase = np.linspace(0, 1, 1001)
    # Brute force: the least relief over every tooth pair in contact.
    pairs = [te.pair_relief(phase + i) for i in range(3)]
    inside = [phase + i <= te.contact_ratio for i in range(3)]
    brute = np.min([np.where(m, r, np.inf) for r, m in zip(pairs, inside, strict=True)], axis=0)
    np.testing.assert_array_equal(te.at_phase(phase), brute)
    assert te.at_phase(0.3) > 0 and te.at_phase(0.8) == 0.0  # double / single contact
    # Quasi-static (20 Hz, far below the 3.7 kHz mode): the loaded static TE of the lumped
    # mesh is e + F / k(t), and e itself as the load goes to zero.
    for load in (1.0, 1e-3):
        q = light(load)
        sim = simulate(
            q,
            contact_ratio=1.6,
            mesh_frequency=20.0,
            duration=1 / 20.0,
            initial_state="periodic",
            transmission_error=relief(q, 1e-6),
        )
        # Away from the stiffness jumps: each one rings the mesh mode (zeta 0.26,
        # decayed to 1e-4 within 2 ms).
        since = sim.t[:, None] - sim.mesh.switching_times(20.0, sim.t[-1])[None, :]
        calm = ~np.any((since >= 0) & (since < 2e-3), axis=1)
        closed = sim.transmission_error + sim.static_mesh_force / sim.mesh_stiffness
        err = np.abs(sim.dte - closed)[calm].max()
        assert calm.mean() > 0.8 and err < 5e-4 * 1e-6, (load, err)  # measured 1.1e-4
    low = np.abs(sim.dte - sim.transmission_error)[calm].max()
    assert low < 5e-4 * 1e-6  # at low load the loaded static TE is e itself


def _numerical_kinks(te, n=200_000):
    """Kinks of a piecewise-linear e on [0, 1), found without its formulas: slope changes
    on a grid of ``n`` points, each kink the crossing of the lines on either side."""
    ph = np.arange(n + 4) / n
    e = te.at_phase(ph)
    slope = np.diff(e) * n
    big = np.abs(slope).max()
    found = []
    for j in np.flatnonzero(np.abs(np.diff(slope)) > 1e-9 * big):
        if 1 <= j and j + 3 < ph.size and abs(slope[j - 1] - slope[j + 2]) > 1e-12 * big:
            s1, s2 = slope[j - 1], slope[j + 2]
            x = (e[j + 2] - e[j - 1] + s1 * ph[j - 1] - s2 * ph[j + 2]) / (s1 - s2)
            found.append(x % 1.0)
    return np.unique(np.round(found, 12))


@pytest.mark.parametrize("eps, length", [(1.6, 0.8), (1.6456, 0.5), (2.1256, 0.6)])
def test_tip_relief_kinks_are_every_slope_change(eps, length):
    p = light()
    pb = math.pi * p.module * math.cos(math.radians(p.pressure_angle_deg))
    te = TipRelief.for_params(p, 1e-6, length * pb, eps)
    kinks = te.kinks()
    assert kinks[0] == 0.0 and np.all(np.diff(kinks) > 0) and kinks[-1] < 1.0
    for x in _numerical_kinks(te):
        assert np.abs(kinks - x).min() < 1e-9
    # linear between them: every midpoint is the mean of its ends
    edges = np.append(kinks, 1.0)
    for lo, hi in itertools.pairwise(edges):
        mid = te.at_phase(0.5 * (lo + hi))
        ends = 0.5 * (te.at_phase(lo + 1e-13) + te.at_phase(hi - 1e-13))
        assert mid == pytest.approx(ends, abs=1e-12 * te.amplitude)


def _exact_law_radau(p, sim, te, mesh_frequency, backlash, rtol=1e-10):
    """An independent run of the contact law with scipy's Radau: the time split at the
    stiffness switches and at e's kinks found numerically (:func:`_numerical_kinks`), e
    evaluated from TipRelief itself at each piece's ends (exact: it is linear between
    kinks), the contact switches as terminal events."""
    from scipy.integrate import solve_ivp

    from gear_env.model.gearbox import GearboxModel
    from gear_env.stiffness.rectangular import RectangularMeshStiffness

    f = mesh_frequency
    mesh = RectangularMeshStiffness(p.k_min, p.k_max, te.contact_ratio)
    model = GearboxModel(p)
    a0, a1 = model.state_matrix_parts
    u = model.nominal_input
    c_u = model.input_matrix @ u - model.rigid_body_forcing(u)
    zero = np.zeros(6)
    m_e = np.concatenate([zero, model.mesh_vector / np.diag(model.mass_matrix)])
    row = np.concatenate([model.mesh_vector, zero])
    mu = p.mesh_damping_factor
    t_out, end = sim.t, sim.t[-1]
    periods = np.arange(math.ceil(end * f) + 1)[:, None]
    switches = ((mesh.switching_phases[None, :] + periods) / f).ravel()
    kinks = ((_numerical_kinks(te)[None, :] + periods) / f).ravel()
    inner = np.concatenate([switches, kinks])
    bounds = np.union1d(t_out, inner[(inner > 0) & (inner < end)])
    guards = {0: [(0.0, -1, 1)], 1: [(0.0, 1, 0), (-backlash, -1, 2)], 2: [(-backlash, 1, 1)]}
    z = sim.elastic_states[0].copy()
    s0 = float(row @ z - te.at_phase(0.0))
    regime = 0 if s0 >= 0 else (2 if s0 <= -backlash else 1)
    out = {0.0: z}
    for ta, tb in itertools.pairwise(bounds):
        e_a = float(te.at_phase(f * ta))
        rate = (float(te.at_phase(f * tb)) - e_a) / (tb - ta)
        cur = ta
        while True:
            k = 0.0 if regime == 1 else float(mesh.at_phase(f * 0.5 * (cur + tb)))
            a = a0 + k * a1
            shift = -backlash if regime == 2 else 0.0

            def fun(t, y, a=a, k=k, shift=shift, e_a=e_a, rate=rate, ta=ta):
                e = e_a + rate * (t - ta) + shift
                return a @ y + c_u + (m_e * k * (e + mu * rate) if k else 0.0)

            events, targets = [], []
            for level, direction, target in guards[regime]:

                def guard(t, y, level=level, e_a=e_a, rate=rate, ta=ta):
                    return float(row @ y) - (e_a + rate * (t - ta)) - level

                guard.terminal, guard.direction = True, direction
                events.append(guard)
                targets.append(target)
            sol = solve_ivp(
                fun,
                (cur, tb),
                z,
                method="Radau",
                rtol=rtol,
                atol=1e-10 * rtol,
                events=events,
                jac=lambda t, y, a=a: a,
            )
            fired = [(float(t[0]), q) for q, t in enumerate(sol.t_events) if t.size]
            fired = [x for x in fired if cur < x[0] < tb]
            if not fired:
                z = sol.y[:, -1]
                break
            cur, q = min(fired)
            z, regime = sol.y_events[q][0], targets[q]
        out[tb] = z
    return np.array([out[t] for t in t_out])


def test_relief_kinks_are_exact_against_radau_on_the_kinked_law():
    """Tip relief's kinks are piece boundaries of the propagator: a separating run agrees
    with an independent Radau run on the exact kinked law to 1e-8 of y1's range
    (measured 1.6e-10; with e interpolated on the 64-sample grid it was 9.5e-4)."""
    p = light()
    te = relief(p)
    backlash = 50e-6
    sim = simulate(
        p,
        contact_ratio=1.6,
        mesh_frequency=F_SEP,
        duration=4 / F_SEP,
        initial_state="periodic",
        transmission_error=te,
        backlash=backlash,
    )
    assert sim.event_times.size >= 4  # it separates
    ref = _exact_law_radau(p, sim, te, F_SEP, backlash)
    assert np.abs(sim.y1 - ref[:, 0]).max() < 1e-8 * np.ptp(ref[:, 0])


def test_contact_inputs_are_checked():
    with pytest.raises(ValueError, match="backlash must be >= 0"):
        ContactLaw(-1e-6)
    with pytest.raises(ValueError, match="finite"):
        ContactLaw(float("nan"))
    with pytest.raises(InputError, match="at least 2"):
        transmission_error([1e-6])
    with pytest.raises(InputError, match="1-D"):
        transmission_error(np.zeros((2, 2)))
    with pytest.raises(InputError, match="would overlap"):
        TipRelief(1e-6, 0.02, 1.6, 0.0089)
    te = SampledTransmissionError((0.0, 1e-6), 1)
    np.testing.assert_allclose(te.at_phase([0.0, 0.25, 0.5, 1.0]), [0, 0.5e-6, 1e-6, 0])


def test_speed_sweep_command_writes_both_directions_and_the_linear_curve(tmp_path):
    import csv

    from gear_env.cli import main

    out = tmp_path / "ss"
    args = [
        "speed-sweep",
        "--out",
        str(out),
        "--load",
        "5",
        "--mesh-damping-factor",
        "4e-7",
        "--low",
        "3300",
        "--high",
        "3600",
        "--points",
        "3",
        "--settle",
        "20",
        "--measure",
        "10",
    ]
    assert main(args) == 0
    rows = list(csv.DictReader((out / "speed_sweep.csv").open()))
    assert [r["direction"] for r in rows] == ["up"] * 3 + ["down"] * 3
    assert [float(r["mesh_frequency"]) for r in rows[3:]] == [3600.0, 3450.0, 3300.0]
    assert any(float(r["gap_fraction"]) > 0 for r in rows)  # the teeth separate
    linear = list(csv.DictReader((out / "linear.csv").open()))
    assert len(linear) == 3 and (out / "speed_sweep.png").stat().st_size > 10_000
    # 20 mesh periods do not settle to the orbit test's 1e-6; the column is there.
    assert all(int(r["orbit_period"]) in range(9) for r in rows + linear)
    assert main(args) == 2  # an existing run is refused without --force


def test_orbit_period_reads_the_poincare_section():
    from gear_env.study.frequency_response import orbit_period

    spm = 8
    t = np.arange(40 * spm) / spm  # mesh periods
    wave = np.sin(2 * np.pi * t)

    def traj(*columns):
        return np.column_stack(columns)

    assert orbit_period(traj(wave, np.cos(2 * np.pi * t)), spm) == 1
    assert orbit_period(traj(wave + np.cos(np.pi * t)), spm) == 2  # a subharmonic
    assert orbit_period(traj(wave + np.cos(2 * np.pi * t / 3)), spm) == 3
    assert orbit_period(traj(np.sin(2 * np.pi * t * math.sqrt(2))), spm) == 0  # quasi-periodic
    # a slow drift (a settling transient) is no orbit; roundoff on a repeating one is
    drift = wave + 1e-3 * t
    assert orbit_period(traj(drift), spm) == 0
    assert orbit_period(traj(wave + 1e-12 * np.cos(7.3 * t)), spm) == 1
    # too short a section to tell
    assert orbit_period(traj(wave[: 2 * spm]), spm) == 0


# ------------------------------------------------------------------ the environment
def test_stepper_is_the_propagator_one_control_period_at_a_time():
    from gear_env.dynamics.contact import ContactStepper
    from gear_env.model.gearbox import GearboxModel

    p = light()
    kw = dict(
        contact_ratio=1.6,
        mesh_frequency=F_SEP,
        duration=10 / F_SEP,
        initial_state="periodic",
        transmission_error=relief(p),
        backlash=50e-6,
        samples_per_mesh=32,
    )
    sim = simulate(p, **kw)
    model = GearboxModel(p)
    stepper = ContactStepper(ContactProblem(model, sim.mesh, sim.contact, F_SEP, 32))
    x = sim.elastic_states[0].copy()
    regime, switches, states = stepper.regime_of(x, 0), 0, [x]
    for n in range(sim.t.size - 1):
        x, regime, k, _ = stepper.step(x, regime, n, model.nominal_input)
        states.append(x)
        switches += k
    assert switches == sim.event_times.size > 10
    scale = np.abs(sim.elastic_states).max()
    assert np.abs(np.array(states) - sim.elastic_states).max() < 1e-10 * scale


def test_env_with_backlash_prices_impacts_instead_of_ending_the_episode():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import gear_env  # noqa: F401

    env = gym.make("SpurGear-v0", backlash=20e-6, impact_penalty=2.0)
    check_env(env.unwrapped, skip_render_check=True)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    impacts, steps, seen = 0, 0, set()
    while True:
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, (1,)))
        steps += 1
        impacts += info["impacts"]
        seen.add(info["contact"])
        # The reward's parts: vibration, action and 2 per impact.
        parts = -info["vibration"] - 0.01 * info["action_cost"] - 2.0 * info["impacts"]
        assert reward == pytest.approx(parts, rel=1e-12, abs=1e-12)
        if info["impacts"]:
            assert info["cost"] == 1.0
        if info["contact"] == "gap":
            assert info["mesh_force"] == 0.0 and info["tooth_separation"]
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 2048  # to its length
    assert impacts > 0 and "gap" in seen
    # v0 itself ends such an episode within tens of steps.
    v0 = gym.make("SpurGear-v0")
    v0.reset(seed=0)
    rng = np.random.default_rng(0)
    ended = next(n for n in range(2048) if v0.step(rng.uniform(-1, 1, (1,)))[2])
    assert ended < 100


def test_env_with_backlash_is_v0_while_the_teeth_touch(balanced):
    import gymnasium as gym

    import gear_env  # noqa: F401

    a, b = gym.make("SpurGear-v0"), gym.make("SpurGear-v0", backlash=20e-6)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    assert np.array_equal(oa, ob)
    for n in range(300):
        act = np.array([0.05 * np.sin(n / 7)], dtype=np.float32)
        ra, rb = a.step(act), b.step(act)
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
        assert rb[4]["impacts"] == 0 and rb[4]["contact"] == "drive"


def test_backlash_refusals_name_what_is_missing():
    import gymnasium as gym

    import gear_env  # noqa: F401

    with pytest.raises(InputError, match="ideal actuator"):
        gym.make("SpurGearBenchmark-v0", backlash=1e-5)
    with pytest.raises(InputError, match="SyncVectorEnv"):
        gym.make_vec(
            "SpurGear-v0", num_envs=2, vectorization_mode="vector_entry_point", backlash=1e-5
        )
    with pytest.raises(ValueError, match="backlash"):
        gym.make("SpurGear-v0", backlash=-1.0)


def test_env_with_a_transmission_error_follows_the_simulator():
    import gymnasium as gym

    import gear_env  # noqa: F401

    p0 = GearboxParams.paper().balanced()
    pb = math.pi * p0.module * math.cos(math.radians(p0.pressure_angle_deg))
    spec = {"kind": "tip_relief", "amplitude": 0.5e-6, "length": 0.8 * pb}
    env = gym.make("SpurGear-v0", transmission_error=spec).unwrapped
    _, info = env.reset(seed=0)
    x0 = info["state"].copy()
    states = [x0]
    for _ in range(96):
        _, _, terminated, _, info = env.step(np.zeros(1, np.float32))
        assert not terminated
        states.append(info["state"])
    plant = env.plant
    te = TipRelief.for_params(p0, 0.5e-6, 0.8 * pb, plant.point.contact_ratio)
    sim = simulate(
        plant.model.params,
        contact_ratio=plant.point.contact_ratio,
        mesh_frequency=plant.point.mesh_frequency,
        duration=96 / (570.0 * 32),
        samples_per_mesh=32,
        initial_state=x0,
        transmission_error=te,
    )
    scale = np.abs(sim.elastic_states).max(axis=0)
    assert (np.abs(np.array(states) - sim.elastic_states).max(axis=0) / scale).max() < 1e-9
    # The reset state is the error's periodic orbit: two mesh periods return to it.
    assert np.abs(states[64] - x0).max() < 1e-7 * np.abs(x0).max()
    # The relief excites the mesh: the open-loop vibration differs from v0's.
    v0 = gym.make("SpurGear-v0").unwrapped
    v0.reset(seed=0)
    assert not np.allclose(v0.plant.orbit, plant.orbit)


def test_back_side_contact_matches_scipy_radau_with_events():
    # A backlash smaller than the relief's swing: the teeth cross the gap and strike
    # the back flanks twice a mesh period (all four switches occur).
    p = light().replace(mesh_damping_factor=4e-7)
    kw = dict(
        contact_ratio=1.6,
        mesh_frequency=3500.0,
        duration=12 / 3500.0,
        initial_state="periodic",
        transmission_error=relief(p, 1e-6),
        backlash=0.1e-6,
    )
    exact = simulate(p, **kw)
    ref = simulate(p, method="radau", **kw)
    kinds = {tuple(r) for r in exact.event_regimes.tolist()}
    assert kinds == {(0, 1), (1, 0), (1, 2), (2, 1)}
    assert np.array_equal(exact.event_regimes, ref.event_regimes)
    assert np.abs(exact.event_times - ref.event_times).max() < 1e-11  # measured 7e-16 s
    assert np.abs(exact.y1 - ref.y1).max() < 1e-8 * np.ptp(ref.y1)  # measured 2e-10
    back = exact.contact_summary()["back_fraction"]
    assert back > 0.3 and abs(back - ref.contact_summary()["back_fraction"]) < 1e-8


def test_a_sinusoidal_error_on_constant_stiffness_gives_the_transfer_function(balanced):
    from gear_env.model.gearbox import GearboxModel

    # eps = 2: k is constant, the model is LTI and e's harmonic enters as a forcing
    # m_e (k e + c e'); the steady DTE at f is |H(j w)| times e's amplitude on the grid.
    f, n, amp = 900.0, 64, 1e-7
    te = SampledTransmissionError(tuple(amp * np.sin(2 * np.pi * np.arange(512) / 512)))
    sim = simulate(
        balanced,
        contact_ratio=2.0,
        mesh_frequency=f,
        duration=4 / f,
        samples_per_mesh=n,
        initial_state="periodic",
        transmission_error=te,
    )
    dte = sim.dte[:-1]
    measured = 2 * np.abs(np.fft.rfft(dte)[4]) / dte.size  # 4 periods: bin 4 is f
    model = GearboxModel(balanced)
    k = float(sim.mesh.mean)
    c = balanced.mesh_damping_factor * k
    w = 2 * np.pi * f
    m_e = np.concatenate([np.zeros(6), model.mesh_vector / np.diag(model.mass_matrix)])
    h = np.linalg.solve(1j * w * np.eye(12) - model.state_matrix(k), m_e * (k + 1j * w * c))
    dte_per_e = abs(np.concatenate([model.mesh_vector, np.zeros(6)]) @ h)
    # e enters exactly as the samples' linear interpolant (its 512 kinks are piece
    # boundaries, whatever the 64-sample output grid): its fundamental is sinc^2(pi / 512)
    # of the sine's. Measured 4e-9: the response to its harmonics near 512 f, aliased by
    # the output grid, is all that is left out.
    kinks = len(te.values)
    grid = (np.sin(np.pi / kinks) / (np.pi / kinks)) ** 2
    assert n < kinks
    assert measured == pytest.approx(dte_per_e * amp * grid, rel=1e-7)


def test_kahraman_and_singhs_jump_and_hysteresis():
    """The classic case (docs/paper-study.md): light relief, a lightly damped mesh mode
    (bearings and couplings damped 100 and 10^6 times less than Table 1). Swept up, the
    teeth stay in contact at 8.4 kHz and impact once a mesh at 8.6 kHz (the jump near
    the mesh mode's 9.3 kHz); swept down from 8.6 kHz they keep impacting at 8.4 kHz
    (the softening branch), with a dynamic factor well above the up-sweep's."""
    from gear_env.study.frequency_response import speed_sweep

    p = GearboxParams.paper().balanced().at_load(5.0)
    p = p.replace(mesh_damping_factor=1e-6, bearing_damping=1800.0, coupling_damping=0.5)
    pb = math.pi * p.module * math.cos(math.radians(p.pressure_angle_deg))
    te = TipRelief.for_params(p, 0.1e-6, 0.8 * pb, 1.6)
    rows = speed_sweep(p, [8400.0, 8600.0], 1.6, 50e-6, te, settle=300, measure=50)
    up = {r["mesh_frequency"]: r for r in rows if r["direction"] == "up"}
    down = {r["mesh_frequency"]: r for r in rows if r["direction"] == "down"}
    assert up[8400.0]["impacts_per_mesh"] == 0.0 and up[8400.0]["gap_fraction"] == 0.0
    assert up[8600.0]["impacts_per_mesh"] == pytest.approx(1.0, abs=0.05)
    assert down[8400.0]["impacts_per_mesh"] == pytest.approx(1.0, abs=0.05)
    assert down[8400.0]["dynamic_factor"] > 1.5 * up[8400.0]["dynamic_factor"]

"""Potential-energy mesh stiffness from the geometry, and pinion tooth faults."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad

from gear_env import GearboxParams, simulate
from gear_env.model.geometry import equal_addenda
from gear_env.stiffness.iso6336 import iso_6336_stiffness
from gear_env.stiffness.potential_energy import (
    ToothProfile,
    hertz_stiffness,
    pair_compliance,
    potential_energy_mesh,
    tooth_compliance,
)
from gear_env.stiffness.registry import RootCrack, Spall, fault_from_dict, mesh_stiffness_model

#: Checks of the physics against closed forms, conservation laws or independent solvers.
pytestmark = pytest.mark.physics

E, NU, WIDTH = 2.068e11, 0.3, 0.016


@pytest.fixture(scope="module")
def params() -> GearboxParams:
    return GearboxParams.paper().balanced()


@pytest.fixture(scope="module")
def healthy(params):
    return potential_energy_mesh(params)


def test_hertz_term_equals_closed_form(params):
    # Yang and Lin (1987): k_h = pi E L / (4 (1 - nu^2)); by hand for E = 206.8 GPa,
    # nu = 0.3, L = 16 mm: pi 2.068e11 0.016 / 3.64 = 2.85574e9 N/m.
    assert hertz_stiffness(E, NU, WIDTH) == pytest.approx(2.855742e9, rel=1e-6)
    comp = pair_compliance(params, np.linspace(0.0, 1.6, 7))
    np.testing.assert_allclose(
        1.0 / comp.hertz, math.pi * E * WIDTH / (4 * (1 - NU**2)), rtol=1e-14
    )


@pytest.mark.parametrize("tau", [0.15, 0.3, 0.364, 0.5])
def test_tooth_energies_match_tians_angle_integrals(tau):
    # Independent formulation: Tian (2004) writes the bending, shear and axial energies
    # of a tooth whose root is on the base circle as integrals over the involute angle;
    # integrated here by adaptive quadrature, against the project's Gauss rule along the
    # centre line. Agreement to rounding checks the profile, the load angle and the
    # moment arm.
    n, m, alpha = 19, 3.175e-3, math.radians(20.0)
    r = m * n / 2
    rb = r * math.cos(alpha)
    profile = ToothProfile(n, m, alpha, 1.0, (r - rb) / m, 0.0125, root="radial")
    a2 = profile.base_half_angle
    a1 = tau - a2  # load angle

    def s(a):
        return math.sin(a) + (a2 - a) * math.cos(a)

    def bending(a):
        arm = 1 + math.cos(a1) * ((a2 - a) * math.sin(a) - math.cos(a))
        return 3 * arm**2 * (a2 - a) * math.cos(a) / (2 * E * WIDTH * s(a) ** 3)

    def shear(a):
        return 1.2 * (1 + NU) * (a2 - a) * math.cos(a) * math.cos(a1) ** 2 / (E * WIDTH * s(a))

    def axial(a):
        return (a2 - a) * math.cos(a) * math.sin(a1) ** 2 / (2 * E * WIDTH * s(a))

    got = tooth_compliance(profile, tau, E, NU, WIDTH)
    for name, fn in (("bending", bending), ("shear", shear), ("axial", axial)):
        ref = quad(fn, -a1, a2, epsabs=0.0, epsrel=1e-12)[0]
        assert got[name][0] == pytest.approx(ref, rel=1e-10), name


def test_single_pair_stiffness_is_lowest_near_the_tips(params, healthy):
    eps = healthy.contact_ratio
    u = np.linspace(0.0, eps, 401)
    comp = pair_compliance(params, u)
    tooth = comp.bending + comp.shear + comp.axial + comp.foundation
    # Pinion tooth: softest with the load at its tip (end of contact, u = eps); the gear
    # tooth at its tip (start of contact, u = 0).
    assert np.argmax(tooth[0]) == u.size - 1 and np.all(np.diff(tooth[0]) > 0)
    assert np.argmax(tooth[1]) == 0 and np.all(np.diff(tooth[1]) < 0)
    k = comp.stiffness
    assert np.argmin(k) in (0, u.size - 1)
    assert k[[0, -1]].max() < 0.8 * k.max()


def test_iso_6336_method_b_by_hand(params):
    # ISO 6336-1:2006 Method B for the paper's pair (19/48, h_fP = 1.25 m, 20 deg):
    # q' = 0.04723 + 0.15551/19 + 0.25791/48 = 0.060784 mm um/N; c' = 0.8 (1 + 0.5 (1.2 -
    # 1.25)) / q' = 12.831 N/(mm um); c_gamma = c' (0.75 eps + 0.25) = 19.045 N/(mm um);
    # times the 16 mm face: 2.053e8 and 3.047e8 N/m.
    iso = iso_6336_stiffness(params)
    assert iso.single == pytest.approx(12.831 * 16e6, rel=1e-4)
    assert iso.mesh == pytest.approx(19.045 * 16e6, rel=1e-4)


def test_the_seed_pair_beside_iso_6336(params, healthy):
    """The generated root puts the paper's pair at 0.99 of ISO 6336-1 Method B (mean and
    single pair); the radial flank of the old model at 0.82 and 0.83."""
    iso = iso_6336_stiffness(params)
    u = np.linspace(0.0, healthy.contact_ratio, 1001)
    single = pair_compliance(params, u).stiffness.max()
    assert healthy.mean / iso.mesh == pytest.approx(0.988, abs=0.002)
    assert single / iso.single == pytest.approx(0.991, abs=0.002)
    old = potential_energy_mesh(params, root="radial")
    assert old.mean / iso.mesh == pytest.approx(0.815, abs=0.002)
    levels = healthy.zone_means()
    assert levels[1] < healthy.mean < levels[2]
    # the mean is the phase-weighted mean of the two levels
    frac = healthy.contact_ratio - 1.0
    assert frac * levels[2] + (1 - frac) * levels[1] == pytest.approx(healthy.mean, rel=1e-12)


#: Pinion teeth and gear ratios of the ISO comparison: z1 17..100, u 1..5.
ISO_PINIONS = (17, 20, 25, 35, 50, 75, 100)
ISO_RATIOS = (1.0, 1.5, 2.0, 3.0, 5.0)


def test_iso_6336_method_b_over_a_range_of_designs():
    """Single-pair maximum and mean mesh stiffness against ISO 6336-1 Method B, z1 from 17
    to 100 and ratios 1 to 5, the paper's module, face width and rack, and the paper's body
    proportions (bores at r_f / 2.10 and r_f / 3.61, so that the foundation term sees the
    bodies of the paper's pair).

    Accepted band 0.80 to 1.15 of Method B. Why that wide: potential-energy models are
    reported within about 5-10 % of finite elements, and Method B is itself an
    approximation with one theoretical-to-measured factor C_M = 0.8 for every design and a
    q' linear in 1/z1 and 1/z2; the model's deviation from it is systematic in the pinion
    size (above ISO for small pinions at low ratios, 1.10 at 17/17; below for large ones,
    0.81 at 100/200), not scatter. Gears past the foundation fit's range (theta_f < 0.01
    rad: more than 301 teeth here) are refused, and are checked to be.
    """
    base = GearboxParams.paper()
    m = base.module
    hf = (
        (m * 19 / 2 - 1.25 * m) / base.pinion_bore_radius,
        (m * 48 / 2 - 1.25 * m) / base.gear_bore_radius,
    )
    ratios = []
    refused = 0
    for z1, u in itertools.product(ISO_PINIONS, ISO_RATIOS):
        z2 = round(u * z1)
        bores = [(m * z / 2 - 1.25 * m) / h for z, h in zip((z1, z2), hf, strict=True)]
        p = base.replace(
            pinion_teeth=z1, gear_teeth=z2, pinion_bore_radius=bores[0], gear_bore_radius=bores[1]
        )
        if z2 > 301:
            with pytest.raises(ValueError, match="outside the range where the fillet-foundation"):
                potential_energy_mesh(p)
            refused += 1
            continue
        k = potential_energy_mesh(p)
        iso = iso_6336_stiffness(p)
        single = pair_compliance(p, np.linspace(0.0, k.contact_ratio, 201)).stiffness.max()
        ratios.append((single / iso.single, k.mean / iso.mesh))
    ratios = np.array(ratios)
    assert refused == 2 and len(ratios) == 33
    assert ratios.min() > 0.80 and ratios.max() < 1.15
    # single and mean track each other: the model's shape along the path is ISO's
    np.testing.assert_allclose(ratios[:, 0], ratios[:, 1], atol=0.025)


def test_the_tooth_terms_tend_to_the_straight_sided_rack_tooth():
    """A gear of 10^5 teeth has an involute that is a straight line to 1e-5 over its
    tooth: its bending, shear and axial compliances at the pitch point must be those of
    a trapezoidal cantilever with flanks at the pressure angle, loaded at the pitch line
    at the pressure angle (an independent geometry, integrated by adaptive quadrature).
    With h_f = 1.25 the big gear's root circle is above its base circle, so the tooth is
    involute from the root up (no fillet: root="radial")."""
    from scipy.integrate import quad

    n, m, alpha = 10**5, 3.175e-3, math.radians(20.0)
    profile = ToothProfile(n, m, alpha, 1.0, 1.25, 1.0, root="radial")
    got = tooth_compliance(profile, math.tan(alpha), E, NU, WIDTH)
    y_c, h_c = 1.25 * m, math.pi * m / 4  # pitch line above the root line; half thickness

    def t(y):  # thickness at height y above the root line
        return 2 * (h_c + (y_c - y) * math.tan(alpha))

    cb, sb = math.cos(alpha), math.sin(alpha)
    g = E / (2 * (1 + NU))
    bend = quad(lambda y: 12 * ((y_c - y) * cb - h_c * sb) ** 2 / (E * WIDTH * t(y) ** 3), 0, y_c)
    shear = quad(lambda y: 1.2 * cb**2 / (g * WIDTH * t(y)), 0, y_c)
    axial = quad(lambda y: sb**2 / (E * WIDTH * t(y)), 0, y_c)
    for name, ref in (("bending", bend), ("shear", shear), ("axial", axial)):
        assert got[name][0] == pytest.approx(ref[0], rel=1e-4), name


def test_fillet_integrals_against_adaptive_quadrature(params):
    """The graded Gauss rule along the generated fillet and the involute against scipy's
    adaptive quadrature of the same bending integrand (1e-10)."""
    from scipy.integrate import quad

    pinion = ToothProfile(19, params.module, params.pressure_angle, 1.0, 1.25, 0.0125)
    tau_c = 0.45
    got = tooth_compliance(pinion, tau_c, E, NU, WIDTH)["bending"][0]
    x_root, _ = pinion.root_section
    x_c, h_c, _ = pinion.involute(tau_c)
    beta = tau_c - pinion.base_half_angle
    arm = (x_c - x_root) * math.cos(beta) - h_c * math.sin(beta)

    def integrand(kind):
        def f(s):
            x, h, dx = (float(v) for v in pinion.segment(kind)(s))
            lever = arm - (x - x_root) * math.cos(beta)
            return 12 * lever**2 / (E * WIDTH * (2 * h) ** 3) * dx

        return f

    fillet = quad(integrand("fillet"), math.pi / 2, pinion.generated.form_gamma, epsrel=1e-13)
    flank = quad(integrand("involute"), pinion.involute_start, tau_c, epsrel=1e-13)
    assert got == pytest.approx(fillet[0] + flank[0], rel=1e-10)


def test_the_crack_starts_at_the_30_degree_tangent_of_the_fillet(params):
    pinion = ToothProfile(19, params.module, params.pressure_angle, 1.0, 1.25, 0.0125)
    x, h = pinion.critical_section
    gamma = np.linspace(pinion.generated.form_gamma, math.pi / 2, 20001)
    fx, fh, dx = pinion.fillet(gamma)
    i = np.argmin(np.hypot(fx - x, fh - h))
    dh = pinion.generated.fillet(gamma[i])[2]
    assert math.degrees(math.atan2(abs(float(dh)), abs(float(dx[i])))) == pytest.approx(
        30, abs=0.01
    )
    assert pinion.root_section[1] > h > pinion.involute(pinion.involute_start)[1]
    # The radial flank keeps the crack at its root section (the model of release 0.1).
    radial = ToothProfile(19, params.module, params.pressure_angle, 1.0, 1.25, 0.0125, "radial")
    assert radial.critical_section == radial.root_section


def iso_6336_3_critical_section(teeth, alpha, hfp=1.25, rho=0.38):
    """ISO 6336-3:2006 (Method B, external gears), a rack-generated tooth without shift,
    in modules: s_Fn / m and rho_F / m from E = pi/4 - h_fP tan(alpha) - (1 - sin alpha)
    rho_fP / cos(alpha), G = rho_fP - h_fP, H = 2/z (pi/2 - E) - pi/3 and the fixed point
    theta = 2G/z tan(theta) - H (from pi/6): s_Fn = z sin(pi/3 - theta) + sqrt(3)
    (G/cos(theta) - rho_fP), rho_F = rho_fP + 2 G^2 / (cos(theta) (z cos^2(theta) - 2G))."""
    e = math.pi / 4 - hfp * math.tan(alpha) - (1 - math.sin(alpha)) * rho / math.cos(alpha)
    g = rho - hfp
    big_h = 2 / teeth * (math.pi / 2 - e) - math.pi / 3
    theta = math.pi / 6
    for _ in range(100):
        theta = 2 * g / teeth * math.tan(theta) - big_h
    s_fn = teeth * math.sin(math.pi / 3 - theta) + math.sqrt(3) * (g / math.cos(theta) - rho)
    rho_f = rho + 2 * g**2 / (math.cos(theta) * (teeth * math.cos(theta) ** 2 - 2 * g))
    return s_fn, rho_f


@pytest.mark.parametrize("teeth", [17, 19, 25, 48, 100])
def test_critical_section_is_iso_6336_3s(params, teeth):
    """ISO 6336-3's closed forms for the critical section of a rack-generated tooth,
    independent of the trochoid computed here: its chord s_Fn (to 1e-13) and the
    fillet's radius of curvature rho_F there (from the fillet's derivatives, 1e-8).
    Agreement to rounding checks the fillet curve, its tangent and its curvature."""
    from gear_env.stiffness.tooth_strength import fillet_curvature_radius

    s_fn, rho_f = iso_6336_3_critical_section(teeth, params.pressure_angle)
    pinion = ToothProfile(teeth, params.module, params.pressure_angle, 1.0, 1.25, 0.0125)
    assert 2 * pinion.critical_section[1] / params.module == pytest.approx(s_fn, rel=1e-13)
    got = fillet_curvature_radius(pinion, pinion.critical_gamma) / params.module
    assert got == pytest.approx(rho_f, rel=1e-8)


def test_bodies_outside_the_model_are_refused(params):
    with pytest.raises(ValueError, match=r"thin gear rim.*gear_bore_radius 70\.000 mm"):
        potential_energy_mesh(params.replace(gear_bore_radius=0.070))
    with pytest.raises(ValueError, match=r"pinion_bore_radius >= 3\.74 mm"):
        potential_energy_mesh(params.replace(pinion_bore_radius=0.003))
    with pytest.raises(ValueError, match="root must be one of generated, radial"):
        potential_energy_mesh(params, root="fillet")


def test_the_old_model_is_one_argument_away(params):
    old = potential_energy_mesh(params, root="radial")
    assert (f"{old.mean:.4g}", f"{old.k_min:.4g}", f"{old.k_max:.4g}") == (
        "2.484e+08",
        "1.668e+08",
        "2.963e+08",
    )
    assert mesh_stiffness_model(params, None, "potential_energy_radial") is old
    assert mesh_stiffness_model(params, None, "potential_energy") is potential_energy_mesh(params)
    import gymnasium as gym

    import gear_env.envs  # noqa: F401

    for env_id in ("SpurGearFault-v0", "SpurGearDesign-v0"):
        assert gym.spec(env_id).kwargs["mesh"] == "potential_energy_radial"


def test_the_model_is_a_mesh_model(params, healthy):
    eps = healthy.contact_ratio
    assert eps == pytest.approx(1.6456, abs=1e-4)
    assert healthy.period == 1
    # Two pairs on [0, eps - 1), one on [eps - 1, 1): the double-contact zone is stiffer.
    assert healthy.at_phase(0.3) > healthy.at_phase(0.8)
    # integral is the antiderivative of at_phase: a dense trapezoid rule (its error at
    # the jumps is ~h x jump, 1e-7 of the integral here) and central differences.
    for x in (0.2, 0.9, 2.7):
        grid = np.linspace(0.0, x, 2**20 + 1)
        ref = np.trapezoid(healthy.at_phase(grid), grid)
        assert float(healthy.integral(x)) == pytest.approx(ref, rel=1e-6)
    mid = np.array([0.1234, 0.5678, 1.9])
    h = 1e-6
    slope = (healthy.integral(mid + h) - healthy.integral(mid - h)) / (2 * h)
    np.testing.assert_allclose(slope, healthy.at_phase(mid), rtol=1e-7)
    # Exact Fourier coefficients against the cell averages of a fine grid, each
    # integrated exactly against e^(-i w x) (error O(w^2 h^2) of the variation in a cell).
    n = 2**16
    x = np.arange(n + 1) / n
    avg = healthy.average(x[:-1], x[1:])
    w = 2 * np.pi * np.arange(1, 6)[:, None]
    c = 2 * (avg * (np.exp(-1j * w * x[1:]) - np.exp(-1j * w * x[:-1])) / (-1j * w)).sum(1)
    a, b = healthy.fourier_coefficients(5)
    np.testing.assert_allclose(a, c.real, rtol=0, atol=1e-7 * healthy.mean)
    np.testing.assert_allclose(b, -c.imag, rtol=0, atol=1e-7 * healthy.mean)
    k_lo, k_hi = healthy.extremes()
    dense = healthy.at_phase(np.linspace(0, 1, 20001, endpoint=False))
    assert k_lo <= dense.min() and dense.max() <= k_hi
    assert mesh_stiffness_model(params, eps, "potential_energy") is healthy


def test_interpolation_error_of_the_curve(params):
    # 256 nodes per base pitch against 4096: the linear interpolation of the smooth
    # single-pair curve is O(h^2); its error on k is about 2e-6 of the mean.
    fine = potential_energy_mesh(params, nodes_per_pitch=4096)
    default = potential_energy_mesh(params)
    phases = np.linspace(0.0, 1.0, 5001, endpoint=False)
    err = np.abs(default.at_phase(phases) - fine.at_phase(phases)).max() / fine.mean
    assert err < 5e-6


@pytest.mark.parametrize(
    "fault", [RootCrack(0.0), RootCrack(0.0, 30.0), Spall(0.0, 4e-3), Spall(2e-3, 0.0)]
)
def test_zero_size_fault_is_the_healthy_mesh(params, healthy, fault):
    model = potential_energy_mesh(params, fault)
    assert model.period == 1
    np.testing.assert_array_equal(model.breaks, healthy.breaks)
    np.testing.assert_array_equal(model.start_values, healthy.start_values)
    np.testing.assert_array_equal(model.end_values, healthy.end_values)


def test_stiffness_falls_monotonically_with_crack_depth(params, healthy):
    eps = healthy.contact_ratio
    u = np.linspace(0.0, eps, 301)
    depths = np.linspace(0.0, 3.0e-3, 7)
    pairs = [pair_compliance(params, u, RootCrack(q)).stiffness for q in depths]
    for a, b in itertools.pairwise(pairs):
        assert np.all(b < a)
    means = [potential_energy_mesh(params, RootCrack(q)).mean for q in depths]
    assert np.all(np.diff(means) < 0)
    # Only tooth 0's mesh cycles change: phases in [ceil(eps), N1) carry healthy pairs.
    cracked = potential_energy_mesh(params, RootCrack(2e-3))
    assert cracked.period == params.pinion_teeth
    phases = np.linspace(3.0, 18.0, 997)
    np.testing.assert_allclose(cracked.at_phase(phases), healthy.at_phase(phases), rtol=1e-12)
    assert cracked.at_phase(0.9) < 0.97 * healthy.at_phase(0.9)


def test_spall_lowers_the_hertzian_term_on_its_extent(params, healthy):
    spall = Spall(length=2e-3, width=4e-3)
    model = potential_energy_mesh(params, spall)
    assert model.period == params.pinion_teeth
    phases = np.linspace(0.0, 19.0, 19 * 400, endpoint=False)
    ratio = model.at_phase(phases) / healthy.at_phase(phases)
    lowered = ratio < 1 - 1e-9
    # Elsewhere equal, up to the interpolation (the spall edges are extra nodes).
    assert 0 < lowered[ratio < 1 - 1e-4].size and np.all(ratio <= 1 + 5e-6)
    assert 0 < (ratio < 1 - 1e-4).mean() < 0.05
    lowered = ratio < 1 - 1e-4
    # The pinion pitch point is on the path where the spall is centred by default.
    from gear_env.stiffness.potential_energy import spall_positions

    lo, hi = spall_positions(params, spall)
    assert lo < float(np.mean(phases[lowered])) < hi


@pytest.mark.parametrize(
    ("fault", "match"),
    [
        (RootCrack(5e-3, 90.0), "reaches the tooth centre line"),
        (Spall(1e-3, 0.016), "must be below the face width"),
        (Spall(20e-3, 1e-3), "must lie on the active pinion flank"),
        (Spall(1e-3, 1e-3, centre_radius=0.02), "above the base radius"),
    ],
)
def test_faults_that_do_not_fit_are_refused(params, fault, match):
    with pytest.raises(ValueError, match=match):
        potential_energy_mesh(params, fault)


def test_bad_fault_fields_and_mesh_combinations(params):
    with pytest.raises(ValueError, match="crack depth"):
        RootCrack(-1e-3)
    with pytest.raises(ValueError, match="angle_deg"):
        RootCrack(1e-3, 0.0)
    with pytest.raises(ValueError, match="spall width"):
        Spall(1e-3, float("nan"))
    with pytest.raises(ValueError, match="fault kind"):
        fault_from_dict({"kind": "pit", "depth": 1.0})
    assert fault_from_dict({"kind": "crack", "depth": 1e-3}) == RootCrack(1e-3)
    with pytest.raises(ValueError, match="needs mesh='potential_energy'"):
        mesh_stiffness_model(params, 1.6456, "rectangular", fault=RootCrack(1e-3))
    # One meaning of a contact ratio: the teeth that have it (equal addenda) ...
    other = mesh_stiffness_model(params, 1.8, "potential_energy")
    assert other.contact_ratio == pytest.approx(1.8, abs=1e-9)
    assert other == potential_energy_mesh(equal_addenda(params, 1.8))
    # ... and the params' own teeth within 1e-4 of their contact ratio.
    own = potential_energy_mesh(params)
    assert mesh_stiffness_model(params, round(own.contact_ratio, 4), "potential_energy") is own
    assert mesh_stiffness_model(params, None, "potential_energy") is own
    with pytest.raises(ValueError, match="gear_bore_radius"):
        potential_energy_mesh(params.replace(gear_bore_radius=0.08))
    with pytest.raises(ValueError, match="infeasible gear geometry"):
        potential_energy_mesh(
            params.replace(pinion_addendum_coefficient=1.3, gear_addendum_coefficient=1.3)
        )


def test_sampling_error_of_the_exact_simulator_is_bounded(params):
    # The exact simulator holds the piece mean of k over substeps sub-intervals per
    # sample: a second-order rule. Against a 256-substep reference the error must fall
    # about fourfold per doubling and stay below 4e-4 / substeps^2 of the y1 peak-to-peak
    # (the constant measured for this gearbox is 3.8e-4).
    kw = dict(mesh="potential_energy", initial_state="periodic", duration=0.01)
    ref = simulate(params, substeps=256, **kw)
    ptp = np.ptp(ref.y1)
    errors = {}
    for s in (2, 4, 8):
        sim = simulate(params, substeps=s, **kw)
        errors[s] = np.abs(sim.y1 - ref.y1).max() / ptp
        assert errors[s] < 4e-4 / s**2
    assert 3.0 < errors[2] / errors[4] < 5.0 and 3.0 < errors[4] / errors[8] < 5.0
    default = simulate(params, **kw)
    assert default.solver_options["substeps"] == 8
    assert np.abs(default.y1 - ref.y1).max() / ptp < 4e-4 / 64


def test_exact_simulator_agrees_with_radau_on_the_smooth_mesh(params):
    # Independent solver: scipy's Radau evaluates k(t) itself at every stage.
    kw = dict(mesh="potential_energy", duration=0.0035)
    ref = simulate(params, substeps=256, initial_state="periodic", **kw)
    radau = simulate(params, method="radau", rtol=1e-10, initial_state=ref.states[0], **kw)
    assert np.abs(radau.y1 - ref.y1).max() < 1e-7 * np.ptp(ref.y1)


def _line(sim, frequency):
    return float(sim.amplitude_at(frequency)[0])


def test_cracked_tooth_run_has_shaft_sidebands(params):
    f_m = params.mesh_frequency
    f_s = params.input_shaft_frequency
    kw = dict(mesh="potential_energy", initial_state="periodic", duration=10 / f_s)
    cracked = simulate(params, fault=RootCrack(2e-3), **kw)
    healthy = simulate(params, **kw)
    assert cracked.steady.sum() == 10 * 19 * 64  # whole pinion revolutions
    for h in (1, 2):
        line = _line(cracked, h * f_m)
        for side in (h * f_m - f_s, h * f_m + f_s):
            assert _line(cracked, side) > 1e-3 * line
            assert _line(healthy, side) < 1e-9 * _line(healthy, h * f_m)
    # amplitude_at against numpy's FFT: the window is 10 revolutions, bins of f_s / 10.
    x = cracked.y1[cracked.steady]
    spectrum = 2 * np.abs(np.fft.rfft(x - x.mean())) / x.size
    for f in (f_s, f_m - f_s, f_m + f_s, 2 * f_m):
        assert _line(cracked, f) == pytest.approx(spectrum[round(f / (f_s / 10))], rel=1e-9)
    # And the shaft rate itself (the once-per-revolution stiffness drop).
    assert _line(cracked, f_s) > 1e3 * _line(healthy, f_s)
    f, _p = cracked.psd()
    assert f[1] == pytest.approx(f_s / 10)  # 16 revolutions per segment, capped at the 10


def test_equal_pieces_share_one_level_and_one_map(params):
    from gear_env.dynamics.propagation import _share_levels, period_maps
    from gear_env.model.gearbox import GearboxModel

    levels = np.array([2.0e8, 2.0e8 * (1 + 1e-13), 2.0e8 * (1 + 1e-9), 1.0e8])
    shared = _share_levels(levels)
    assert shared[1] == shared[0] and shared[2] != shared[0] and shared[3] == 1.0e8
    np.testing.assert_allclose(shared, levels, rtol=1e-11, atol=0)
    # The healthy mesh periods of a cracked pinion repeat: far fewer distinct levels
    # than pieces.
    mesh = potential_energy_mesh(params, RootCrack(2e-3))
    maps = period_maps(GearboxModel(params), mesh, 570.0, 32, 8)
    assert maps.levels.size >= 19 * 32 * 8  # and the switching phases
    assert np.unique(maps.levels).size < 0.2 * maps.levels.size


def test_curve_is_built_once_per_geometry_and_scaled_with_youngs_modulus():
    """The cache keys on the teeth and material only; another Young's modulus scales the
    reference curve, equal to building it afresh (every compliance is 1/E)."""
    from gear_env.stiffness.faults import RootCrack
    from gear_env.stiffness.potential_energy import (
        DEFAULT_NODES_PER_PITCH,
        _build,
        potential_energy_mesh,
    )

    base = GearboxParams.paper()
    other = base.replace(youngs_modulus=base.youngs_modulus * 0.9, motor_torque=5.0)
    for fault in (None, RootCrack(2e-3)):
        scaled = potential_energy_mesh(other, fault)
        direct = _build(other, fault, DEFAULT_NODES_PER_PITCH, "generated")
        np.testing.assert_allclose(scaled.start_values, direct.start_values, rtol=1e-12)
        np.testing.assert_allclose(scaled.end_values, direct.end_values, rtol=1e-12)
        assert scaled.k_min == pytest.approx(direct.k_min, rel=1e-12)
        np.testing.assert_array_equal(scaled.breaks, direct.breaks)
    # torques, speed and damping do not enter: the same cached curve
    a = potential_energy_mesh(base)
    b = potential_energy_mesh(base.replace(mesh_frequency=833.0, bearing_damping=1.0e5))
    assert a is b


def test_profile_shift_in_the_tooth_profiles_and_iso(params):
    """A V-zero shift reaches both teeth as the generated tooth form has it (root and tip
    circles, psi_b), and ISO's q' takes its x terms (by hand: C4 x1 + C5 x1/z1 + C6 x2 +
    C7 x2/z2 + C8 x1^2 + C9 x2^2); unshifted, the model's numbers are unchanged."""
    from gear_env.model.tooth_form import generated_teeth
    from gear_env.stiffness.iso6336 import ISO_C1, ISO_C2, ISO_C3
    from gear_env.stiffness.potential_energy import tooth_profiles

    x = 0.4
    p = params.replace(profile_shift=x)
    for profile, tooth in zip(tooth_profiles(p), generated_teeth(p), strict=True):
        assert profile.root_radius == pytest.approx(tooth.root_radius, rel=1e-15)
        assert profile.base_half_angle == pytest.approx(tooth.base_half_angle, rel=1e-15)
        assert profile.form_radius == tooth.form_radius
    z1, z2 = p.pinion_teeth, p.gear_teeth
    q = ISO_C1 + ISO_C2 / z1 + ISO_C3 / z2
    q += -0.00635 * x - 0.11654 * x / z1 + 0.00193 * x + 0.24188 * x / z2
    q += 0.00529 * x**2 + 0.00182 * x**2
    c_b = 1 + 0.5 * (1.2 - 1.25)
    want = 0.8 * c_b / q * p.face_width * 1e9
    assert iso_6336_stiffness(p).single == pytest.approx(want, rel=1e-12)
    assert potential_energy_mesh(p).mean != potential_energy_mesh(params).mean

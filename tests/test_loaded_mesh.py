"""The mesh stiffness at the operating load (mesh="potential_energy_wb") against
independent quadrature, closed forms and its own load sharing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from gear_env import GearboxParams
from gear_env.stiffness.loaded_mesh import (
    loaded_pair_compliance,
    loaded_potential_energy_mesh,
    mesh_force,
)
from gear_env.stiffness.local_contact import contact_half_width, weber_banaschek
from gear_env.stiffness.potential_energy import (
    SHEAR_FACTOR,
    centre_line_roll,
    path_of_contact,
    potential_energy_mesh,
    tooth_compliance,
    tooth_profiles,
)
from gear_env.stiffness.registry import RootCrack, Spall, mesh_stiffness_model
from gear_env.support.validation import InputError

pytestmark = pytest.mark.physics


@pytest.fixture(scope="module")
def params() -> GearboxParams:
    return GearboxParams.paper()


def _rolls(params: GearboxParams, u: float) -> tuple[float, float]:
    start, pitch, line = path_of_contact(params)
    pinion, gear = tooth_profiles(params)
    d1 = start + u * pitch
    return d1 / pinion.base_radius, (line - d1) / gear.base_radius


def _beam_by_quad(profile, tau_c: float, e: float, nu: float, width: float) -> float:
    """Bending + shear + axial of the unit force at the contact, integrated by scipy's
    adaptive quadrature in x from the root section up to where its line of action
    crosses the centre line (found by Brent's method on the flank's own curves)."""
    g = e / (2 * (1 + nu))
    x_c, h_c, _ = profile.involute(tau_c)
    beta = tau_c - profile.base_half_angle
    cb, sb = math.cos(beta), math.sin(beta)
    x_end = min(x_c - h_c * math.tan(beta), x_c)

    def terms(kind):
        def f(s):
            x, h, dx = (float(v) for v in profile.segment(kind)(s))
            moment = cb * (x_c - x) - sb * h_c
            t = 2 * h
            return (
                12 * moment**2 / (e * t**3) + SHEAR_FACTOR * cb**2 / (g * t) + sb**2 / (e * t)
            ) * dx

        return f

    fillet_lo, fillet_hi = math.pi / 2, profile.generated.form_gamma
    x_form = float(profile.involute(profile.involute_start)[0])
    if x_end >= x_form:
        tau_end = brentq(
            lambda t: float(profile.involute(t)[0]) - x_end, profile.involute_start, tau_c
        )
        total = quad(terms("fillet"), fillet_lo, fillet_hi, epsrel=1e-13, limit=200)[0]
        total += quad(terms("involute"), profile.involute_start, tau_end, epsrel=1e-13)[0]
    else:
        gamma_end = brentq(lambda q: float(profile.fillet(q)[0]) - x_end, fillet_hi, fillet_lo)
        total = quad(terms("fillet"), fillet_lo, gamma_end, epsrel=1e-13, limit=200)[0]
    return total / width


@pytest.mark.parametrize("u", [0.1, 0.8, 1.5, 1.64])
def test_the_beams_reach_the_centre_line(params, u):
    """Both teeth's beam terms against independent adaptive quadrature up to the line of
    action's crossing of the centre line (1e-9; at u = 1.64 the gear's crossing lies on
    its fillet, below the form circle)."""
    e, nu, width = params.youngs_modulus, params.poisson_ratio, params.face_width
    for profile, tau in zip(tooth_profiles(params), _rolls(params, u), strict=True):
        got = tooth_compliance(profile, [tau], e, nu, width, reach="centre_line")
        beam = got["bending"][0] + got["shear"][0] + got["axial"][0]
        assert beam == pytest.approx(_beam_by_quad(profile, tau, e, nu, width), rel=1e-9)
    gear = tooth_profiles(params)[1]
    below = np.isnan(centre_line_roll(gear, [_rolls(params, u)[1]]))[0]
    assert below == (u == 1.64)


def test_the_old_reach_is_unchanged(params):
    """The published model keeps its numbers (the versioning rule): the curve's mean and
    extremes as release 0.3 printed them. To 1e-12 relative, not to the last bit: the
    quadratures' and sums' rounding follows the CPU's vector kernels (k_max differed by
    one ulp, 1.7e-16 relative, on another machine), and 1e-12 is thousands of ulp; a
    change of the model's inputs or terms moves them in proportion (the stiffness is
    proportional to the face width: one part in 10^9 of it moves them by 1e-9)."""
    k = potential_energy_mesh(params)
    printed = (300953882.7830222, 198827239.17770082, 360549500.3645244)
    assert (k.mean, k.k_min, k.k_max) == pytest.approx(printed, rel=1e-12, abs=0)
    assert float(np.sum(k.start_values)) == pytest.approx(77346654002.80246, rel=1e-12, abs=0)
    e, nu, width = params.youngs_modulus, params.poisson_ratio, params.face_width
    pinion = tooth_profiles(params)[0]
    tau = np.linspace(*_rolls(params, 0.0)[:1], 1)
    a = tooth_compliance(pinion, tau, e, nu, width)
    b = tooth_compliance(pinion, tau, e, nu, width, reach="contact")
    assert all(np.array_equal(a[key], b[key]) for key in a)


def test_the_contact_term_is_weber_banaschek_at_the_pairs_load(params):
    """The local term is Weber and Banaschek's half-plane approach to each tooth's centre
    line (depth h_c / cos beta) under the strip of the pair's force; halving the force
    adds ln(2) * 2 / (pi E L) (a ~ sqrt(F) in both teeth's ln(2 h / a))."""
    e, nu, width = params.youngs_modulus, params.poisson_ratio, params.face_width
    u = np.array([0.2, 0.9, 1.4])
    force = mesh_force(params)
    assert force == pytest.approx(params.motor_torque / tooth_profiles(params)[0].base_radius)
    got = loaded_pair_compliance(params, u)
    start, pitch, line = path_of_contact(params)
    d1 = start + u * pitch
    radius = d1 * (line - d1) / line
    depths = []
    for profile, tau in zip(tooth_profiles(params), _rolls(params, u), strict=True):
        _, h_c, _ = profile.involute(tau)
        depths.append(h_c / np.cos(tau - profile.base_half_angle))
    a = contact_half_width(force, radius, e, nu, width)
    want = weber_banaschek(a, tuple(depths), e, nu, width, "stress")
    np.testing.assert_allclose(got.hertz, want, rtol=1e-13)
    half = loaded_pair_compliance(params, u, force=force / 2)
    np.testing.assert_allclose(
        half.hertz - got.hertz, math.log(2) * 2 / (math.pi * e * width), rtol=1e-9
    )
    # Yang and Lin's constant is about five times too stiff (the FE: docs/model.md).
    assert np.all(got.hertz > 4.0 * (4 * (1 - nu**2) / (math.pi * e * width)))


def test_pairs_in_contact_share_the_load_and_approach_alike(params):
    """At a double-contact instant the mesh stiffness is F / delta with the force split so
    that both pairs approach alike, delta = F_i C_i(F_i) (solved here by Brent's method
    on the pair compliances); at a single-contact instant it is the pair's own."""
    k = loaded_potential_energy_mesh(params)
    force = mesh_force(params)
    phase = 0.25  # a node of the curve: pairs at 0.25 and 1.25 base pitches

    def approach(u, f):
        return f * loaded_pair_compliance(params, [u], force=f).total[0]

    f1 = brentq(
        lambda f: approach(0.25, f) - approach(1.25, force - f), 1.0, force - 1.0, xtol=1e-12
    )
    assert k.at_phase(phase) == pytest.approx(force / approach(0.25, f1), rel=1e-10)
    single = loaded_pair_compliance(params, [0.75]).stiffness[0]
    assert k.at_phase(0.75) == pytest.approx(single, rel=1e-10)
    assert 0.3 * force < f1 < 0.7 * force


def test_the_curve_follows_the_load_and_nothing_else(params):
    """The curve is cached per teeth, material and load: a context that changes only the
    inertias gets the same object; a larger torque stiffens the contact (a grows)."""
    k = mesh_stiffness_model(params, None, "potential_energy_wb")
    assert (
        mesh_stiffness_model(
            params.replace(motor_inertia=2 * params.motor_inertia), None, "potential_energy_wb"
        )
        is k
    )
    heavier = loaded_potential_energy_mesh(params.replace(motor_torque=4 * params.motor_torque))
    assert heavier.mean > k.mean
    assert k.describe()["mesh_force"] == pytest.approx(mesh_force(params))
    # Softer than the published model by the contact term's factor of five.
    assert 0.75 < k.mean / potential_energy_mesh(params).mean < 0.85
    wider = mesh_stiffness_model(params, 1.8, "potential_energy_wb")
    assert wider.contact_ratio == pytest.approx(1.8, abs=1e-4)


def test_faults_of_the_loaded_model(params):
    """A zero-size fault is the healthy curve; a root crack lowers it, a spall lowers it on
    its extent only."""
    healthy = loaded_potential_energy_mesh(params)
    assert loaded_potential_energy_mesh(params, RootCrack(depth=0.0)) is healthy
    phases = np.linspace(0.0, 19.0, 19 * 64, endpoint=False)
    cracked = loaded_potential_energy_mesh(params, RootCrack(depth=0.002))
    assert cracked.period == 19
    ratio = cracked.at_phase(phases) / healthy.at_phase(phases)
    assert ratio.min() < 0.97 and ratio.max() < 1 + 1e-9
    spalled = loaded_potential_energy_mesh(params, Spall(length=2e-3, width=4e-3))
    ratio = spalled.at_phase(phases) / healthy.at_phase(phases)
    assert 0 < (ratio < 1 - 1e-4).mean() < 0.05 and ratio.max() < 1 + 1e-6


def test_bad_requests_to_the_loaded_model(params):
    with pytest.raises(InputError, match="motor_torque must be positive"):
        loaded_potential_energy_mesh(params.replace(motor_torque=0.0))
    with pytest.raises(InputError, match="contact position"):
        loaded_pair_compliance(params, [2.0])
    with pytest.raises(InputError, match="force"):
        loaded_pair_compliance(params, [0.5], force=-1.0)
    with pytest.raises(InputError, match="reach"):
        tooth_compliance(tooth_profiles(params)[0], [0.4], 2e11, 0.3, 0.01, reach="tip")


def test_the_tangent_stiffness_is_the_secant_less_the_contacts_log_term(params):
    """d(F C(F))/dF = C(F) - 2 / (pi E L) (a ~ sqrt(F) in both teeth's ln(2 h / a)): the
    stiffness of small vibrations about the operating load, which docs/model.md states
    (2.5-3.3 % above the secant along the seed's path), against central differences."""
    u = np.linspace(0.05, 1.6, 5)
    force = mesh_force(params)
    step = 1e-3 * force

    def approach(f):
        return f * loaded_pair_compliance(params, u, force=f).total

    slope = (approach(force + step) - approach(force - step)) / (2 * step)
    own = loaded_pair_compliance(params, u).total
    s = 2 / (math.pi * params.youngs_modulus * params.face_width)
    np.testing.assert_allclose(slope, own - s, rtol=1e-7)
    assert np.all((1.02 < own / slope) & (own / slope < 1.04))


# ------------------------------------------------------- against the published FE


def test_the_loaded_model_lies_in_the_fe_band_on_every_geometry():
    """The issue's criterion on the published FE reference (gear_env/data, written by
    spurgear fe-validation): on every geometry, the thin rim (r_f / r_bore 1.15, with
    the FE-calibrated factor on its foundation) too, at all nine positions and in the
    mean (pairs in parallel), the model lies between 0.97 x plane-stress FE and 1.03 x
    plane-strain FE; every FE converged to below 1 % from element sizes /1 to /2; the
    old model does not (it is 9-25 % stiffer than plane-strain FE)."""
    from gear_env.study.stiffness_validation import (
        GEOMETRIES,
        load_fe_reference,
        validation_rows,
    )

    rows = validation_rows(load_fe_reference())
    assert [r["name"] for r in rows] == list(GEOMETRIES)
    for r in rows:
        assert r["convergence"] < 0.01
        assert all(s["pe"] > 1.03 * s["fe_strain"] for s in r["single"])
        assert r["in_band"] and r["refused"] is None, r["name"]


def test_the_loaded_model_refuses_a_body_thinner_than_its_calibration(params):
    """Below the FE calibration's thinnest body (r_f / r_bore = 1.1) the loaded model
    refuses, naming the bore; a 100-tooth gear keeps a rim of 1.8 tooth depths there, so
    the backup-ratio check of both models does not decide it."""
    from gear_env.stiffness.loaded_mesh import MIN_BORE_RATIO

    big = params.replace(gear_teeth=100)
    gear = tooth_profiles(big)[1]
    close = big.replace(gear_bore_radius=gear.root_radius / MIN_BORE_RATIO * 1.01)
    for call in (
        lambda: loaded_potential_energy_mesh(close),
        lambda: loaded_pair_compliance(close, [0.5]),
    ):
        with pytest.raises(InputError, match=r"gear r_f / r_bore = 1\.089 is below 1\.1"):
            call()
    ok = big.replace(gear_bore_radius=gear.root_radius / MIN_BORE_RATIO * 0.999)
    assert loaded_potential_energy_mesh(ok).mean > 0
    assert potential_energy_mesh(close).mean > 0  # the published model keeps its range


def test_the_published_fe_reference_is_the_commands_output():
    """The package's FE numbers are the published run's file, byte for byte."""
    from pathlib import Path

    from gear_env.study.stiffness_validation import FE_REFERENCE

    root = Path(__file__).resolve().parents[1]
    published = root / "runs" / "results" / "fe_validation" / "fe_validation.json"
    packaged = root / "gear_env" / "data" / FE_REFERENCE
    assert published.read_bytes() == packaged.read_bytes()

"""The tooth a basic rack generates: involute, trochoid root fillet, undercut, refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_env import GearboxParams
from gear_env.model.geometry import equal_addenda, full_round_tip_radius, geometry
from gear_env.model.tooth_form import (
    BasicRack,
    GeneratedTooth,
    generated_teeth,
    tooth_form_problems,
)
from gear_env.stiffness.potential_energy import potential_energy_mesh

#: Checks of the physics against closed forms, conservation laws or independent solvers.
pytestmark = pytest.mark.physics

M = 25.4e-3 / 8.0
ALPHA = math.radians(20.0)
ISO_A = BasicRack(ALPHA, 1.25, 0.38)


def _involute_point(tooth: GeneratedTooth, radius: float) -> np.ndarray:
    psi = float(tooth.involute_half_angle(radius))
    return np.array([radius * math.sin(psi), radius * math.cos(psi)])


@pytest.mark.parametrize(
    ("teeth", "shift"), [(19, 0.0), (25, 0.0), (48, 0.0), (100, 0.0), (19, 0.3), (30, -0.2)]
)
def test_fillet_meets_the_involute_tangentially(teeth, shift):
    tooth = GeneratedTooth(teeth, M, ISO_A, shift)
    assert tooth.undercut < 0.0 and tooth.form_gamma == ALPHA
    h, y, dh, dy = (float(v) for v in tooth.fillet(tooth.form_gamma))
    radius = math.hypot(h, y)
    assert radius == pytest.approx(tooth.form_radius, rel=1e-15)
    # Same point as the involute of the shifted tooth (its psi_b holds 2 x tan(alpha)/z) ...
    np.testing.assert_allclose([h, y], _involute_point(tooth, radius), rtol=0, atol=1e-12 * M)
    # ... and the same direction (the involute's by central differences in r).
    d = 1e-7 * radius
    t_inv = _involute_point(tooth, radius + d) - _involute_point(tooth, radius - d)
    t_fil = np.array([dh, dy])
    cross = (t_inv[0] * t_fil[1] - t_inv[1] * t_fil[0]) / (
        np.linalg.norm(t_inv) * np.linalg.norm(t_fil)
    )
    assert abs(cross) < 1e-7
    # Closed form of the form circle: the flank's end at depth d_F below the rolling line
    # meets the line of action d_F / sin(alpha) from the pitch point.
    depth = (1.25 - 0.38 * (1.0 - math.sin(ALPHA)) - shift) * M
    roll = tooth.pitch_radius * math.sin(ALPHA) - depth / math.sin(ALPHA)
    assert tooth.form_radius == pytest.approx(math.hypot(tooth.base_radius, roll), rel=1e-13)


@pytest.mark.parametrize("teeth", [12, 19, 48])
def test_the_root_circle_is_the_racks_and_the_fillet_is_tangent_to_it(teeth):
    tooth = GeneratedTooth(teeth, M, ISO_A, 0.1)
    assert tooth.root_radius == pytest.approx(tooth.pitch_radius - (1.25 - 0.1) * M, rel=1e-15)
    g = np.linspace(tooth.form_gamma, math.pi / 2, 2001)
    h, y, _, _ = tooth.fillet(g)
    r = np.hypot(h, y)
    assert r[-1] == pytest.approx(tooth.root_radius, rel=1e-14)
    assert np.all(r[:-1] > tooth.root_radius) and np.all(np.diff(r) < 0)  # rises to the form
    assert np.all(np.diff(y) < 0)  # a function of the station along the centre line
    assert math.atan2(h[-1], y[-1]) == pytest.approx(tooth.root_half_angle, rel=1e-12)
    # Tangent to the root circle where it meets it: the tangent is normal to the radius.
    _, _, dh0, dy0 = tooth.fillet(math.pi / 2)
    assert abs(h[-1] * dh0 + y[-1] * dy0) < 1e-12 * tooth.root_radius * math.hypot(dh0, dy0)


def test_fillet_derivatives_are_the_curves():
    tooth = GeneratedTooth(19, M, ISO_A)
    g = np.linspace(ALPHA + 0.01, math.pi / 2 - 0.01, 9)
    step = 1e-6
    _, _, dh, dy = tooth.fillet(g)
    hp, yp, _, _ = tooth.fillet(g + step)
    hm, ym, _, _ = tooth.fillet(g - step)
    np.testing.assert_allclose(dh, (hp - hm) / (2 * step), rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(dy, (yp - ym) / (2 * step), rtol=1e-7, atol=1e-12)


def test_a_rack_generates_its_own_tip_arc_in_the_limit():
    """As z grows the rolling becomes a translation and the fillet tends to the rack's
    tip circle itself (radius rho m around the tip centre): a closed form of the
    trochoid's limit; the error falls like 1/r."""
    errors = []
    for teeth in (10**4, 10**5, 10**6):
        tooth = GeneratedTooth(teeth, M, ISO_A)
        u_c = math.pi * M / 4 + 0.38 * M / math.cos(ALPHA) + (1.25 - 0.38) * M * math.tan(ALPHA)
        centre = np.array([u_c, tooth.pitch_radius + (0.38 - 1.25) * M])
        h, y, _, _ = tooth.fillet(np.linspace(ALPHA, math.pi / 2, 51))
        dist = np.hypot(h - centre[0], y - centre[1])
        errors.append(np.abs(dist / (0.38 * M) - 1.0).max())
    assert errors[-1] < 2e-5  # 1.37e-5 at a million teeth, tenfold less per decade
    assert 9.0 < errors[0] / errors[1] < 11.0 and 9.0 < errors[1] / errors[2] < 11.0


def test_undercut_sets_in_at_the_closed_form_profile_shift():
    # A rounded rack's straight flank ends h_fP - rho (1 - sin alpha) below its pitch
    # line: no undercut while x >= that - z sin^2(alpha) / 2.
    for teeth in (10, 14, 17):
        x_min = 1.25 - 0.38 * (1.0 - math.sin(ALPHA)) - teeth * math.sin(ALPHA) ** 2 / 2
        assert GeneratedTooth(teeth, M, ISO_A, x_min + 1e-3).undercut < 0.0
        under = GeneratedTooth(teeth, M, ISO_A, x_min - 1e-3)
        assert under.undercut > 0.0
        assert under.undercut == pytest.approx(1e-3 * M, rel=1e-9)
    # An undercut tooth: the fillet cuts into the involute and meets it above where the
    # tip rounding's flank end would (the involute is eaten), crossing it there.
    tooth = GeneratedTooth(12, M, ISO_A)
    assert tooth.undercut > 0.0 and tooth.form_gamma > ALPHA
    h, y, _, _ = tooth.fillet(tooth.form_gamma)
    np.testing.assert_allclose([h, y], _involute_point(tooth, math.hypot(h, y)), atol=1e-12 * M)
    g = np.linspace(tooth.form_gamma + 1e-4, tooth.form_gamma + 0.05, 50)
    h, y, _, _ = tooth.fillet(g)
    r = np.hypot(h, y)
    inside = r >= tooth.base_radius
    assert np.all(np.arctan2(h, y)[inside] < tooth.involute_half_angle(r[inside]))


def test_racks_that_do_not_exist_are_refused():
    assert full_round_tip_radius(ALPHA, 1.25) == pytest.approx(0.4719, abs=1e-4)
    with pytest.raises(ValueError, match=r"full round tip is 0\.4719"):
        BasicRack(ALPHA, 1.25, 0.5)
    with pytest.raises(ValueError, match="pointed"):
        BasicRack(ALPHA, 2.5, 0.1)
    with pytest.raises(ValueError, match="tip_radius"):
        BasicRack(ALPHA, 1.25, 0.0)
    with pytest.raises(ValueError, match="teeth"):
        GeneratedTooth(4, M, ISO_A)
    with pytest.raises(ValueError, match="rack must be a BasicRack"):
        GeneratedTooth(19, M, None)


def test_equal_addenda_keep_the_tip_radius_where_it_fits():
    p = GearboxParams.paper()
    assert equal_addenda(p, 1.8).rack_tip_radius_coefficient == 0.38
    deep = equal_addenda(p, 1.95)  # dedendum 1.468: 0.38 does not fit, the full round does
    assert deep.rack_tip_radius_coefficient == pytest.approx(
        full_round_tip_radius(ALPHA, deep.dedendum_coefficient), rel=1e-15
    )
    assert deep.rack_tip_radius_coefficient < 0.38


def test_contact_off_the_involute_is_refused_and_a_small_undercut_allowed():
    p = GearboxParams.paper()
    assert tooth_form_problems(p) == []
    # The paper's pair: the pinion's start of active profile lies 0.06 mm above its form
    # circle.
    pinion, gear = generated_teeth(p)
    low = geometry(p).lowest_contact_radius
    assert 0.0 < low[0] - pinion.form_radius < 1e-4 and low[1] > gear.form_radius
    # 15/15 teeth are undercut (0.39 mm) below where contact starts: allowed.
    q = p.replace(pinion_teeth=15, gear_teeth=15, pinion_bore_radius=8e-3, gear_bore_radius=8e-3)
    assert generated_teeth(q)[0].undercut > 3e-4 and tooth_form_problems(q) == []
    potential_energy_mesh(q)
    # 14/14: the undercut reaches the active flank (by 1.4 um): refused, both gears named.
    bad = q.replace(pinion_teeth=14, gear_teeth=14)
    problems = tooth_form_problems(bad)
    assert len(problems) == 2 and "undercut of the 14-tooth pinion" in problems[0]
    with pytest.raises(ValueError, match="below its form circle"):
        potential_energy_mesh(bad)
    # The radial flank knows no undercut and takes them (the old model, one argument away).
    potential_energy_mesh(bad, root="radial")
    # Longer teeth of the equal-addenda family: the deeper rack undercuts the 19-tooth
    # pinion into its active flank beyond eps 1.9516.
    with pytest.raises(ValueError, match="undercut of the 19-tooth pinion"):
        potential_energy_mesh(equal_addenda(p, 1.96))
    potential_energy_mesh(equal_addenda(p, 1.96), root="radial")


def test_root_stress_of_the_seed_pair_and_along_the_addendum_sweep():
    """sigma_F0 = F_t / (b m) Y_F Y_S with the load at the highest point of single tooth
    contact. The paper's pinion: 22.5 MPa (Y_F 1.606, Y_S 1.807) under 11.9 N m; the
    stress is proportional to the torque; along the equal-addenda sweep Y_F grows (the
    HPSTC climbs) while Y_S falls (a longer, gentler fillet), and the stress stays within
    2 %: no strength trade-off against the vibration there."""
    from gear_env.stiffness.tooth_strength import root_stress

    p = GearboxParams.paper().balanced()
    pinion, gear = root_stress(p)
    assert gear.stress < pinion.stress  # the 48-tooth gear is the stronger
    assert pinion.stress == pytest.approx(22.5e6, rel=2e-3)
    ft = p.motor_torque / p.pitch_radius_pinion
    assert pinion.stress == pytest.approx(
        ft / (p.face_width * M) * pinion.form_factor * pinion.stress_correction, rel=1e-12
    )
    double = root_stress(p.at_load(2 * p.load_torque))
    assert double[0].stress == pytest.approx(2 * pinion.stress, rel=1e-12)
    # the pinion's HPSTC: one base pitch from the start of contact, along the line
    g = geometry(p)
    line = g.centre_distance * math.sin(ALPHA)
    reach2 = math.sqrt(g.tip_radius[1] ** 2 - g.base_radius[1] ** 2)
    r_en = math.hypot(g.base_radius[0], line - reach2 + g.base_pitch)
    tau = math.sqrt((r_en / g.base_radius[0]) ** 2 - 1)
    pitch_half = math.pi / (2 * 19) + math.tan(ALPHA) - ALPHA
    assert pinion.load_angle == pytest.approx(tau - pitch_half, rel=1e-12)
    stresses, factors = [], []
    for eps in (1.6456, 1.75, 1.85, 1.95):
        a, _ = root_stress(equal_addenda(p, eps))
        stresses.append(a.stress)
        factors.append((a.form_factor, a.stress_correction))
    assert np.all(np.diff([f[0] for f in factors]) > 0)
    assert np.all(np.diff([f[1] for f in factors]) < 0)
    assert max(stresses) / min(stresses) < 1.02


def test_mesh_loss_factor_is_the_sliding_integral_and_ohlendorfs():
    """H_V against a dense numerical integral of the sliding power over a mesh period
    (equal load sharing), and Ohlendorf's closed form where it holds (each addendum
    contact ratio at most 1); beyond, the closed form is off and the integral is used."""
    from gear_env.model.mesh_losses import (
        addendum_contact_ratios,
        ohlendorf_loss_factor,
        tooth_loss_factor,
    )

    p = GearboxParams.paper()

    def numeric(q, n=400_000):
        e1, e2 = addendum_contact_ratios(q)
        eps = e1 + e2
        phase = (np.arange(n) + 0.5) / n
        total, count = np.zeros(n), np.zeros(n)
        for c in range(-3, 1):
            u = phase - c
            on = (u >= 0) & (u < eps)
            total += np.where(on, np.abs(u - e2), 0.0)
            count += on
        return (
            (1 + q.pinion_teeth / q.gear_teeth)
            * 2
            * math.pi
            / q.pinion_teeth
            * np.mean(total / count)
        )

    for eps in (1.4, 1.6456, 1.8, 1.95):
        q = p if eps == 1.6456 else equal_addenda(p, eps)
        e1, e2 = addendum_contact_ratios(q)
        assert e1 + e2 == pytest.approx(geometry(q).contact_ratio, rel=1e-12)
        assert tooth_loss_factor(q) == pytest.approx(numeric(q), rel=1e-5)
        if max(e1, e2) <= 1.0:
            assert tooth_loss_factor(q) == pytest.approx(ohlendorf_loss_factor(q), rel=1e-12)
        else:
            assert ohlendorf_loss_factor(q) > tooth_loss_factor(q) * 1.001
    # longer teeth slide more
    values = [tooth_loss_factor(equal_addenda(p, e)) for e in (1.3, 1.5, 1.7, 1.9)]
    assert np.all(np.diff(values) > 0)


def test_the_onset_of_undercut_is_modelled():
    # Just past the onset the fillet crosses the involute at the base circle; a design at
    # 17 nm of undercut (found by an agent on SpurGearDesignEfficiency-v0) was refused.
    base = GearboxParams.paper()
    pinion = generated_teeth(equal_addenda(base, 1.8028625292825806))[0]
    assert 0.0 < pinion.undercut < 1e-7
    assert pinion.form_radius == pytest.approx(pinion.base_radius, rel=1e-9)
    for eps in np.linspace(1.8028, 1.8030, 401):  # the onset band, finely
        tooth_form_problems(equal_addenda(base, float(eps)))

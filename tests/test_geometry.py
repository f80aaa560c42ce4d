"""Contact ratio from the addendum, its inverse and the feasibility checks."""

import math

import pytest

from gear_env import addendum_for_contact_ratio, contact_ratio, geometry, geometry_problems
from gear_env.model.geometry import _geometry, _problems

#: Checks of the physics against closed forms, conservation laws or independent solvers.
pytestmark = pytest.mark.physics


def test_standard_addendum_gives_the_papers_contact_ratio(paper):
    # The paper's 1.6456 is the standard full-depth 19/48 pair at 20 degrees.
    assert contact_ratio(paper) == pytest.approx(1.6456, abs=5e-5)


def test_contact_ratio_closed_form(paper):
    m, a = paper.module, math.radians(20)
    r1, r2 = m * 19 / 2, m * 48 / 2
    rb1, rb2 = r1 * math.cos(a), r2 * math.cos(a)
    ra1, ra2 = r1 + m, r2 + m
    path = math.sqrt(ra1**2 - rb1**2) + math.sqrt(ra2**2 - rb2**2) - (r1 + r2) * math.sin(a)
    assert contact_ratio(paper) == pytest.approx(path / (math.pi * m * math.cos(a)), rel=1e-14)


@pytest.mark.parametrize("eps", [1.2, 1.6456, 1.7656, 1.9456])
def test_addendum_inverse_round_trips(paper, eps):
    h = addendum_for_contact_ratio(paper, eps)
    p = paper.replace(pinion_addendum_coefficient=h, gear_addendum_coefficient=h)
    assert contact_ratio(p) == pytest.approx(eps, abs=1e-12)
    assert geometry_problems(p) == []


def test_longer_addendum_means_larger_contact_ratio(paper):
    hs = [addendum_for_contact_ratio(paper, e) for e in (1.3, 1.5, 1.7, 1.9)]
    assert hs == sorted(hs)


def test_paper_ratios_near_two_lose_clearance(paper):
    with pytest.raises(ValueError, match="no clearance"):
        addendum_for_contact_ratio(paper, 2.0056)
    # A deeper dedendum restores the clearance; then it is feasible.
    deep = paper.replace(dedendum_coefficient=1.4)
    h = addendum_for_contact_ratio(deep, 2.0056)
    assert 1.25 < h < 1.4


@pytest.mark.parametrize("eps", [2.0656, 2.1256])
def test_paper_ratios_above_two_hit_tip_interference(paper, eps):
    with pytest.raises(ValueError, match="tip interference"):
        addendum_for_contact_ratio(paper.replace(dedendum_coefficient=2.0), eps)


def test_pointed_tooth_is_reported(paper):
    # Few teeth and a long addendum: the pinion tip closes to a point.
    changes = dict(
        pinion_teeth=12,
        gear_teeth=12,
        pressure_angle_deg=25.0,
        pinion_addendum_coefficient=1.7,
        gear_addendum_coefficient=1.0,
        dedendum_coefficient=2.0,
    )
    g = _geometry(paper.module, 12, 12, math.radians(25.0), 1.7, 1.0, 2.0)
    assert g.tip_thickness[0] <= 0.0
    assert any("pointed pinion tooth" in s for s in _problems(g, math.radians(25.0), 2.0))
    # GearboxParams refuses such teeth with the same words.
    with pytest.raises(ValueError, match="pointed pinion tooth"):
        paper.replace(**changes)
    assert geometry_problems(paper) == []


@pytest.mark.parametrize("bad", [0.9, float("nan"), float("inf"), -1.0])
def test_bad_targets_are_refused(paper, bad):
    with pytest.raises(ValueError, match="contact_ratio must be a finite number >= 1"):
        addendum_for_contact_ratio(paper, bad)


def test_standard_geometry_has_positive_tip_thickness_and_clearance(paper):
    g = geometry(paper)
    assert min(g.tip_thickness) > 0.3 * paper.module
    assert g.clearance == pytest.approx((0.25 * paper.module,) * 2)


# ------------------------------------------------------------ profile shift (V-zero)


@pytest.mark.parametrize("x", [0.2, 0.4])
def test_a_profile_shift_moves_the_circles_and_thickens_the_pinion(paper, x):
    """V-zero shift x1 = x, x2 = -x: the same centre distance and line of action, tip
    radii r + (1 +- x) m, the contact ratio of those tips (closed form), and the tip
    thickness 2 r_a (pi/(2z) + 2 x tan(alpha)/z + inv(alpha) - inv(alpha_a)) equal to
    the generated tooth's involute there (an independent code path)."""
    from gear_env.model.geometry import involute
    from gear_env.model.tooth_form import generated_teeth

    p = paper.replace(profile_shift=x)
    g, g0 = geometry(p), geometry(paper)
    m, alpha = p.module, p.pressure_angle
    assert g.centre_distance == g0.centre_distance
    for i, (z, sign) in enumerate(((p.pinion_teeth, 1), (p.gear_teeth, -1))):
        r = m * z / 2
        assert g.tip_radius[i] == pytest.approx(r + (1 + sign * x) * m, rel=1e-15)
        assert g.root_radius[i] == pytest.approx(r - (1.25 - sign * x) * m, rel=1e-15)
        alpha_a = math.acos(r * math.cos(alpha) / g.tip_radius[i])
        half = math.pi / (2 * z) + 2 * sign * x * math.tan(alpha) / z
        s_a = 2 * g.tip_radius[i] * (half + involute(alpha) - involute(alpha_a))
        assert g.tip_thickness[i] == pytest.approx(s_a, rel=1e-12)
        tooth = generated_teeth(p)[i]
        assert s_a == pytest.approx(
            2 * g.tip_radius[i] * float(tooth.involute_half_angle(g.tip_radius[i])), rel=1e-12
        )
    rb = [m * z / 2 * math.cos(alpha) for z in (p.pinion_teeth, p.gear_teeth)]
    path = sum(math.sqrt(ra**2 - b**2) for ra, b in zip(g.tip_radius, rb, strict=True))
    path -= g.centre_distance * math.sin(alpha)
    assert g.contact_ratio == pytest.approx(path / (math.pi * m * math.cos(alpha)), rel=1e-14)
    assert g.tip_thickness[0] < g0.tip_thickness[0] and g.contact_ratio < g0.contact_ratio


def test_profile_shift_is_checked_and_the_equal_addenda_family_refuses_it(paper):
    from gear_env.model.geometry import equal_addenda, max_contact_ratio
    from gear_env.support.validation import InputError

    with pytest.raises(InputError, match="profile_shift must be in"):
        paper.replace(profile_shift=1.2)
    shifted = paper.replace(profile_shift=0.3)
    for call in (
        lambda: max_contact_ratio(shifted),
        lambda: addendum_for_contact_ratio(shifted, 1.5),
        lambda: equal_addenda(shifted, 1.5),
    ):
        with pytest.raises(InputError, match="unshifted teeth"):
            call()
    assert geometry(paper.replace(profile_shift=0.0)) == geometry(paper)

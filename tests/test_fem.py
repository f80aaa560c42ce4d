"""The finite-element reference (gear_env.stiffness.fem) against closed forms, itself
under refinement, rotation and reciprocity, and beside the potential-energy model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_env import GearboxParams
from gear_env.cli import main
from gear_env.stiffness.fem.comparison import single_pair_positions
from gear_env.stiffness.fem.elasticity import PlaneElasticity, lame_parameters
from gear_env.stiffness.fem.meshing import Refinement, mesh_region
from gear_env.stiffness.fem.outline import GearBody
from gear_env.stiffness.fem.reference import (
    FESettings,
    LoadedBody,
    fe_pair,
    gear_bodies,
    hertz_half_width,
    mesh_force,
)
from gear_env.stiffness.local_contact import weber_banaschek
from gear_env.stiffness.potential_energy import pair_compliance, path_of_contact
from gear_env.support.validation import InputError

pytestmark = pytest.mark.physics

E, NU = 2.0e11, 0.3


def _segment(a, b, n=5):
    return np.linspace(a, b, n)


# ------------------------------------------------------------------ closed forms


def _cantilever_exact(state: str, length: float, c: float, force: float):
    """Timoshenko and Goodier's cantilever (Theory of Elasticity, sec. 21): depth 2c,
    unit thickness, the end x = 0 loaded by a parabolic shear totalling ``force``, the
    exact displacement field given at x = length. Plane strain: E -> E/(1-nu^2),
    nu -> nu/(1-nu)."""
    e, nu = (E, NU) if state == "stress" else (E / (1 - NU**2), NU / (1 - NU))
    inertia, g = 2 * c**3 / 3, e / (2 * (1 + nu))
    p = force

    def field(x, y):
        u = (
            -p * x**2 * y / (2 * e * inertia)
            - nu * p * y**3 / (6 * e * inertia)
            + p * y**3 / (6 * inertia * g)
            + (p * length**2 / (2 * e * inertia) - p * c**2 / (2 * inertia * g)) * y
        )
        v = (
            nu * p * x * y**2 / (2 * e * inertia)
            + p * x**3 / (6 * e * inertia)
            - p * length**2 * x / (2 * e * inertia)
            + p * length**3 / (3 * e * inertia)
        )
        return u, v

    def shear(x, y):  # the traction sigma . n on x = 0 (n = -x): (0, -tau_xy)
        return 0.0 * x, p / (2 * inertia) * (c**2 - y**2)

    return field, shear


@pytest.mark.parametrize("state", ["stress", "strain"])
def test_cantilever_tip_deflection_matches_the_elasticity_solution(state):
    """P2 elements on the cubic field of the exact solution: the tip deflection to 1e-6
    (measured 7e-8 at 16 elements through the depth; the error falls as h^3)."""
    length, c, force = 0.1, 0.01, 1000.0
    field, shear = _cantilever_exact(state, length, c, force)
    loop = [
        np.column_stack([_segment(0, length), np.full(5, -c)]),
        np.column_stack([np.full(5, length), _segment(-c, c)]),
        np.column_stack([_segment(length, 0), np.full(5, c)]),
        np.column_stack([np.zeros(5), _segment(c, 0)]),
        np.column_stack([np.zeros(5), _segment(0, -c)]),
    ]
    mesh = mesh_region(loop, base_size=2 * c / 16).skfem()
    facets = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, facets]].mean(axis=1)
    problem = PlaneElasticity(mesh, E, NU, state, facets[np.abs(mid[0] - length) < 1e-9], field)
    x = problem.solve(problem.surface_traction(facets[np.abs(mid[0]) < 1e-9], shear))
    tip = problem.at_vertex(x, problem.vertex_at(np.array([0.0, 0.0]), 1e-12))
    exact = field(0.0, 0.0)
    assert tip[1] == pytest.approx(exact[1], rel=1e-6)
    assert abs(tip[0]) < 1e-6 * exact[1]


@pytest.mark.parametrize("state", ["stress", "strain"])
def test_hertz_strip_approach_matches_the_half_plane(state):
    """A Hertzian pressure p0 sqrt(1 - x^2/a^2) on a half disc of radius 1e4 a (the arc
    clamped): the surface centre approaches the point at depth d = 10 a by the half
    plane's (p0/E)[(1-nu^2) a asinh(d/a) - nu(1+nu)(d sqrt(a^2+d^2) - d^2)/a] in plane
    strain (the axis stresses of McEwen's solution, integrated; plane stress:
    (1-nu^2) -> 1, nu(1+nu) -> nu). The finite body changes it by about d / R over
    ln(2 d / a), 3e-4, and the mesh by 1e-4: tolerance 1e-3."""
    a, d, p0 = 1e-4, 1e-3, 1e6
    radius = 1e4 * a
    arc = np.linspace(0.0, -math.pi, 65)
    loop = [
        np.array([[-radius, 0.0], [-a, 0.0]]),
        np.array([[-a, 0.0], [0.0, 0.0]]),
        np.array([[0.0, 0.0], [a, 0.0]]),
        np.array([[a, 0.0], [radius, 0.0]]),
        np.column_stack([radius * np.cos(arc), radius * np.sin(arc)]),
    ]
    mesh = mesh_region(
        loop,
        base_size=radius / 8,
        refinements=[Refinement((0.0, 0.0), a / 8, 2 * a, 0.2)],
        embedded=[(0.0, -d)],
    ).skfem()
    facets = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, facets]].mean(axis=1)
    problem = PlaneElasticity(mesh, E, NU, state, facets[mid[1] < -1e-9 * radius])
    strip = facets[(np.abs(mid[1]) < 1e-12) & (np.abs(mid[0]) < a)]
    load = problem.traction(
        strip, lambda x, y: p0 * np.sqrt(np.maximum(1 - x**2 / a**2, 0.0)), np.array([0, -1.0])
    )
    assert -load[problem.components(np.arange(problem.dofs)) == 1].sum() == pytest.approx(
        p0 * math.pi * a / 2, rel=1e-6
    )
    x = problem.solve(load)
    top = problem.at_vertex(x, problem.vertex_at(np.array([0.0, 0.0]), 1e-12))[1]
    deep = problem.at_vertex(x, problem.vertex_at(np.array([0.0, -d]), 1e-12))[1]
    s = d * math.sqrt(a * a + d * d) - d * d
    if state == "strain":
        exact = p0 / E * ((1 - NU**2) * a * math.asinh(d / a) - NU * (1 + NU) * s / a)
    else:
        exact = p0 / E * (a * math.asinh(d / a) - NU * s / a)
    assert deep - top == pytest.approx(exact, rel=1e-3)


def _clamped_beam(length: float, root: float, tip: float) -> float:
    """FE tip deflection per unit load (parabolic end shear) of a plane-stress cantilever
    of half depths ``root`` (clamped end, x = 0) to ``tip`` (loaded end), m/(N/m)."""
    slope = (root - tip) / length
    xs = np.linspace(0.0, length, 5)
    loop = [
        np.column_stack([xs, -(root - slope * xs)]),
        np.column_stack([np.full(5, length), _segment(-tip, 0.0)]),
        np.column_stack([np.full(5, length), _segment(0.0, tip)]),
        np.column_stack([xs[::-1], root - slope * xs[::-1]]),
        np.column_stack([np.zeros(5), _segment(root, -root)]),
    ]
    mesh = mesh_region(loop, base_size=tip / 20).skfem()
    facets = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, facets]].mean(axis=1)
    problem = PlaneElasticity(mesh, E, NU, "stress", facets[np.abs(mid[0]) < 1e-12])
    end = facets[np.abs(mid[0] - length) < 1e-12]
    load = problem.surface_traction(end, lambda x, y: (0 * x, 0.75 / tip**3 * (tip**2 - y**2)))
    x = problem.solve(load)
    return float(problem.at_vertex(x, problem.vertex_at(np.array([length, 0.0]), 1e-12))[1])


def _timoshenko(length: float, root: float, tip: float) -> float:
    """Beam theory of the potential-energy model: int M^2/EI + 1.2 int V^2/GA, per unit
    load and thickness, for a linear half depth from ``root`` to ``tip``."""
    from scipy.integrate import quad

    g = E / (2 * (1 + NU))

    def depth(s):
        return 2 * (root + (tip - root) * s / length)

    bend = quad(lambda s: 12 * (length - s) ** 2 / (E * depth(s) ** 3), 0, length)[0]
    return bend + quad(lambda s: 1.2 / (g * depth(s)), 0, length)[0]


@pytest.mark.parametrize("ratio", [0.5, 2.0, 4.0])
def test_a_clamped_prismatic_cantilever_is_timoshenkos_beam(ratio):
    """Down to a length of half its depth, the fully clamped FE cantilever is within 5 %
    of Timoshenko's PL^3/3EI + 1.2 PL/GA (measured 3.9 %, 1.1 %, 0.5 %: the clamp's
    restraint of warping): the beam part of the tooth is not soft for that reason."""
    c = 2.5e-3
    fe = _clamped_beam(ratio * 2 * c, c, c)
    assert fe < _timoshenko(ratio * 2 * c, c, c) < 1.05 * fe


def test_a_tapered_cantilever_is_softer_in_beam_theory_by_under_ten_percent():
    """A straight taper of 20 degrees (half depth 1 to 2.8 mm over 5 mm): beam theory is
    9 % more compliant than the FE (measured 8.7 %), short of the tooth's 17-90 %."""
    fe = _clamped_beam(5e-3, 2.8e-3, 1e-3)
    assert 1.05 * fe < _timoshenko(5e-3, 2.8e-3, 1e-3) < 1.12 * fe


def _side_loaded_block(lever: float, c: float, above: float, a: float = 4e-5) -> float:
    """FE displacement per unit load, along the load, of the centre-line point under a
    Hertzian strip on the side of a plane-stress block (half depth ``c``) clamped at
    x = 0, the strip at x = ``lever`` and ``above`` of block beyond it."""
    length = lever + above

    def line(p, q):
        return np.column_stack([np.linspace(p[0], q[0], 5), np.linspace(p[1], q[1], 5)])

    loop = [
        line((0, -c), (length, -c)),
        line((length, -c), (length, c)),
        line((length, c), (lever + a, c)),
        line((lever + a, c), (lever - a, c)),
        line((lever - a, c), (0, c)),
        line((0, c), (0, -c)),
    ]
    mesh = mesh_region(
        loop,
        base_size=c / 6,
        refinements=[
            Refinement((lever, c), a / 6, 2 * a, 0.25),
            Refinement((lever, 0.0), c / 30, c, 0.25),
        ],
        embedded=[(lever, 0.0)],
    ).skfem()
    facets = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, facets]].mean(axis=1)
    problem = PlaneElasticity(mesh, E, NU, "stress", facets[np.abs(mid[0]) < 1e-12])
    strip = facets[(np.abs(mid[1] - c) < 1e-12) & (np.abs(mid[0] - lever) < a)]
    load = problem.traction(
        strip,
        lambda x, y: np.sqrt(np.maximum(1 - (x - lever) ** 2 / a**2, 0.0)),
        np.array([0, -1.0]),
    )
    total = -load[problem.components(np.arange(problem.dofs)) == 1].sum()
    x = problem.solve(load / total)
    return float(-problem.at_vertex(x, problem.vertex_at(np.array([lever, 0.0]), 1e-12))[1])


def test_a_short_block_loaded_on_its_side_is_stiffer_than_timoshenkos_beam():
    """A rigidly clamped block loaded by a strip on its side, measured at its centre line
    under the load (the FE's beam of a tooth): Timoshenko's PL^3/3EI + 1.2 PL/GA is 1.055
    times the FE at a lever of one depth and 1.167 at half a depth (measured, 4 mm of
    block above the load): what remains of the beam ratio once the potential-energy
    beams end at the centre line (docs/model.md)."""
    c = 3e-3
    g = E / (2 * (1 + NU))
    ratios = []
    for lever in (6e-3, 3e-3):
        beam = lever**3 / (3 * E * 2 * c**3 / 3) + 1.2 * lever / (g * 2 * c)
        ratios.append(beam / _side_loaded_block(lever, c, 4e-3))
    assert 1.02 < ratios[0] < 1.09 and 1.12 < ratios[1] < 1.22


def test_the_models_centre_line_point_is_the_fes():
    """Where the potential-energy beams now end (x* = x_c - h_c tan(beta), on the tooth
    profile's own curves) is where the FE measures the tooth (the line of action through
    the flank point of the FE's outline, crossed with the centre line): 1e-9 of the
    radius, along the seed's path on both gears."""
    from gear_env.stiffness.fem.reference import centre_line_point
    from gear_env.stiffness.potential_energy import tooth_profiles

    p = GearboxParams.paper()
    start, pitch, line = path_of_contact(p)
    for u in (0.1, 0.8, 1.6):
        d1 = start + u * pitch
        for body, profile, roll in zip(
            gear_bodies(p),
            tooth_profiles(p),
            (
                d1 / gear_bodies(p)[0].tooth.base_radius,
                (line - d1) / gear_bodies(p)[1].tooth.base_radius,
            ),
            strict=True,
        ):
            x_c, h_c, _ = profile.involute(roll)
            x_star = x_c - h_c * math.tan(roll - profile.base_half_angle)
            crossing = centre_line_point(body, body.flank_point(roll))
            assert float(np.hypot(*crossing)) == pytest.approx(float(x_star), rel=1e-9)


def test_lame_parameters_of_the_two_plane_states():
    lam, mu = lame_parameters(E, NU, "strain")
    assert mu == pytest.approx(E / 2.6)
    assert lam == pytest.approx(E * NU / (1.3 * 0.4))
    lam_s, _ = lame_parameters(E, NU, "stress")
    assert lam_s == pytest.approx(2 * lam * mu / (lam + 2 * mu))
    with pytest.raises(InputError, match="plane state"):
        lame_parameters(E, NU, "axisymmetric")


def test_hertz_half_width_of_the_seed_pair_is_tens_of_micrometres():
    p = GearboxParams.paper()
    # b = sqrt(4 F R / (pi L E*)), E* = E / (2 (1 - nu^2)): 420 N over 16 mm, R = 5 mm.
    a = hertz_half_width(mesh_force(p), 5e-3, p.youngs_modulus, p.poisson_ratio, p.face_width)
    e_star = p.youngs_modulus / (2 * (1 - p.poisson_ratio**2))
    assert a == pytest.approx(math.sqrt(4 * 419.85 * 5e-3 / (math.pi * 0.016 * e_star)), rel=1e-4)
    assert 30e-6 < a < 50e-6


# ------------------------------------------------------------------ the gear bodies

COARSE = FESettings(refine=0.5)


def _loads(body: GearBody, roll: float, teeth: tuple[int, ...]):
    return [body.flank_point(roll + k * body.pitch_angle, k) for k in teeth]


def test_load_points_lie_on_one_line_of_action_a_base_pitch_apart():
    p = GearboxParams.paper()
    pinion, _ = gear_bodies(p)
    _, pitch, _ = path_of_contact(p)
    lo, _ = pinion.roll_range()
    first, second = _loads(pinion, lo + 0.05, (0, 1))
    gap = second.point - first.point
    assert np.linalg.norm(gap) == pytest.approx(pitch, rel=1e-12)
    assert abs(gap[0] * first.direction[1] - gap[1] * first.direction[0]) < 1e-12 * pitch
    np.testing.assert_allclose(first.direction, second.direction, atol=1e-12)
    # the load is normal to the involute: along its tangent there is no component
    h = 1e-7
    tangent = pinion.involute_point(first.roll + h) - pinion.involute_point(first.roll - h)
    assert abs(tangent @ first.direction) < 1e-9 * np.linalg.norm(tangent)


def test_a_body_loaded_on_another_tooth_gives_the_same_compliance():
    """Every tooth alike: the pinion loaded on tooth 0 or tooth 7 at the same roll (a
    different mesh) agrees to 1e-3 (measured 1.4e-5)."""
    p = GearboxParams.paper()
    pinion, _ = gear_bodies(p)
    lo, hi = pinion.roll_range()
    roll, a = 0.5 * (lo + hi), 4e-5
    values = [
        LoadedBody(pinion, [pinion.flank_point(roll, k)], [a], E, NU, ("stress",), COARSE)
        .solve([a])["stress"]
        .contact[0, 0]
        for k in (0, 7)
    ]
    assert values[1] == pytest.approx(values[0], rel=1e-3)


def test_two_loaded_teeth_are_reciprocal():
    """Maxwell-Betti: with equal strips the displacement at tooth 1 under the load on
    tooth 0 equals the converse, to the discretisation (1e-2; measured 1.5e-3)."""
    p = GearboxParams.paper()
    _, gear = gear_bodies(p)
    lo, _ = gear.roll_range()
    a = 3e-5
    body = LoadedBody(gear, _loads(gear, lo + 0.1, (0, 1)), [a, a], E, NU, ("stress",), COARSE)
    c = body.solve([a, a])["stress"].contact
    assert c[0, 1] == pytest.approx(c[1, 0], rel=1e-2)
    assert 0.0 < c[0, 1] < min(c[0, 0], c[1, 1])


def test_the_pair_fe_converges_and_splits_into_teeth_and_contact():
    """The seed pair at the middle of its path: element sizes halved change k by less
    than 1e-3 (measured 2.6e-4); the tooth and contact parts add up to the pair; plane
    strain is the stiffer; the local contact compliance is several times the constant
    Yang-Lin term of the potential-energy model (the finding of docs/model.md)."""
    p = GearboxParams.paper()
    u = single_pair_positions(p)[4]
    coarse, fine = (fe_pair(p, u, "single", settings=FESettings(refine=r)) for r in (0.5, 1.0))
    for state in ("stress", "strain"):
        assert fine.stiffness[state] == pytest.approx(coarse.stiffness[state], rel=1e-3)
        assert fine.parallel[state] == fine.stiffness[state]
        total = sum(fine.tooth[state]) + fine.contact[state]
        assert 1.0 / total == pytest.approx(fine.stiffness[state], rel=1e-12)
    assert fine.stiffness["strain"] > fine.stiffness["stress"]
    pe = pair_compliance(p, [u])
    assert fine.contact["strain"] > 4.0 * pe.hertz[0]
    assert fine.loads == {"stress": (1.0,), "strain": (1.0,)}


def test_weber_banaschek_is_within_seven_percent_of_the_fe_contact_compliance():
    """The half plane's approach to the tooth centre line (Weber and Banaschek) against
    the FE's local compliance, at three positions of the seed pair: below it (the tooth's
    free far flank lets it give more than a half plane) by 3-6 % (measured; 7 % the
    tolerance), in both plane states."""
    p = GearboxParams.paper()
    for u in single_pair_positions(p, 3):
        r = fe_pair(p, float(u), "single", settings=COARSE)
        for state in ("stress", "strain"):
            wb = float(
                weber_banaschek(
                    r.half_widths[0],
                    r.depths,
                    p.youngs_modulus,
                    p.poisson_ratio,
                    p.face_width,
                    state,
                )
            )
            assert 0.93 * r.contact[state] < wb < r.contact[state]


def test_the_fe_foundation_agrees_with_sainsot_and_the_beam_terms_are_soft():
    """Each tooth alone, clamped across its root, against the whole body: the body's part
    (the foundation) agrees with Sainsot et al.'s fit of their own FE to 6 % (measured
    -5 to +4 %, an independent check of the body's FE); the potential-energy beam
    (bending + shear + axial) is 17-90 % more compliant than the same tooth's FE, the
    softness docs/model.md reports."""
    p = GearboxParams.paper()
    for u in single_pair_positions(p, 3):
        r = fe_pair(p, float(u), "single", states=("stress",), settings=COARSE, beams=True)
        pe = pair_compliance(p, [u])
        for t in range(2):
            beam_fe = r.beam["stress"][t]
            foundation_fe = r.tooth["stress"][t] - beam_fe
            assert pe.foundation[t, 0] == pytest.approx(foundation_fe, rel=0.06)
            beam_pe = pe.bending[t, 0] + pe.shear[t, 0] + pe.axial[t, 0]
            assert 1.1 * beam_fe < beam_pe < 2.0 * beam_fe


def test_two_pairs_share_the_load_and_couple_through_the_bodies():
    """In double contact the shares add to 1 and the coupled stiffness is below the two
    pairs in parallel (a load on one tooth moves the other)."""
    p = GearboxParams.paper()
    r = fe_pair(p, 0.2, "mesh", states=("stress",), settings=FESettings(refine=0.4))
    assert r.positions == pytest.approx((0.2, 1.2))
    assert sum(r.loads["stress"]) == pytest.approx(1.0)
    assert 0.3 < r.loads["stress"][0] < 0.7
    assert r.stiffness["stress"] < r.parallel["stress"]


def test_bad_fe_requests_are_refused():
    p = GearboxParams.paper()
    pinion, _ = gear_bodies(p)
    with pytest.raises(InputError, match="bore_radius"):
        GearBody(pinion.tooth, pinion.tip_radius, 0.04)
    with pytest.raises(InputError, match="off the 19-tooth involute"):
        pinion.flank_point(2.0)
    with pytest.raises(InputError, match="pairs"):
        fe_pair(p, 0.5, "both")
    with pytest.raises(InputError, match="position"):
        fe_pair(p, 3.0)
    with pytest.raises(InputError, match="region"):
        LoadedBody(pinion, [pinion.flank_point(0.3)], [4e-5], E, NU, region="rim")
    with pytest.raises(InputError, match="tooth 0 only"):
        LoadedBody(pinion, [pinion.flank_point(0.3, 2)], [4e-5], E, NU, region="tooth")
    with pytest.raises(InputError, match="single"):
        fe_pair(p, 0.2, "mesh", beams=True)
    with pytest.raises(InputError, match="refine"):
        FESettings(refine=0.0)
    with pytest.raises(InputError, match="does not end where the next"):
        mesh_region(
            [np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[1.0, 1.0], [0.0, 0.0]])], base_size=0.1
        )


def test_stiffness_fe_refuses_a_fault_before_any_work(capsys):
    assert main(["stiffness", "--fe", "--crack-depth", "0.5"]) == 2
    captured = capsys.readouterr()
    assert "--fe models healthy teeth" in captured.err
    assert captured.out == ""


def test_an_fe_that_cannot_fit_is_refused_before_it_meshes(capsys, monkeypatch):
    """The memory bound (8 kB per unknown and plane state, measured 5.6-6.0 kB) is
    checked before gmsh runs: the command with sizes / 2 (its check at / 4: about 26 GB
    for the seed's gear) under a 4 GB budget."""
    monkeypatch.setenv("GEAR_ENV_MAX_MEMORY", "4G")
    assert main(["stiffness", "--preset", "paper", "--fe", "--fe-refine", "2"]) == 2
    captured = capsys.readouterr()
    assert "needs about 26.1 GB" in captured.err and "--fe-refine" in captured.err
    assert captured.out == ""  # refused before the potential-energy table too
    _, gear = gear_bodies(GearboxParams.paper())
    with pytest.raises(InputError, match="48-tooth body"):
        LoadedBody(gear, [gear.flank_point(0.3)], [4e-5], E, NU, settings=FESettings(refine=3))


@pytest.mark.slow
def test_stiffness_fe_command_on_a_coarse_mesh(tmp_path, capsys):
    out = tmp_path / "fe"
    assert (
        main(
            [
                "stiffness",
                "--preset",
                "paper",
                "--fe",
                "--fe-refine",
                "0.4",
                "--jobs",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "pairs coupled through the bodies" in text and "change: stress" in text
    for name in ("fe_single_pair.csv", "fe_mesh.csv", "fe_convergence.csv", "fe_stiffness.png"):
        assert (out / name).is_file()
    rows = (out / "fe_single_pair.csv").read_text().splitlines()
    assert len(rows) == 10


@pytest.mark.slow
def test_fe_validation_command_on_a_coarse_mesh(tmp_path, capsys):
    """spurgear fe-validation on two geometries at coarse sizes: the data and the tables
    are written, the FE converged, the loaded model lies in the band on the solid pair
    and is computed (not refused) on the thin rim; a second run into the same folder is
    refused."""
    import json

    from gear_env.study.stiffness_validation import validation_rows

    out = tmp_path / "fev"
    names = "z17-17,seed-thin-rim"
    args = ["fe-validation", "--geometries", names, "--fe-refine", "0.3", "--out", str(out)]
    assert main(args) == 0
    data = json.loads((out / "fe_validation.json").read_text())
    assert list(data["geometries"]) == ["z17-17", "seed-thin-rim"]
    text = (out / "fe_validation.md").read_text()
    assert "| z17-17 | 17/17 |" in text and "| seed-thin-rim | 19/48 |" in text
    row, thin = validation_rows(data)
    assert row["in_band"] and row["convergence"] < 0.01
    assert thin["refused"] is None and thin["convergence"] < 0.01
    capsys.readouterr()
    assert main(args) == 2
    assert "fe-validation" in capsys.readouterr().err

"""The FE reference: compliance of the teeth along the line of action, both gears meshed
whole.

For a contact position on the path, each gear's body (every tooth, the bore clamped) is
loaded on the flanks in contact by Hertzian pressure strips p(s) = p0 sqrt(1 - s^2/a^2)
along the surface, of the half width a = sqrt(4 F R / (pi L E*)) a load F on a line of
length L gives two cylinders of the flanks' curvature radii (R = rho1 rho2 / (rho1 +
rho2), 1/E* = 2 (1 - nu^2)/E; plane strain, the physical contact). Frictionless contact
of two bodies with that pressure means the surfaces' displacements along the common
normal add up to the approach at the contact's centre, so the pair compliance is the sum
over both bodies of the displacement of the contact centre along the line of action per
unit force. With two pairs in contact each body gives a 2 x 2 matrix (both loads, both
points, all on one line of action); the loads share so that both pairs approach alike
(no profile modification), and the half widths follow the shares (two passes).

The tooth's own compliance (bending, shear, compression and the body's deflection) is the
displacement, along the line of action, of the point where the line of action crosses the
tooth's centre line; the local contact compliance is the pair's minus both teeth's.
Conventions: docs/model.md ("A finite-element reference"). Lengths in m, compliances in
m/N for the face width, stiffness in N/m.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gear_env.model.geometry import geometry
from gear_env.model.params import GearboxParams
from gear_env.model.tooth_form import generated_teeth
from gear_env.stiffness.fem.elasticity import PLANE_STATES, PlaneElasticity
from gear_env.stiffness.fem.meshing import Refinement, mesh_region
from gear_env.stiffness.fem.outline import FlankPoint, GearBody, turned
from gear_env.stiffness.loaded_mesh import mesh_force
from gear_env.stiffness.local_contact import contact_half_width
from gear_env.support.memory import check_memory
from gear_env.support.validation import InputError, real_number

__all__ = [
    "BYTES_PER_DOF",
    "REGIONS",
    "BodySolution",
    "FESettings",
    "LoadedBody",
    "PairResult",
    "fe_bytes",
    "fe_pair",
    "gear_bodies",
    "hertz_half_width",
    "mesh_force",
]


@dataclass(frozen=True)
class FESettings:
    """Element sizes of the FE reference (all divided by ``refine``).

    Attributes
    ----------
    body_size : float
        The largest element, in modules (teeth that carry no load, the body).
    tooth_size : float
        On and around the loaded teeth, in modules.
    contact_size : float
        Within two half widths of a contact's centre, in contact half widths a.
    growth : float
        How fast the size grows away from a refinement (m per m).
    refine : float
        Divides every size: 1 the default mesh, 2 each element's edge halved.
    samples : int
        Points per piece of the outline that gmsh's splines interpolate.
    """

    body_size: float = 0.5
    tooth_size: float = 1.0 / 12.0
    contact_size: float = 1.0 / 6.0
    growth: float = 0.25
    refine: float = 1.0
    samples: int = 16

    def __post_init__(self) -> None:
        for name in ("body_size", "tooth_size", "contact_size", "growth", "refine"):
            real_number(name, getattr(self, name), low=0.0, low_open=True)
        if self.samples < 4:
            raise InputError(f"samples must be at least 4, got {self.samples}")


#: Peak bytes per unknown of one plane state's factored problem (SuperLU's fill of P2
#: elasticity): measured 5.6-6.0 kB per unknown and state (the seed's gear body, 79 k and
#: 290 k unknowns, both states: 0.88 and 3.5 GB), with a margin.
BYTES_PER_DOF = 8000
#: Unknowns per unit area and element size squared (P2, two components: about four per
#: triangle of area 0.433 h^2), with a margin for the refinements around the loads.
_DOFS_PER_AREA = 4.0 / 0.433 * 1.5


def fe_bytes(body: GearBody, settings: FESettings | None = None, states: int = 2) -> float:
    """An upper bound of the memory one :class:`LoadedBody` of ``body`` takes, bytes."""
    s = FESettings() if settings is None else settings
    h = s.body_size * body.tooth.module / s.refine
    area = math.pi * (body.tip_radius**2 - body.bore_radius**2)
    return 5e7 + BYTES_PER_DOF * states * _DOFS_PER_AREA * area / h**2


def gear_bodies(params: GearboxParams) -> tuple[GearBody, GearBody]:
    """(pinion, gear) bodies of ``params``: the generated teeth, tip circles and bores."""
    g = geometry(params)
    teeth = generated_teeth(params)
    bores = (params.pinion_bore_radius, params.gear_bore_radius)
    return tuple(GearBody(teeth[i], g.tip_radius[i], bores[i]) for i in range(2))


def hertz_half_width(
    force: float, radius: float, youngs_modulus: float, poisson_ratio: float, width: float
) -> float:
    """Half width a of the contact strip, m (``local_contact.contact_half_width``)."""
    return float(contact_half_width(force, radius, youngs_modulus, poisson_ratio, width))


def _involutes(body: GearBody, rolls: list[float], samples: int) -> list[NDArray[np.float64]]:
    """Tooth 0's right involute from the tip down, split at ``rolls``."""
    lo, hi = body.roll_range()
    cuts = [hi, *sorted((r for r in rolls if lo < r < hi), reverse=True), lo]
    return [
        np.array([body.involute_point(r) for r in np.linspace(a, b, samples)])
        for a, b in itertools.pairwise(cuts)
    ]


def _loop(body: GearBody, loads: list[FlankPoint], samples: int) -> list[NDArray[np.float64]]:
    """The outer loop's pieces, clockwise from tooth 0's left gap middle; a loaded
    tooth's right involute is split at its contact points."""
    o = body.outline(samples)
    mirror = np.array([-1.0, 1.0])
    left = [(o.root * mirror)[::-1], (o.fillet * mirror)[::-1], (o.involute * mirror)[::-1]]
    tip = np.concatenate([(o.tip * mirror)[::-1], o.tip[1:]])
    pieces: list[NDArray[np.float64]] = []
    for k in range(body.teeth):
        rolls = [p.roll for p in loads if p.tooth % body.teeth == k]
        involute = _involutes(body, rolls, samples) if rolls else [o.involute]
        tooth = [p for p in (*left, tip, *involute, o.fillet, o.root) if len(p) >= 2]
        pieces.extend(turned(p, k * body.pitch_angle) for p in tooth)
    return pieces


def _tooth_loop(
    body: GearBody, loads: list[FlankPoint], samples: int
) -> list[NDArray[np.float64]]:
    """Tooth 0 alone, cut by the straight section between its fillets' root ends."""
    if any(p.tooth != 0 for p in loads):
        raise InputError("the clamped tooth carries loads on tooth 0 only")
    o = body.outline(samples)
    mirror = np.array([-1.0, 1.0])
    left = [(o.fillet * mirror)[::-1], (o.involute * mirror)[::-1]]
    tip = np.concatenate([(o.tip * mirror)[::-1], o.tip[1:]])
    section = np.array([o.fillet[-1], o.fillet[-1] * mirror])
    involute = _involutes(body, [p.roll for p in loads], samples)
    return [*left, tip, *involute, o.fillet, section]


#: The regions :class:`LoadedBody` meshes: the whole body clamped at the bore, or one
#: tooth clamped on the straight section across its root (the beam of the
#: potential-energy model, without the foundation).
REGIONS = ("body", "tooth")


def _bore(radius: float, samples: int) -> list[NDArray[np.float64]]:
    ang = [np.linspace(q * math.pi / 2, (q + 1) * math.pi / 2, samples) for q in range(4)]
    return [np.column_stack([radius * np.cos(a), radius * np.sin(a)]) for a in ang]


def centre_line_point(body: GearBody, load: FlankPoint) -> NDArray[np.float64]:
    """Where the line of action through ``load`` crosses its tooth's centre line, m."""
    angle = load.tooth * body.pitch_angle
    axis = turned(np.array([[0.0, 1.0]]), angle)[0]
    normal = turned(np.array([[1.0, 0.0]]), angle)[0]
    # point + t direction has no component along the tooth's normal.
    t = -float(load.point @ normal) / float(load.direction @ normal)
    crossing = load.point + t * load.direction
    if not float(crossing @ axis) > body.tooth.root_radius * 0.5:
        raise InputError("the line of action crosses the tooth centre line below the body")
    return crossing


@dataclass(frozen=True)
class BodySolution:
    """One body's FE under unit loads at its contact points.

    Attributes
    ----------
    contact : ndarray, shape (n, n)
        Displacement along the line of action of contact point i under a unit force at
        contact j (with its half width), per unit thickness: m per (N/m).
    centre_line : ndarray, shape (n, n)
        The same at the centre-line crossing of contact i's line of action.
    dofs : int
        Unknowns of the FE problem.
    seconds : float
        Wall time of the mesh and the solve.
    """

    contact: NDArray[np.float64]
    centre_line: NDArray[np.float64]
    dofs: int
    seconds: float


class LoadedBody:
    """One body meshed for its contact points, factored once per plane state.

    Parameters
    ----------
    body : GearBody
    loads : list of FlankPoint
        The contact points (at most one per tooth).
    half_widths : list of float
        The contact half widths the mesh is refined for, m.
    youngs_modulus, poisson_ratio : float
    states : tuple of {"stress", "strain"}
    settings : FESettings
    region : {"body", "tooth"}
        The whole body (bore clamped) or tooth 0 alone, clamped on the straight section
        across its root (where the potential-energy model's beam is built in).
    """

    def __init__(
        self,
        body: GearBody,
        loads: list[FlankPoint],
        half_widths: list[float],
        youngs_modulus: float,
        poisson_ratio: float,
        states: tuple[str, ...] = PLANE_STATES,
        settings: FESettings | None = None,
        region: str = "body",
    ) -> None:
        if region not in REGIONS:
            raise InputError(f"region must be one of {', '.join(REGIONS)}, got {region!r}")
        start = time.perf_counter()
        m = body.tooth.module
        s = FESettings() if settings is None else settings
        check_memory(
            fe_bytes(body, s, len(states)),
            f"the FE of a {body.teeth}-tooth body at element sizes / {s.refine:g}",
            "a smaller refine (spurgear stiffness --fe-refine)",
        )
        pitch_points = [
            turned(np.array([[0.0, body.tooth.pitch_radius]]), p.tooth * body.pitch_angle)[0]
            for p in loads
        ]
        refine = [
            Refinement(tuple(c), s.tooth_size * m / s.refine, 1.4 * m, s.growth)
            for c in pitch_points
        ]
        refine += [
            Refinement(tuple(p.point), s.contact_size * a / s.refine, 2.0 * a, s.growth)
            for p, a in zip(loads, half_widths, strict=True)
        ]
        crossings = [centre_line_point(body, p) for p in loads]
        if region == "body":
            outer = _loop(body, loads, s.samples)
            holes = [_bore(body.bore_radius, s.samples)]
        else:
            outer, holes = _tooth_loop(body, loads, s.samples), []
        mesh = mesh_region(
            outer,
            holes,
            base_size=s.body_size * m / s.refine,
            refinements=refine,
            embedded=[tuple(c) for c in crossings],
        ).skfem()
        facets = mesh.boundary_facets()
        mid = mesh.p[:, mesh.facets[:, facets]].mean(axis=1)
        if region == "body":
            radius = np.hypot(mid[0], mid[1])
            fixed = facets[radius < 0.5 * (body.bore_radius + body.tooth.root_radius)]
        else:
            fixed = facets[np.abs(mid[1] - outer[-1][0][1]) < 1e-9 * m]
        self.loads = loads
        #: Each contact's distance to its tooth's centre line along the line of action, m.
        self.depths = [
            float(np.hypot(*(c - p.point))) for c, p in zip(crossings, loads, strict=True)
        ]
        self._facets, self._mid = facets, mid
        self._tol = 1e-9 * m
        self.problems = {
            state: PlaneElasticity(mesh, youngs_modulus, poisson_ratio, state, fixed)
            for state in states
        }
        first = next(iter(self.problems.values()))
        self.dofs = first.dofs
        self._at = [first.vertex_at(p.point, self._tol) for p in loads]
        self._at_line = [first.vertex_at(c, self._tol) for c in crossings]
        self._comp = first.components(np.arange(first.dofs))
        self.seconds = time.perf_counter() - start

    def solve(self, half_widths: list[float]) -> dict[str, BodySolution]:
        """Every state's response to unit Hertzian loads of ``half_widths`` (m)."""
        start = time.perf_counter()
        n = len(self.loads)
        out = {}
        for state, problem in self.problems.items():
            contact = np.empty((n, n))
            centre = np.empty_like(contact)
            for j, (p, a) in enumerate(zip(self.loads, half_widths, strict=True)):
                tangent = np.array([-p.direction[1], p.direction[0]])
                dist = np.hypot(self._mid[0] - p.point[0], self._mid[1] - p.point[1])
                near = self._facets[dist < 1.5 * a + self._tol]

                def pressure(x, y, p=p, a=a, tangent=tangent):
                    u = ((x - p.point[0]) * tangent[0] + (y - p.point[1]) * tangent[1]) / a
                    return np.sqrt(np.maximum(1.0 - u**2, 0.0))

                f = problem.traction(near, pressure, p.direction)
                # A unit resultant along the line of action (so the quadrature of the
                # square-root profile is exact in the total).
                resultant = (
                    f[self._comp == 0].sum() * p.direction[0]
                    + f[self._comp == 1].sum() * p.direction[1]
                )
                x = problem.solve(f / resultant)
                for i, q in enumerate(self.loads):
                    contact[i, j] = problem.at_vertex(x, self._at[i]) @ q.direction
                    centre[i, j] = problem.at_vertex(x, self._at_line[i]) @ q.direction
            out[state] = BodySolution(
                contact=contact,
                centre_line=centre,
                dofs=problem.dofs,
                seconds=self.seconds + time.perf_counter() - start,
            )
        return out


@dataclass(frozen=True)
class PairResult:
    """The FE at one contact position.

    Attributes
    ----------
    position : float
        Path position of the first pair, base pitches from the start of active contact.
    positions : tuple of float
        Every pair's position (one or two).
    stiffness : dict
        ``{state: mesh stiffness at the position}``, N/m: the pairs coupled through both
        bodies (a load on one tooth moves its neighbours: the body twists between the
        clamped bore and the rim).
    parallel : dict
        ``{state: sum over the pairs of 1 / (own compliance)}``, N/m: each pair alone at
        its share of the load, the pairs in parallel as the potential-energy model adds
        them. Equal to ``stiffness`` for one pair.
    loads : dict
        ``{state: each pair's share of the force}``.
    tooth : dict
        ``{state: (pinion, gear) tooth compliance of the first pair}`` (single pair), m/N.
    contact : dict
        ``{state: local contact compliance of the first pair}`` (single pair), m/N.
    beam : dict
        ``{state: (pinion, gear) compliance of the tooth alone clamped across its
        root}`` (``beams=True``), m/N: the potential-energy model's beam; the tooth's
        compliance less it is the foundation's (the body's).
    half_widths : tuple of float
        The Hertzian half widths (plane strain shares), m.
    depths : tuple of float
        (pinion, gear) distance of the first pair's contact from each tooth's centre
        line along the line of action, m (Weber and Banaschek's depths).
    dofs : tuple of int
        (pinion, gear) unknowns.
    seconds : float
    """

    position: float
    positions: tuple[float, ...]
    stiffness: dict
    parallel: dict
    loads: dict
    tooth: dict = field(default_factory=dict)
    contact: dict = field(default_factory=dict)
    beam: dict = field(default_factory=dict)
    half_widths: tuple[float, ...] = ()
    depths: tuple[float, float] = (0.0, 0.0)
    dofs: tuple[int, int] = (0, 0)
    seconds: float = 0.0


def fe_pair(
    params: GearboxParams,
    position: float,
    pairs: str = "mesh",
    states: tuple[str, ...] = PLANE_STATES,
    settings: FESettings | None = None,
    force: float | None = None,
    beams: bool = False,
) -> PairResult:
    """The FE mesh stiffness at path ``position`` (base pitches, 0 to eps).

    Parameters
    ----------
    params : GearboxParams
    position : float
        Where the first pair is on the path of contact, base pitches.
    pairs : {"mesh", "single"}
        ``"mesh"``: every pair in contact at that instant (those at position + j, j an
        integer, on the path); ``"single"``: that pair alone (the single-pair stiffness).
    states, settings : see :class:`LoadedBody`
    force : float, optional
        The mesh force, N (default :func:`mesh_force`).
    beams : bool
        With ``pairs="single"``, also each tooth alone clamped across its root
        (:attr:`PairResult.beam`).
    """
    from gear_env.stiffness.potential_energy import path_of_contact

    if pairs not in ("mesh", "single"):
        raise InputError(f"pairs must be 'mesh' or 'single', got {pairs!r}")
    if beams and pairs != "single":
        raise InputError("beams=True needs pairs='single'")
    eps = geometry(params).contact_ratio
    real_number("position", position, low=0.0, high=eps)
    total = mesh_force(params) if force is None else force
    real_number("force", total, low=0.0, low_open=True)
    start, pitch, line = path_of_contact(params)
    pinion, gear = gear_bodies(params)
    reach = math.ceil(eps) + 1
    offsets = [0]
    if pairs == "mesh":
        offsets = [j for j in range(-reach, reach + 1) if 0.0 <= position + j <= eps]
    positions = tuple(position + j for j in offsets)
    d1 = [start + u * pitch for u in positions]
    p_loads = [
        pinion.flank_point(d / pinion.tooth.base_radius, j)
        for d, j in zip(d1, offsets, strict=True)
    ]
    g_loads = [
        gear.flank_point((line - d) / gear.tooth.base_radius, -j)
        for d, j in zip(d1, offsets, strict=True)
    ]
    e, nu, width = params.youngs_modulus, params.poisson_ratio, params.face_width
    radii = [
        p.curvature_radius * q.curvature_radius / (p.curvature_radius + q.curvature_radius)
        for p, q in zip(p_loads, g_loads, strict=True)
    ]
    n = len(positions)
    t0 = time.perf_counter()
    shares = np.full(n, 1.0 / n)
    widths = [
        hertz_half_width(total * w, r, e, nu, width) for w, r in zip(shares, radii, strict=True)
    ]
    bodies = [
        LoadedBody(b, loads, widths, e, nu, states, settings)
        for b, loads in ((pinion, p_loads), (gear, g_loads))
    ]
    sol = [b.solve(widths) for b in bodies]
    # Load sharing: the half widths follow the shares of the plane-strain FE (the meshes
    # stay refined for the equal shares; a moves as the square root of a share).
    key = "strain" if "strain" in states else states[0]
    for _ in range(2 if n > 1 else 0):
        k_vec = np.linalg.solve(sol[0][key].contact + sol[1][key].contact, np.ones(n))
        shares = k_vec / k_vec.sum()
        widths = [
            hertz_half_width(total * w, r, e, nu, width)
            for w, r in zip(shares, radii, strict=True)
        ]
        sol = [b.solve(widths) for b in bodies]
    beam: dict = {}
    if beams:
        # The single pair is on tooth 0 of both gears.
        clamped = [
            LoadedBody(b, [q], widths, e, nu, states, settings, region="tooth").solve(widths)
            for b, q in ((pinion, p_loads[0]), (gear, g_loads[0]))
        ]
        beam = {
            st: tuple(float(c[st].centre_line[0, 0] / width) for c in clamped) for st in states
        }
    stiffness, parallel, loads, tooth, contact = {}, {}, {}, {}, {}
    for state in states:
        bp, bg = sol[0][state], sol[1][state]
        c = (bp.contact + bg.contact) / width
        k_vec = np.linalg.solve(c, np.ones(n))
        stiffness[state] = float(k_vec.sum())
        parallel[state] = float((1.0 / np.diag(c)).sum())
        loads[state] = tuple(float(v) for v in k_vec / k_vec.sum())
        if n == 1:
            teeth = (float(bp.centre_line[0, 0] / width), float(bg.centre_line[0, 0] / width))
            tooth[state] = teeth
            contact[state] = float(c[0, 0] - sum(teeth))
    return PairResult(
        position=position,
        positions=positions,
        stiffness=stiffness,
        parallel=parallel,
        loads=loads,
        tooth=tooth,
        contact=contact,
        beam=beam,
        half_widths=tuple(widths),
        depths=(bodies[0].depths[0], bodies[1].depths[0]),
        dofs=(bodies[0].dofs, bodies[1].dofs),
        seconds=time.perf_counter() - t0,
    )

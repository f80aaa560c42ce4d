"""Quadratic triangle meshes of plane regions bounded by curves (gmsh).

A region is an outer loop and holes, each loop a chain of pieces: point arrays that gmsh
interpolates by splines, piece i ending where piece i + 1 starts. Every junction of two
pieces is a mesh vertex (a load's centre is made one that way); ``embedded`` points
inside are vertices too. The element size is the smallest of a base size and of
refinements around points, each ``size`` within ``radius`` of its centre and growing by
``growth`` per metre beyond. The mesh is second order: the middle node of a boundary
edge lies on the curve.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gear_env.support.validation import InputError

__all__ = ["PlaneMesh", "Refinement", "mesh_region"]

#: gmsh keeps one global state: one mesh at a time per process.
_GMSH_LOCK = threading.Lock()
#: gmsh's element type of the 6-node (quadratic) triangle.
_TRIANGLE6 = 9


@dataclass(frozen=True)
class Refinement:
    """Element size ``size`` (m) within ``radius`` (m) of ``centre``, growing by
    ``growth`` (m per m) farther out."""

    centre: tuple[float, float]
    size: float
    radius: float
    growth: float = 0.25

    def expression(self) -> str:
        x0, y0, size, growth, radius = map(
            float, (*self.centre, self.size, self.growth, self.radius)
        )
        d = f"Sqrt((x-({x0!r}))^2+(y-({y0!r}))^2)"
        return f"{size!r}+{growth!r}*Max({d}-{radius!r},0)"


@dataclass(frozen=True)
class PlaneMesh:
    """A quadratic mesh: corner ``vertices`` (2, n), ``triangles`` (3, m) and the
    ``midpoints`` {(i, j): (x, y)} of its edges, as gmsh placed them."""

    vertices: NDArray[np.float64]
    triangles: NDArray[np.int64]
    midpoints: dict

    def skfem(self) -> object:
        """The scikit-fem ``MeshTri2``."""
        from gear_env.stiffness.fem.elasticity import quadratic_mesh

        return quadratic_mesh(self.vertices, self.triangles, self.midpoints)


def _check_loop(loop: Sequence[NDArray[np.float64]], scale: float) -> None:
    for i, piece in enumerate(loop):
        if piece.ndim != 2 or piece.shape[1] != 2 or piece.shape[0] < 2:
            raise InputError(f"piece {i} of a loop must be an (n >= 2, 2) array of points")
        nxt = loop[(i + 1) % len(loop)]
        if np.hypot(*(piece[-1] - nxt[0])) > 1e-9 * scale:
            raise InputError(f"piece {i} of a loop does not end where the next one starts")


def mesh_region(
    outer: Sequence[NDArray[np.float64]],
    holes: Sequence[Sequence[NDArray[np.float64]]] = (),
    *,
    base_size: float,
    refinements: Sequence[Refinement] = (),
    embedded: Sequence[tuple[float, float]] = (),
) -> PlaneMesh:
    """Mesh the region inside ``outer`` and outside ``holes`` with quadratic triangles.

    Parameters
    ----------
    outer : sequence of ndarray (n_i, 2)
        The outer loop's pieces, m.
    holes : sequence of loops
        Each hole's pieces.
    base_size : float
        The largest element size, m.
    refinements : sequence of Refinement
    embedded : sequence of (x, y)
        Interior points that must be vertices, m.
    """
    import gmsh

    loops = [list(outer), *[list(h) for h in holes]]
    scale = float(np.ptp(np.concatenate(loops[0]), axis=0).max())
    for loop in loops:
        _check_loop(loop, scale)
    if not base_size > 0.0:
        raise InputError(f"base_size must be positive, got {base_size!r}")
    with _GMSH_LOCK:
        gmsh.initialize(["-noenv"], readConfigFiles=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add("region")
            geo = gmsh.model.geo
            loop_tags = []
            for loop in loops:
                starts = [geo.addPoint(float(p[0][0]), float(p[0][1]), 0.0) for p in loop]
                curves = []
                for i, piece in enumerate(loop):
                    inner = [geo.addPoint(float(x), float(y), 0.0) for x, y in piece[1:-1]]
                    tags = [starts[i], *inner, starts[(i + 1) % len(loop)]]
                    curves.append(geo.addSpline(tags) if inner else geo.addLine(*tags))
                loop_tags.append(geo.addCurveLoop(curves))
            surface = geo.addPlaneSurface(loop_tags)
            inside = [geo.addPoint(float(x), float(y), 0.0) for x, y in embedded]
            geo.synchronize()
            if inside:
                gmsh.model.mesh.embed(0, inside, 2, surface)
            fields = []
            for r in refinements:
                f = gmsh.model.mesh.field.add("MathEval")
                gmsh.model.mesh.field.setString(f, "F", r.expression())
                fields.append(f)
            const = gmsh.model.mesh.field.add("MathEval")
            gmsh.model.mesh.field.setString(const, "F", repr(float(base_size)))
            fields.append(const)
            least = gmsh.model.mesh.field.add("Min")
            gmsh.model.mesh.field.setNumbers(least, "FieldsList", fields)
            gmsh.model.mesh.field.setAsBackgroundMesh(least)
            for name in (
                "MeshSizeExtendFromBoundary",
                "MeshSizeFromPoints",
                "MeshSizeFromCurvature",
            ):
                gmsh.option.setNumber(f"Mesh.{name}", 0)
            gmsh.option.setNumber("Mesh.MeshSizeMax", float(base_size))
            gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay
            gmsh.model.mesh.generate(2)
            gmsh.model.mesh.setOrder(2)
            node_tags, coords, _ = gmsh.model.mesh.getNodes()
            types, _, nodes = gmsh.model.mesh.getElements(2)
        finally:
            gmsh.finalize()
    if list(types) != [_TRIANGLE6]:
        raise InputError(f"gmsh returned elements of types {list(types)}, not 6-node triangles")
    xy = coords.reshape(-1, 3)[:, :2]
    index = np.empty(int(node_tags.max()) + 1, dtype=np.int64)
    index[node_tags.astype(np.int64)] = np.arange(node_tags.size)
    tri6 = index[nodes[0].astype(np.int64)].reshape(-1, 6)
    corners, inverse = np.unique(tri6[:, :3], return_inverse=True)
    triangles = inverse.reshape(-1, 3)
    vertices = xy[corners].T.copy()
    midpoints: dict = {}
    for a, b, m in ((0, 1, 3), (1, 2, 4), (2, 0, 5)):
        i, j = triangles[:, a], triangles[:, b]
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        for key_lo, key_hi, node in zip(lo, hi, tri6[:, m], strict=True):
            midpoints[(int(key_lo), int(key_hi))] = xy[node]
    return PlaneMesh(vertices=vertices, triangles=triangles.T.copy(), midpoints=midpoints)

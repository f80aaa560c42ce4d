"""Plane linear elasticity with quadratic triangles (scikit-fem), for the FE reference.

Plane stress (a thin body: sigma_zz = 0) or plane strain (a wide one: eps_zz = 0) of an
isotropic material, per unit thickness: a traction t (N/m^2) on a facet set loads the
body, a facet set is clamped (or given displacements). Displacements in m; a traction
integrating to 1 N per metre of thickness gives the compliance per unit thickness
(m per N/m); divided by the face width it is a compliance in m/N.

scikit-fem assembles the stiffness (``linear_elasticity`` with the state's Lame
parameters) and SuperLU factors it once per mesh; each load is then one back
substitution.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from gear_env.support.validation import InputError

__all__ = ["PLANE_STATES", "PlaneElasticity", "lame_parameters", "quadratic_mesh"]

#: The two plane states the reference computes.
PLANE_STATES = ("stress", "strain")


def lame_parameters(
    youngs_modulus: float, poisson_ratio: float, state: str
) -> tuple[float, float]:
    """(lambda, mu) of the plane state, Pa.

    Plane strain: lambda = E nu / ((1 + nu)(1 - 2 nu)); plane stress: the same mu and
    lambda* = E nu / (1 - nu^2) = 2 lambda mu / (lambda + 2 mu).
    """
    if state not in PLANE_STATES:
        raise InputError(f"plane state must be one of {', '.join(PLANE_STATES)}, got {state!r}")
    e, nu = youngs_modulus, poisson_ratio
    mu = e / (2.0 * (1.0 + nu))
    if state == "strain":
        return e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), mu
    return e * nu / (1.0 - nu**2), mu


def quadratic_mesh(
    vertices: NDArray[np.float64], triangles: NDArray[np.int64], midpoints: dict
) -> object:
    """A scikit-fem ``MeshTri2`` from corner vertices and curved edge midpoints.

    Parameters
    ----------
    vertices : ndarray, shape (2, n)
        m.
    triangles : ndarray, shape (3, m)
        Vertex indices of each triangle.
    midpoints : dict
        ``{(i, j): (x, y)}`` with i < j: where the mesher put the middle node of edge
        (i, j) (on the curve for a boundary edge). Edges it does not name stay straight.
    """
    from skfem import MeshTri1, MeshTri2

    linear = MeshTri1(np.ascontiguousarray(vertices), np.ascontiguousarray(triangles))
    mesh = MeshTri2.from_mesh(linear)
    facets = mesh.facets
    dofs = mesh.dofs.facet_dofs[0]  # the middle node of each edge
    doflocs = mesh.doflocs.copy()
    for f in range(facets.shape[1]):
        i, j = int(facets[0, f]), int(facets[1, f])
        key = (i, j) if i < j else (j, i)
        loc = midpoints.get(key)
        if loc is not None:
            doflocs[:, dofs[f]] = loc
    return MeshTri2(doflocs, mesh.t)


class PlaneElasticity:
    """A body's plane elasticity problem with P2 elements, factored once.

    Parameters
    ----------
    mesh : skfem.MeshTri2 (or MeshTri1)
    youngs_modulus, poisson_ratio : float
        Pa, -.
    state : {"stress", "strain"}
    fixed : ndarray of int
        Facet indices whose displacement is prescribed.
    prescribed : callable, optional
        ``(x, y) -> (u_x, u_y)`` on the ``fixed`` facets, m (default 0: clamped).
    """

    def __init__(
        self,
        mesh: object,
        youngs_modulus: float,
        poisson_ratio: float,
        state: str,
        fixed: NDArray[np.int64],
        prescribed: Callable | None = None,
    ) -> None:
        from scipy.sparse.linalg import splu
        from skfem import Basis, ElementTriP2, ElementVector, asm
        from skfem.models.elasticity import linear_elasticity

        lam, mu = lame_parameters(youngs_modulus, poisson_ratio, state)
        self.mesh = mesh
        self.element = ElementVector(ElementTriP2())
        self.basis = Basis(mesh, self.element, intorder=4)
        stiffness = asm(linear_elasticity(lam, mu), self.basis).tocsr()
        if len(fixed) == 0:
            raise InputError("the body is not held: no facet is fixed")
        fixed_dofs = self.basis.get_dofs(np.asarray(fixed)).all()
        self.fixed = np.unique(fixed_dofs)
        self.free = np.setdiff1d(np.arange(self.basis.N), self.fixed)
        self.values = np.zeros(self.basis.N)
        if prescribed is not None:
            # Interleaved (u_x, u_y) dofs: the vector element's even/odd component dofs.
            locs = self.basis.doflocs[:, self.fixed]
            ux, uy = prescribed(locs[0], locs[1])
            comp = self.components(self.fixed)
            self.values[self.fixed] = np.where(comp == 0, ux, uy)
        self._coupling = stiffness[self.free][:, self.fixed]
        self._lu = splu(stiffness[self.free][:, self.free].tocsc())
        self.dofs = int(self.basis.N)

    def components(self, dofs: NDArray[np.int64]) -> NDArray[np.int64]:
        """0 for an x dof, 1 for a y dof."""
        comp = np.empty(self.basis.N, dtype=np.int64)
        comp[self.basis.nodal_dofs[0]] = 0
        comp[self.basis.nodal_dofs[1]] = 1
        if self.basis.facet_dofs.size:
            comp[self.basis.facet_dofs[0]] = 0
            comp[self.basis.facet_dofs[1]] = 1
        return comp[dofs]

    def traction(
        self,
        facets: NDArray[np.int64],
        pressure: Callable,
        inward: NDArray[np.float64],
        points: int = 24,
    ) -> NDArray[np.float64]:
        """Load vector of a normal pressure ``pressure(x, y)`` (Pa) on boundary ``facets``, N.

        The traction is -p n, n the facet's outward normal, taken on the side where
        n . ``inward`` < 0. Integrated along each quadratic edge x(t) = sum_k x_k L_k(t)
        with ``points`` Gauss-Legendre points: the nodal loads are
        int p(x(t)) L_k(t) (-n) |x'(t)| dt. (scikit-fem's FacetBasis locates the
        quadrature points by a Newton iteration whose absolute tolerance the roundoff of
        micrometre elements at centimetre coordinates does not reach.)
        """
        t, w = np.polynomial.legendre.leggauss(points)
        t, w = 0.5 * (t + 1.0), 0.5 * w
        shape = np.array([(1 - t) * (1 - 2 * t), 4 * t * (1 - t), t * (2 * t - 1)])
        dshape = np.array([4 * t - 3, 4 - 8 * t, 4 * t - 1])
        b = self.basis
        ends = self.mesh.facets[:, facets]
        nodes = [b.nodal_dofs[:, ends[0]], b.facet_dofs[:, facets], b.nodal_dofs[:, ends[1]]]
        xy = np.stack([b.doflocs[:, n[0]] for n in nodes])  # (3 nodes, 2, facets)
        x = np.einsum("kq,kcf->cqf", shape, xy)
        dx = np.einsum("kq,kcf->cqf", dshape, xy)
        normal = np.stack([dx[1], -dx[0]])  # |x'| times a unit normal
        flip = np.sign(np.einsum("c,cqf->qf", inward, normal))
        traction = -normal * np.where(flip > 0, -1.0, 1.0) * pressure(x[0], x[1])
        load = np.zeros(b.N)
        for k, dofs in enumerate(nodes):
            for c in range(2):
                np.add.at(load, dofs[c], np.einsum("q,q,qf->f", w, shape[k], traction[c]))
        return load

    def surface_traction(
        self, facets: NDArray[np.int64], traction: Callable, intorder: int = 8
    ) -> NDArray[np.float64]:
        """Load vector of a traction ``traction(x, y) -> (t_x, t_y)`` on ``facets``, N."""
        from skfem import FacetBasis, LinearForm

        fb = FacetBasis(self.mesh, self.element, facets=np.asarray(facets), intorder=intorder)

        @LinearForm
        def load(v, w):
            tx, ty = traction(w.x[0], w.x[1])
            return tx * v[0] + ty * v[1]

        return load.assemble(fb)

    def solve(self, load: NDArray[np.float64]) -> NDArray[np.float64]:
        """The displacement dofs under ``load`` (and the prescribed displacements)."""
        x = self.values.copy()
        rhs = load[self.free] - self._coupling @ self.values[self.fixed]
        x[self.free] = self._lu.solve(rhs)
        return x

    def at_vertex(self, x: NDArray[np.float64], vertex: int) -> NDArray[np.float64]:
        """(u_x, u_y) of solution ``x`` at mesh vertex ``vertex``, m."""
        return x[self.basis.nodal_dofs[:, vertex]]

    def vertex_at(self, point: NDArray[np.float64], tolerance: float) -> int:
        """The mesh vertex at ``point`` (within ``tolerance``, m)."""
        p = self.mesh.p
        d = np.hypot(p[0] - point[0], p[1] - point[1])
        i = int(np.argmin(d))
        if d[i] > tolerance:
            raise InputError(
                f"no mesh vertex at ({point[0]:.6g}, {point[1]:.6g}) m: the nearest is "
                f"{d[i]:.3g} m away"
            )
        return i

    def boundary_midpoints(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """(facet indices, their midpoints (2, n)) of the boundary facets."""
        facets = self.mesh.boundary_facets()
        mid = self.mesh.p[:, self.mesh.facets[:, facets]].mean(axis=1)
        return facets, mid

"""Geodesic distance by the heat method (Crane, Weischedel & Wardetzky 2013, *Geodesics in
heat*, Alg. 1): integrate the heat flow u̇ = Δu from the sources for a short time t,
normalize its gradient X = −∇u/|∇u|, and solve Δφ = ∇·X. Any element with a gradient
serves (p1 / cotan, degoes20, vr, diamond, harmonic), and ``idt``: the cotan Laplacian
and the P1 gradient of the intrinsic Delaunay triangulation.
"""

from __future__ import annotations

import numpy as np

from polyfem.assembly import gradient, mass, stiffness
from polyfem.elements import get_element
from polyfem.elements.idt import IntrinsicDelaunayLaplacian
from polyfem.errors import ElementError
from polyfem.solvers import factorized
from polyfem.sparse import components


class HeatGeodesics:
    """The heat method with its two factorizations computed once: ``distance(sources)``
    is then two back-substitutions and a sparse product."""

    def __init__(self, mesh, element="p1", t: float | None = None, **params):
        name = "p1" if element == "cotan" else element
        el = get_element(name, mesh, **params)
        n = mesh.n_vertices
        if isinstance(el, IntrinsicDelaunayLaplacian):
            # refined: the inserted vertices are unknowns too; distances are returned at
            # the mesh vertices (``distance(..., all_dofs=True)``: at every one)
            n = el.layout(mesh).n_dofs
            self.G, w = el.triangulation(mesh).gradient(n)
            self.dim = 2
        else:
            try:
                go = gradient(mesh, el)
            except ElementError as exc:
                raise ElementError(f"heat_geodesics: {exc} (the heat method needs a gradient: p1, idt, vr, diamond, "
                                   "harmonic or degoes20)") from None
            self.G, w, self.dim = go.G, go.weights, go.dim
        if self.G.shape[1] != n:
            raise ElementError(f"heat_geodesics: element {el.name!r} has DoFs besides the vertices; use a vertex element")
        self.Wd = np.repeat(w, self.dim)
        K = stiffness(mesh, el)
        M = mass(mesh, el, lumped=True)
        self.t = float(mesh.mean_edge_length) ** 2 if t is None else float(t)
        if not self.t > 0:
            raise ElementError(f"heat_geodesics: t must be positive, got {t!r}")
        self.n = n
        self.n_vertices = mesh.n_vertices
        self.heat = factorized((M + self.t * K).tocsc())
        self.K = K.tocsr()
        self._poisson = None

    def distance(self, sources, all_dofs: bool = False) -> np.ndarray:
        """(n,) distance per mesh vertex from the vertex set ``sources`` (zero at the nearest
        source, ``inf`` on the connected pieces of the mesh without a source); ``all_dofs``:
        at every DoF (a refined ``idt``'s inserted vertices follow)."""
        src = np.unique(np.atleast_1d(np.asarray(sources, dtype=np.int64)))
        if len(src) == 0 or src.min() < 0 or src.max() >= self.n_vertices:
            raise ElementError(f"heat_geodesics: sources must be vertex indices in [0, {self.n_vertices - 1}], "
                               f"got {sources!r}")
        delta = np.zeros(self.n)
        delta[src] = 1.0
        u = self.heat(delta)
        g = (self.G @ u).reshape(-1, self.dim)
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        X = -g / np.where(norm > 0, norm, 1.0)
        b = self.G.T @ (self.Wd * X.ravel())  # ∫ X·∇φ_i: K φ = b fits ∇φ to X
        if self._poisson is None:
            # φ is fixed up to a constant per connected piece: one pinned DoF each, the same
            # for every query, so that the Poisson matrix is factorized once
            _, piece = components(self.K)
            pins = np.unique(piece, return_index=True)[1]
            free = np.setdiff1d(np.arange(self.n), pins)
            self._poisson = (free, piece, factorized(self.K[free][:, free].tocsc()))
        free, piece, solve = self._poisson
        phi = np.zeros(self.n)
        phi[free] = solve(b[free])
        # zero at the nearest source of each piece; a piece without a source is unreachable
        low = np.full(piece.max() + 1, np.inf)
        np.minimum.at(low, piece[src], phi[src])
        d = np.where(np.isfinite(low[piece]), phi - low[piece], np.inf)
        return d if all_dofs else d[:self.n_vertices]


def heat_geodesics(mesh, sources, element="p1", t: float | None = None, **params) -> np.ndarray:
    """Geodesic distance per vertex from ``sources`` (vertex indices) by the heat method.

    Parameters
    ----------
    t : heat time (default h², the squared mean edge length, as Crane et al. suggest)

    Returns
    -------
    (n,) distances, zero at the nearest source.

    Examples
    --------
    On the unit sphere the farthest point from a vertex is at distance π:

    >>> from polyfem.geometry import heat_geodesics
    >>> from polyfem.mesh.generate import generate
    >>> sphere = generate("sphere_triangles", 3)
    >>> d = heat_geodesics(sphere, [0], "p1")
    >>> float(d[0]), round(float(d.max()), 1)
    (0.0, 3.1)
    """
    return HeatGeodesics(mesh, element, t, **params).distance(sources)

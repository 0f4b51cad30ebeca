"""Harmonic basis functions: Martin, Kaufmann, Botsch, Wicke & Gross 2008, "Polyhedral
finite elements using harmonic basis functions" (the 2D polygon case).

The basis function φ_i of corner i is harmonic in the polygon and equals the hat function
of i on its boundary (linear along every edge). It is approximated by the method of
fundamental solutions: φ_i(x) ≈ Σ_j c_ij log|x − s_j| + a_i·x + b_i with sources s_j just
outside the polygon (``kernels`` per edge, at distance ``offset`` of the polygon's radius
along the outward edge normal), fitted in the least-squares sense to the hat functions at
``probes`` samples per edge (Sec. 4 of the paper). Stiffness and mass are integrated on a
triangulation of the polygon. ``quadrature: subdivided`` (default): a fan about a point of
its kernel, or an ear-clipping triangulation when there is none, every triangle split
``subdivisions``² times with a degree-4 Gauss rule on each. ``quadrature: area_fan``: the
rule of the polyLaplace reference code, one six-point degree-3 rule on each triangle of the
fan about the squared-area minimizing point; with its ``kernels: 20, probes: 80,
offset: 0.001`` it reproduces the course's harmonic Franke errors (its integration error
is part of those numbers; ``subdivided`` converges to the exact Galerkin values).
Surface polygons are treated in their best-fit plane (the plane of the vector area).

Everything runs batched over the polygons of equal degree (chunks bound the memory); no
Python loop over polygons except ear clipping of polygons that are not star-shaped.
"""

from __future__ import annotations

import numpy as np

from polyfem.elements.base import Element, register
from polyfem.elements.batches import GradientBatch, ValueBatch
from polyfem.elements.harmonic_basis import CHUNK_ENTRIES, HARMONIC_PARAMETERS, QUADRATURES, check_degree, harmonic_local
from polyfem.elements.params import Param


@register
class HarmonicPolygon(Element):
    """Harmonic basis functions on planar and surface polygons (method of fundamental
    solutions): all operators."""

    name = "harmonic"

    summary = "harmonic basis functions, fitted with fundamental solutions"
    kinds = ("planar", "surface")
    parameters = {
        **HARMONIC_PARAMETERS,
        "subdivisions": Param(int, 2, "splits per side of every quadrature triangle (quadrature: subdivided)",
                              maximum=32),
        "quadrature": Param(str, "subdivided", "polygon quadrature: subdivided | area_fan (the reference code's)",
                            choices=QUADRATURES),
    }
    paper = "Martin, Kaufmann, Botsch, Wicke & Gross 2008, Polyhedral finite elements using harmonic basis functions"

    def _local(self, mesh):
        """[(dofs, cells, points, weights, values, grad)] per chunk of polygons of one degree."""
        p = self.params
        check_degree(mesh.faces)
        out = []
        for k, (rows, block) in mesh.faces.groups().items():
            # bound the (polygons x points x sources) work arrays: cache-sized chunks
            q = k * 6 * (int(p["subdivisions"]) ** 2 if p["quadrature"] == "subdivided" else 1)
            chunk = max(1, int(CHUNK_ENTRIES // (q * k * int(p["kernels"]) + k * int(p["probes"]) * k * int(p["kernels"]))))
            for s in range(0, len(rows), chunk):
                r, b = rows[s:s + chunk], block[s:s + chunk]
                pts, w, vals, grad = harmonic_local(np.take(mesh.points, b, axis=0), int(p["kernels"]), int(p["probes"]),
                                                    p["offset"], int(p["subdivisions"]), mesh.dim, p["quadrature"],
                                                    bool(p["consistent"]))
                out.append((b, r, pts, w, vals, grad))
        return out

    def _basis(self, mesh):
        return self._memo(mesh, "basis", self._local)

    def local_gradients(self, mesh):
        return [GradientBatch(b, r, grad=grad, weights=w, points=pts) for b, r, pts, w, vals, grad in self._basis(mesh)]

    def local_values(self, mesh):
        return [ValueBatch(b, r, values=vals, weights=w, points=pts, grad=grad) for b, r, pts, w, vals, grad in self._basis(mesh)]

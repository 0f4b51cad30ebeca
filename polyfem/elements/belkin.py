"""The mesh Laplacian of Belkin, Sun & Wang 2008, *Discrete Laplace operator on meshed
surfaces* (SoCG), Eq. (1):

    L_t u(p) = 1 / (4π t²) Σ_f (A_f / 3) Σ_{v ∈ f} exp(−|p − v|² / 4t) (u(v) − u(p)),

a heat-kernel average over all the surface. Collecting the face terms per vertex,
(A_f / 3) summed over the faces of v is the vertex area A_v, so L_t = −M⁻¹K with M the
diagonal of vertex areas and the symmetric K_pv = −A_p A_v G_t(p, v), K_pp = −Σ_v K_pv,
G_t = exp(−|p − v|² / 4t) / (4π t²). The operator weights A_v G_t(p, v) are not symmetric
(this K is: the mass is factored out); K is semi-definite (a weighted graph Laplacian with
positive weights) and not local. It converges pointwise as t → 0 with t ≫ h² (Belkin et al.,
Thm. 3.1).

The kernel is dense in principle; it is cut at |p − v| ≤ ``cutoff`` · √t, where it is
below exp(−cutoff²/4) (2e-3 at the default 5), and the pairs come from a KD-tree
(scipy.spatial.cKDTree): O(n log n) and sparse. ``t``: 0 (default) takes t = h² from the
mean edge length h.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import OperatorElement, register
from polyfem.elements.params import Param
from polyfem.elements.polygon import vertex_areas
from polyfem.errors import ElementError
from polyfem.lazy import lazy_module

spatial = lazy_module("scipy.spatial")  # loaded on first use (start-up of the polyfem command)


@register
class BelkinLaplacian(OperatorElement):
    """Belkin–Sun–Wang mesh Laplacian (heat kernel over the surface): stiffness and mass."""

    name = "belkin"

    summary = "Belkin's heat-kernel Laplacian of the mesh's points"
    kinds = ("planar", "surface")
    no_gradient = "a point-sampled operator"
    parameters = {
        "t": Param(float, 0.0, "heat-kernel time (0: the squared mean edge length)", minimum=0.0),
        "cutoff": Param(float, 5.0, "kernel support radius in units of sqrt(t)", minimum=1.0),
    }
    paper = "Belkin, Sun & Wang 2008, Discrete Laplace operator on meshed surfaces"

    def time(self, mesh) -> float:
        t = float(self.params["t"])
        return t if t > 0 else float(mesh.mean_edge_length) ** 2

    def operator_pair(self, mesh):
        t = self.time(mesh)
        A = vertex_areas(mesh)
        X = mesh.points
        r = float(self.params["cutoff"]) * np.sqrt(t)
        n_est = len(X) * (np.pi * r**2 / max(A.mean(), 1e-300))
        if n_est > 5e8:
            raise ElementError(f"element 'belkin': t = {t:.3g} couples about {n_est:.2g} vertex pairs; "
                               "give a smaller t (or cutoff)")
        pairs = spatial.cKDTree(X).query_pairs(r, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d2 = ((X[i] - X[j]) ** 2).sum(axis=1)
        w = A[i] * A[j] * np.exp(-d2 / (4 * t)) / (4 * np.pi * t**2)
        n = len(X)
        off = sp.coo_matrix((np.r_[-w, -w], (np.r_[i, j], np.r_[j, i])), shape=(n, n)).tocsr()
        K = (off - sp.diags(np.asarray(off.sum(axis=1)).ravel())).tocsr()
        return K, sp.diags(A, format="csr")

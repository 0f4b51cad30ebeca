"""The combinatorial (graph) Laplacian of the mesh's edge graph: L u_i = Σ_{j ~ i} (u_j − u_i)
(Tutte 1963; Taubin 1995; the "combinatorial" row of Wardetzky, Mathur, Kälberer & Grinspun
2007, *Discrete Laplace operators: no free lunch*).

With A the adjacency and D the degree matrix, ``normalization`` chooses the pair (K, M)
whose Laplacian −M⁻¹K is the wanted operator:

- ``none``: K = D − A, M = I (the unnormalized graph Laplacian, up to sign);
- ``random_walk``: K = D − A, M = D, so −M⁻¹K = D⁻¹A − I (the random-walk Laplacian
  I − D⁻¹A up to sign; K u = λ M u is its eigenproblem);
- ``symmetric``: K = I − D^-½ A D^-½, M = I.

K is symmetric, local, semi-definite with the constants in its kernel (``symmetric``:
D^½·1 instead), with non-positive off-diagonal entries; it ignores the geometry, so it has
no linear precision and does not converge to the Laplace–Beltrami operator. Works on every
mesh kind (the edges of polygons, surfaces and volume meshes).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.elements.base import OperatorElement, register
from polyfem.elements.params import Param
from polyfem.errors import ElementError

NORMALIZATIONS = ("none", "random_walk", "symmetric")


def adjacency(mesh) -> sp.csr_matrix:
    """(n, n) symmetric 0/1 adjacency of the mesh's edges (CSR)."""
    e = mesh.edges
    n = mesh.n_vertices
    A = sp.coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
    return A.tocsr()


@register
class GraphLaplacian(OperatorElement):
    """Combinatorial Laplacian of the edge graph: stiffness and mass (no gradient)."""

    name = "graph"

    summary = "the combinatorial (graph) Laplacian"
    kinds = ("planar", "surface", "volume")
    no_gradient = "a combinatorial operator"
    parameters = {"normalization": Param(str, "none", "none (D − A) | random_walk (mass D) | symmetric "
                                         "(I − D^-1/2 A D^-1/2)", choices=NORMALIZATIONS)}
    paper = "Tutte 1963; Wardetzky, Mathur, Kälberer & Grinspun 2007 (the combinatorial Laplacian)"

    def operator_pair(self, mesh):
        A = adjacency(mesh)
        d = np.asarray(A.sum(axis=1)).ravel()
        norm = self.params["normalization"]
        isolated = np.flatnonzero(d == 0)
        if len(isolated) and norm != "none":
            raise ElementError(f"element 'graph': vertex {isolated[0]} has no edge; the {norm} normalization divides "
                               "by the degree (drop unused vertices)")
        if norm == "symmetric":
            s = sp.diags(1.0 / np.sqrt(d))
            K = (sp.identity(len(d), format="csr") - s @ A @ s).tocsr()
        else:
            K = (sp.diags(d) - A).tocsr()
        return K, sp.diags(d if norm == "random_walk" else np.ones(len(d)), format="csr")

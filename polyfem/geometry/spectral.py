"""Manifold harmonics (Vallet & Lévy 2008, *Spectral geometry processing with manifold
harmonics*): the first eigenpairs of K φ = λ M φ, and the heat kernel signature (Sun,
Ovsjanikov & Guibas 2009, Eq. 3): HKS(x, t) = Σ_i exp(−λ_i t) φ_i(x)², φ M-orthonormal.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from polyfem.assembly import mass, stiffness
from polyfem.geometry.laplacians import vertex_element
from polyfem.errors import ElementError


def eigenfunctions(mesh, k: int, element="p1", lumped: bool = True, **params):
    """The k smallest eigenpairs of K φ = λ M φ (shift-invert about a small negative σ).

    Returns
    -------
    eigenvalues (k,) ascending (the first 0 on a closed or Neumann surface), eigenfunctions
    (n, k), M-orthonormal.
    """
    el = vertex_element(mesh, element, "eigenfunctions", **params)
    K, M = stiffness(mesh, el), mass(mesh, el, lumped=lumped)
    n = K.shape[0]
    if not (isinstance(k, (int, np.integer)) and 1 <= k < n - 1):
        raise ElementError(f"eigenfunctions: k must be an integer in [1, {n - 2}], got {k!r}")
    sigma = -1e-6 * abs(K).max() / max(M.diagonal().max(), 1e-300)
    lam, phi = spla.eigsh(K.tocsc(), k=int(k), M=M.tocsc(), sigma=sigma, which="LM")
    order = np.argsort(lam)
    lam, phi = lam[order], phi[:, order]
    phi /= np.sqrt(np.einsum("nk,nk->k", phi, M @ phi))[None]
    return lam, phi


def heat_kernel_signature(mesh, times, k: int = 100, element="p1", **params) -> np.ndarray:
    """(n, len(times)) HKS(x, t) from the first k manifold harmonics."""
    lam, phi = eigenfunctions(mesh, min(k, mesh.n_vertices - 2), element, **params)
    t = np.atleast_1d(np.asarray(times, dtype=float))
    return (phi**2) @ np.exp(-np.outer(lam, t))

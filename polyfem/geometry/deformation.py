"""k-harmonic interpolation and deformation (Botsch & Kobbelt 2004, *An intuitive framework
for real-time freeform modeling*; Jacobson, Tosun, Sorkine & Zorin 2010, *Mixed finite
elements for variational surface modeling*): the function that minimizes the k-th order
energy ∫ |Δ^((k−1)/2) ...|², discretely

    Q_k u = 0 at the free vertices, u = values at the fixed ones,
    Q_1 = K,  Q_k = K (M⁻¹ K)^(k−1),

with K the stiffness of any element and M its diagonal (lumped) mass. k = 1 is harmonic,
k = 2 biharmonic (smooth at the fixed region: C¹), k = 3 triharmonic (the curvature too).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.assembly import mass, stiffness
from polyfem.errors import ElementError
from polyfem.geometry.laplacians import vertex_element
from polyfem.solvers import factorized


def k_harmonic_operator(mesh, k: int = 2, element="p1", **params) -> sp.csr_matrix:
    """(n, n) Q_k = K (M⁻¹ K)^(k−1): symmetric positive semi-definite, constants in its null
    space. M is the element's lumped mass where it is diagonal, else the row sums of its
    consistent mass (diamond's lumped mass couples vertices)."""
    if not (isinstance(k, (int, np.integer)) and not isinstance(k, bool) and 1 <= k <= 5):
        raise ElementError(f"k_harmonic: k must be an integer from 1 (harmonic) to 5, got {k!r}")
    el = vertex_element(mesh, element, "k_harmonic", **params)
    K = stiffness(mesh, el).tocsr()
    if k == 1:
        return K
    M = mass(mesh, el, lumped=True)
    d = M.diagonal()
    if abs(M - sp.diags(d)).max() > 0:
        d = np.asarray(mass(mesh, el).sum(axis=1)).ravel()
    if (d <= 0).any():
        raise ElementError(f"k_harmonic: element {el.name!r} gives vertex {int(np.flatnonzero(d <= 0)[0])} no "
                           "positive mass (drop unused vertices)")
    MiK = sp.diags(1.0 / d) @ K
    Q = K
    for _ in range(k - 1):
        Q = Q @ MiK
    Q = Q.tocsr()
    return ((Q + Q.T) * 0.5).tocsr()  # symmetric up to round-off: make it exactly so


def k_harmonic(mesh, fixed, values, k: int = 2, element="p1", **params) -> np.ndarray:
    """The k-harmonic interpolant of ``values`` at the ``fixed`` vertices (as
    ``igl.harmonic(V, F, b, bc, k)``, with any element).

    Parameters
    ----------
    fixed : (b,) vertex indices, each once
    values : (b,) or (b, c) values there (c fields at once: coordinates, weights)
    k : 1 harmonic, 2 biharmonic, 3 triharmonic, ...
    element : "cotan" / "p1" or any element with a stiffness on the vertices

    Returns
    -------
    (n,) or (n, c): the interpolant, equal to ``values`` at ``fixed``.
    """
    n = mesh.n_vertices
    b = np.asarray(fixed, dtype=np.int64).ravel()
    if not len(b):
        raise ElementError("k_harmonic: give at least one fixed vertex (the energy leaves constants free)")
    if b.min() < 0 or b.max() >= n or len(np.unique(b)) != len(b):
        raise ElementError(f"k_harmonic: fixed must be distinct vertex indices in [0, {n - 1}]")
    v = np.asarray(values, dtype=float)
    if v.shape[0] != len(b) or not np.isfinite(v).all():
        raise ElementError(f"k_harmonic: values must be finite with one row per fixed vertex ({len(b)}), got "
                           f"shape {v.shape}")
    Q = k_harmonic_operator(mesh, k, element, **params)
    free = np.setdiff1d(np.arange(n), b)
    out = np.zeros((n,) + v.shape[1:])
    out[b] = v
    if len(free):
        out[free] = factorized(Q[free][:, free].tocsc())(-(Q[free][:, b] @ v))
    return out


def k_harmonic_deformation(mesh, fixed, targets, k: int = 2, element="p1", **params) -> np.ndarray:
    """(n, d) new positions: the fixed vertices at ``targets``, the others moved by the
    k-harmonic interpolant of the displacement (Botsch & Kobbelt 2004): anchors are fixed
    vertices whose target is their position, handles those that move."""
    X = np.asarray(mesh.points, dtype=float)
    b = np.asarray(fixed, dtype=np.int64).ravel()
    T = np.asarray(targets, dtype=float)
    if T.shape != (len(b), X.shape[1]):
        raise ElementError(f"k_harmonic_deformation: targets must be ({len(b)}, {X.shape[1]}), got {T.shape}")
    return X + k_harmonic(mesh, b, T - X[b], k, element, **params)

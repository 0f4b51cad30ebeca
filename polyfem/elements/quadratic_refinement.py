"""The quadratic virtual refinement of a polygon (Bunge, Herholz, Sorkine-Hornung, Botsch &
Kazhdan 2022, Sec. 4): the prolongation of its corners and edge midpoints onto the P2 nodes
of the fan about its virtual vertex, by the gradient-jump energy across the spokes. Shared
geometry of :mod:`polyfem.elements.vr2_polygon` and :mod:`polyfem.elements.vr2_polyhedron`
(whose faces carry these 2D solves)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from polyfem.elements.lagrange import TRI_EDGES, p2_gradient_coefficients, p2_stiffness_tensor, p2_values
from polyfem.elements.quadrature import TRI_GAUSS6_BARY, TRI_GAUSS6_W, TRI_MIDPOINTS_BARY
from polyfem.elements.polygon import fan_triangles

_GAUSS2 = 0.5 + np.array([-0.5, 0.5]) / np.sqrt(3.0)  # 2-point Gauss on [0, 1]: the jumps are linear
# the P2 gradients at the 2 Gauss points of edge (0, 2) (from x_t to c) and of edge (1, 2),
# in terms of the barycentric gradients, and the P2 stiffness as a map of their Gram matrix
_ON02 = p2_gradient_coefficients(np.stack([1 - _GAUSS2, np.zeros(2), _GAUSS2], axis=1), TRI_EDGES)
_ON12 = p2_gradient_coefficients(np.stack([np.zeros(2), 1 - _GAUSS2, _GAUSS2], axis=1), TRI_EDGES)
_TRI_STIFFNESS = p2_stiffness_tensor(TRI_MIDPOINTS_BARY, np.full(3, 1 / 3), TRI_EDGES)
KERNEL_RTOL = 1e-10  # eigenvalues of the jump energy below this (relative) span its kernel


def fan_nodes(k: int) -> np.ndarray:
    """(k, 6) the fan nodes of the P2 nodes of fan triangle t = (x_t, x_{t+1}, c), in the
    order corners, then edges (0,1), (1,2), (0,2). Fan nodes: corners 0..k−1, edge
    midpoints k..2k−1 (edge t joins corners t and t+1), the virtual vertex 2k, spoke
    midpoints 2k+1..3k (spoke t joins corner t and the virtual vertex)."""
    t = np.arange(k)
    t1 = (t + 1) % k
    return np.stack([t, t1, np.full(k, 2 * k), k + t, 2 * k + 1 + t1, 2 * k + 1 + t], axis=1)


def _scatter_fan(blocks: np.ndarray, fan: np.ndarray, N: int) -> np.ndarray:
    """Σ_t of the triangles' (m, k, 6, 6) blocks at their fan nodes: (m, N, N). A loop over
    the k triangles of a polygon (not over cells); the 6 nodes of one triangle are distinct."""
    m, k = blocks.shape[:2]
    out = np.zeros((m, N, N))
    for t in range(k):
        out[:, fan[t][:, None], fan[t][None, :]] += blocks[:, t]
    return out


def p2_reference_mass() -> np.ndarray:
    """(6, 6) the P2 mass of a triangle of unit area (corners, then edges (0,1), (1,2), (0,2))."""
    v = p2_values(TRI_GAUSS6_BARY, TRI_EDGES)
    return np.einsum("q,qi,qj->ij", TRI_GAUSS6_W, v, v)


LINEAR_PRECISION = ("never", "auto", "always")
PLANARITY_RTOL = 1e-6  # auto: constrain faces whose corners leave their best-fit plane by more (of the diameter)


def non_planar(x: np.ndarray, rtol: float = PLANARITY_RTOL) -> np.ndarray:
    """(m,) polygons ``x`` (m, k, D) whose corners leave their best-fit plane by more than
    ``rtol`` times their diameter (always False in 2D)."""
    if x.shape[2] == 2:
        return np.zeros(len(x), dtype=bool)
    y = x - x.mean(axis=1, keepdims=True)
    sv = np.linalg.svd(y, compute_uv=False)  # (m, 3): the smallest measures the bending
    diam = np.linalg.norm(y, axis=2).max(axis=1)
    return sv[:, 2] / np.sqrt(x.shape[1]) > rtol * diam


def constrained_polygons(x: np.ndarray, linear_precision: str) -> np.ndarray:
    """(m,) the polygons ``x`` (m, k, D) that get the hard constraints under
    ``linear_precision``: never | auto (the non-planar ones) | always."""
    if linear_precision == "always":
        return np.ones(len(x), dtype=bool)
    if linear_precision == "never":
        return np.zeros(len(x), dtype=bool)
    return non_planar(x)


@dataclass
class QuadraticFan:
    """The prolongation of quadratic virtual refinement on m polygons of k corners and their
    fans' P2 data (:func:`quadratic_prolongation`).

    Attributes
    ----------
    P : (m, 3k+1, C) fan-node values of the C coarse basis functions (corners, then edge
        midpoints, then the virtual vertex if it is a coarse node: C = 2k or 2k + 1); rows
        0..C−1 are the identity
    tri : (m, k, 3, D) the fan triangles
    G : (m, k, D, 3) their barycentric gradients
    area : (m, k) their areas
    K, M : (m, 3k+1, 3k+1) the fan's P2 stiffness and mass
    """

    P: np.ndarray
    tri: np.ndarray
    G: np.ndarray
    area: np.ndarray
    K: np.ndarray
    M: np.ndarray


def quadratic_prolongation(x: np.ndarray, w: np.ndarray, constrain: np.ndarray | None = None,
                           face_point: bool = False) -> QuadraticFan:
    """The prolongation of quadratic virtual refinement and the fan's P2 data.

    Parameters
    ----------
    x : (m, k, D) polygon corners
    w : (m, k) affine weights of the virtual vertices
    constrain : (m,) bool, optional
        Polygons whose fine nodes must reproduce constants and linear functions exactly (hard
        constraints; on planar polygons both hold without them)
    face_point : bool
        The virtual vertex is a coarse node too (a DoF of the face): the spoke midpoints
        then reproduce every quadratic of the ambient space that the 2k + 1 coarse values
        determine (:func:`quadratically_precise`); ``constrain`` is not used

    Returns
    -------
    QuadraticFan (``face_point``: C = 2k + 1 coarse nodes, else 2k)
    """
    m, k, D = x.shape
    tri, G, area = fan_triangles(x, w)
    c = tri[:, 0, 2]
    N, C = 3 * k + 1, 2 * k + int(face_point)
    fan = fan_nodes(k)
    # Dirichlet energy and mass of the fan (exact: degree-2 rule on the linear gradients),
    # the stiffness as a linear map of the Gram matrix S = Gᵀ G of the barycentric gradients
    S = np.matmul(np.swapaxes(G, 2, 3), G)  # (m, k, 3, 3)
    Kt = (S.reshape(m * k, 9) @ _TRI_STIFFNESS).reshape(m, k, 6, 6) * area[:, :, None, None]
    Kfan = _scatter_fan(Kt, fan, N)
    Mfan = _scatter_fan(area[:, :, None, None] * p2_reference_mass(), fan, N)
    # normal-derivative jumps across the spokes: spoke t is edge (0,2) of triangle t and
    # edge (1,2) of triangle t−1; with the outward normal n = −∇λ_o/|∇λ_o| of the edge
    # opposite corner o, ∂φ_j/∂n = −Σ_c C_jc S_co / √S_oo
    d02 = np.einsum("mkc,gjc->mkgj", S[..., 1], _ON02) * (-1.0 / np.sqrt(S[..., 1, 1]))[:, :, None, None]
    d12 = np.einsum("mkc,gjc->mkgj", S[..., 0], _ON12) * (-1.0 / np.sqrt(S[..., 0, 0]))[:, :, None, None]
    # the jumps at the two Gauss points of every spoke, scaled by √(weight · length)
    scale = np.sqrt(0.5 * np.linalg.norm(x - c[:, None, :], axis=2))  # (m, k)
    J = np.zeros((m, k, 2, N))
    for t in range(k):
        Jt = J[:, t]  # a view: (m, 2, N)
        Jt[:, :, fan[t]] += d02[:, t] * scale[:, t, None, None]
        Jt[:, :, fan[t - 1]] += d12[:, t - 1] * scale[:, t, None, None]
    J = J.reshape(m, 2 * k, N)
    E = np.matmul(np.swapaxes(J, 1, 2), J)
    X = least_jump_rows(E, Kfan, C)
    if face_point:
        X = quadratically_precise(X, tri, k)
    elif constrain is not None and constrain.any():
        X[constrain] = linearly_precise(X[constrain], tri[constrain], k)
    P = np.concatenate([np.broadcast_to(np.eye(C), (m, C, C)), X], axis=1)
    return QuadraticFan(P, tri, G, area, Kfan, Mfan)


def linearly_precise(X: np.ndarray, tri: np.ndarray, k: int) -> np.ndarray:
    """The minimizer under the hard constraints Σ_c X[i, c] (1, p_c) = (1, p_i) for every fine
    node i (partition of unity and linear precision).

    All coarse columns share one quadratic form Q and the constraints act on the rows, so
    the Lagrange conditions give X* = X − R (HᵀH)⁺ Hᵀ with H = [1, p_c] (coarse, homogeneous
    positions) and R = X H − [1, p_i], independent of Q: the unconstrained minimizer
    projected onto the constraints (a pseudo-inverse where the coarse nodes span less than
    their dimension).

    Parameters
    ----------
    X : (m, k+1, 2k) fine rows; tri : (m, k, 3, D) the fan triangles
    """
    x = tri[:, :, 0]  # corners
    c = tri[:, 0, 2]
    coarse = np.concatenate([x, 0.5 * (x + np.roll(x, -1, axis=1))], axis=1)  # (m, 2k, D)
    fine = np.concatenate([c[:, None], 0.5 * (x + c[:, None])], axis=1)  # (m, k+1, D)
    H = np.concatenate([np.ones(coarse.shape[:2] + (1,)), coarse], axis=2)
    Hf = np.concatenate([np.ones(fine.shape[:2] + (1,)), fine], axis=2)
    R = np.matmul(X, H) - Hf
    return X - np.matmul(R, np.linalg.pinv(H))


QUADRATIC_RCOND = 1e-9  # singular values of the scaled quadratic evaluations below this (relative) are dropped


def quadratically_precise(X: np.ndarray, tri: np.ndarray, k: int) -> np.ndarray:
    """The spoke rows X (m, k, 2k+1) of polygons whose virtual vertex is a coarse node,
    projected so that they reproduce the quadratics of the ambient space (10 in 3D):
    X* = X − (X H − H_f) H⁺ with H the monomials of degree ≤ 2 at the coarse nodes
    (corners, edge midpoints, virtual vertex) and H_f at the spoke midpoints, as in
    :func:`linearly_precise`.

    Why: on a non-planar polygon the fan is not flat, the spokes' gradient jumps do not
    vanish for the restriction of a quadratic, and the minimizer misses it by O(h²) at the
    spoke midpoints, which costs one order in H1 (the loss of serendipity-type spaces on
    non-affine cells, Arnold, Boffi & Falk 2002). With the virtual vertex as a value the
    2k + 1 coarse values determine a quadratic up to those that vanish at all coarse
    nodes: for k ≥ 5 there are none generically; for k = 4 there is one (the product of
    the planes of two opposite corner triangles), and it vanishes on the whole fan when
    the virtual vertex is the midpoint of the diagonal shared by those triangles, which
    is where :mod:`polyfem.elements.vr2_polyhedron` puts it. The rows keep the jump
    minimizer's choice in what the constraints leave free (k ≥ 5). Constants and linears
    hold exactly in any case; quadratics that the coarse values cannot fix (a
    quadrilateral's point off its diagonals) in least squares.
    """
    x = tri[:, :, 0]
    c = tri[:, 0, 2]
    coarse = np.concatenate([x, 0.5 * (x + np.roll(x, -1, axis=1)), c[:, None]], axis=1)  # (m, 2k+1, D)
    fine = 0.5 * (x + c[:, None])  # spoke t joins corner t and the virtual vertex
    scale = np.linalg.norm(x - c[:, None], axis=2).max(axis=1)[:, None, None]
    H, Hf = quadratic_monomials((coarse - c[:, None]) / scale), quadratic_monomials((fine - c[:, None]) / scale)
    D = x.shape[2]
    # first the constants and linears, exactly (the coarse nodes span the space); then the
    # quadratics in least squares by corrections that keep them: rows in the orthogonal
    # complement N of the linears' values. Where the quadratics are consistent (k ≥ 5, a
    # quadrilateral's point on a diagonal) they hold exactly, else as nearly as they can.
    Hl, Hq, Hfl, Hfq = H[..., :D + 1], H[..., D + 1:], Hf[..., :D + 1], Hf[..., D + 1:]
    X = X - np.matmul(np.matmul(X, Hl) - Hfl, np.linalg.pinv(Hl))
    U = np.linalg.svd(Hl, full_matrices=True)[0]
    N = np.swapaxes(U[:, :, D + 1:], 1, 2)  # (m, C − D − 1, C)
    R = np.matmul(X, Hq) - Hfq
    return X - np.matmul(np.matmul(R, np.linalg.pinv(np.matmul(N, Hq), rcond=QUADRATIC_RCOND)), N)


def quadratic_monomials(y: np.ndarray) -> np.ndarray:
    """(..., n, 1 + D + D(D+1)/2) the monomials 1, y_i, y_i y_j (i ≤ j) at points y (..., n, D)."""
    D = y.shape[-1]
    i, j = np.triu_indices(D)
    return np.concatenate([np.ones(y.shape[:-1] + (1,)), y, y[..., i] * y[..., j]], axis=-1)


def least_jump_rows(E: np.ndarray, K: np.ndarray, nc: int) -> np.ndarray:
    """The fine-node values X minimizing the energy of [I; X] (stacks of energies E (m, N, N)
    over nodes ordered coarse first, nc of them): per coarse column x = −Q⁺ L on the image of
    Q = E_ff, then the member of the kernel of Q with the least energy K (the Dirichlet
    energy), as the authors' code does.

    Returns
    -------
    (m, N − nc, nc)
    """
    fine, coarse = slice(nc, None), slice(0, nc)
    Q, L = E[:, fine, fine], E[:, fine, coarse]
    lam, V = np.linalg.eigh(Q)
    img = lam > KERNEL_RTOL * np.maximum(lam[:, -1:], 1e-300)
    inv = np.where(img, 1.0 / np.where(img, lam, 1.0), 0.0)
    X = -np.matmul(V * inv[:, None, :], np.matmul(np.swapaxes(V, 1, 2), L))
    if not img.all():  # the least Dirichlet energy member of the kernel
        Vk = V * (~img)[:, None, :]
        kQ, kL = K[:, fine, fine], K[:, fine, coarse]
        A = np.matmul(np.swapaxes(Vk, 1, 2), np.matmul(kQ, Vk)) + np.eye(Q.shape[1])[None] * img[:, None, :]
        X = X + np.matmul(Vk, np.linalg.solve(A, -np.matmul(np.swapaxes(Vk, 1, 2), kL + np.matmul(kQ, X))))
    return X


def restricted(P: np.ndarray, A: np.ndarray, identity_rows: int = 0) -> np.ndarray:
    """Pᵀ A P for stacks P (m, N, C), A (m, N, N): (m, C, C), symmetrized. If the first
    ``identity_rows`` rows of P are the identity (coarse nodes first), they are not multiplied."""
    i = identity_rows
    AP = np.matmul(A[:, :, i:], P[:, i:]) if i else np.matmul(A, P)
    if i:
        AP[:, :, :i] += A[:, :, :i]
    B = np.matmul(np.swapaxes(P[:, i:], 1, 2), AP[:, i:]) if i else np.matmul(np.swapaxes(P, 1, 2), AP)
    if i:
        B[:, :i] += AP[:, :i]
    return 0.5 * (B + np.swapaxes(B, 1, 2))

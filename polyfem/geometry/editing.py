"""Laplacian mesh editing (Sorkine, Cohen-Or, Lipman, Alexa, Rössl & Seidel 2004,
*Laplacian surface editing*; the differential coordinates of Alexa 2003): keep the
differential coordinates δ = L x of the input while anchors stay and handles move,

    min_x' ‖L x' − δ‖² + Σ_c w_c² ‖x'_c − c‖²,

in the least-squares sense (Sec. 3). With ``weights=None`` the constraints are hard (the
constrained vertices are eliminated); with weights they are soft. The normal-equation
matrix is factorized once (CHOLMOD when installed): every :meth:`deform` is a
back-substitution. ``rotations="arap"`` makes the edit rotation-invariant by the
local–global iteration of as-rigid-as-possible editing (Sorkine & Alexa 2007, Sec. 2–3)
with cotan edge weights: per-vertex best rotations (batched SVDs), then the same factor.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from polyfem.assembly import stiffness
from polyfem.errors import ElementError
from polyfem.geometry.geodesics import heat_geodesics
from polyfem.geometry.laplacians import laplacian
from polyfem.solvers import factorized


def _vertex_set(mesh, vertices, what: str) -> np.ndarray:
    """The vertex indices in the caller's order (the handles' positions of :meth:`deform`
    follow it); ElementError for an index out of range or given twice."""
    v = np.atleast_1d(np.asarray(vertices, dtype=np.int64)).ravel()
    if len(v) and (v.min() < 0 or v.max() >= mesh.n_vertices):
        raise ElementError(f"LaplacianEditor: {what} must be vertex indices in [0, {mesh.n_vertices - 1}]")
    u, first, counts = np.unique(v, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = u[counts > 1]
        raise ElementError(f"LaplacianEditor: {what} lists vertex {int(dup[0])} more than once "
                           f"({len(dup)} repeated); give each vertex once")
    return v


class LaplacianEditor:
    """Deform a mesh by moving ``handles`` while ``anchors`` stay.

    Parameters
    ----------
    mesh : surface (or planar) Mesh
    anchors, handles : vertex indices (disjoint, each once), in the order the caller
        chooses: ``deform`` takes the handles' positions in the order of ``handles``
    element : "cotan" (p1), "uniform", "mean_value" or any element with a diagonal lumped mass
    weights : None (hard constraints), a number, one weight per constraint vertex (anchors
        first, then handles, in their given order; the anchors added by ``roi`` last, sorted), or "geodesic": 1 + d / max d with d the heat-method
        distance from the handles (anchors far from the handle hold harder); scaled by the
        median ``|L_ii|`` so that 1 balances the two terms
    rotations : "none" (linear Laplacian editing) or "arap"
    roi : optional region of interest (vertex set): every vertex outside it is an anchor too
    """

    def __init__(self, mesh, anchors, handles, element="cotan", weights=None, rotations: str = "none",
                 iterations: int = 10, roi=None):
        if rotations not in ("none", "arap"):
            raise ElementError(f"LaplacianEditor: rotations must be 'none' or 'arap', got {rotations!r}")
        self.mesh = mesh
        self.anchors = _vertex_set(mesh, anchors, "anchors")
        self.handles = _vertex_set(mesh, handles, "handles")
        if roi is not None:
            outside = np.setdiff1d(np.arange(mesh.n_vertices), _vertex_set(mesh, roi, "roi"))
            extra = np.setdiff1d(outside, np.union1d(self.anchors, self.handles))
            self.anchors = np.concatenate([self.anchors, extra])
        if np.intersect1d(self.anchors, self.handles).size:
            raise ElementError("LaplacianEditor: a vertex cannot be both an anchor and a handle")
        if len(self.anchors) + len(self.handles) == 0:
            raise ElementError("LaplacianEditor: give at least one anchor or handle")
        self.c = np.concatenate([self.anchors, self.handles])
        n = mesh.n_vertices
        self.X = np.array(mesh.points, dtype=float)
        self.L = laplacian(mesh, element).tocsr()
        self.delta = self.L @ self.X
        self.rotations, self.iterations = rotations, int(iterations)
        if rotations == "arap":
            Kc = stiffness(mesh, "p1").tocoo()  # cotan weights w_ij = −K_ij
            off = Kc.row != Kc.col
            self._i, self._j, self._w = Kc.row[off], Kc.col[off], -Kc.data[off]
            self.L = (-stiffness(mesh, "p1")).tocsr()  # ARAP's global step: the cotan Laplacian
        L = self.L
        if weights is None:
            self.free = np.setdiff1d(np.arange(n), self.c)
            Lf = L[:, self.free]
            self._Lc = L[:, self.c]
            self._LfT = Lf.T.tocsr()
            self._solve = factorized((self._LfT @ Lf).tocsc())
            self._w2 = None
        else:
            if isinstance(weights, str):
                if weights != "geodesic" or not len(self.handles):
                    raise ElementError(f"LaplacianEditor: weights must be a number, one per constraint or 'geodesic' "
                                       f"(with handles), got {weights!r}")
                d = heat_geodesics(mesh, self.handles)
                weights = 1.0 + d[self.c] / max(d.max(), 1e-300)
            w = np.broadcast_to(np.asarray(weights, dtype=float), (len(self.c),)).copy()
            if not (np.isfinite(w).all() and (w > 0).all()):
                raise ElementError("LaplacianEditor: weights must be positive numbers (one, or one per constraint)")
            w *= np.median(np.abs(L.diagonal()))
            self._w2 = np.zeros(n)
            self._w2[self.c] = w**2
            self._LT = L.T.tocsr()
            self._solve = factorized((self._LT @ L + sp.diags(self._w2)).tocsc())

    def _least_squares(self, target_delta: np.ndarray, C: np.ndarray) -> np.ndarray:
        X = np.zeros_like(self.X)
        if self._w2 is None:
            X[self.c] = C
            X[self.free] = self._solve(self._LfT @ (target_delta - self._Lc @ C))
        else:
            rhs = self._LT @ target_delta
            rhs[self.c] += self._w2[self.c, None] * C
            X = self._solve(rhs)
        return X

    def deform(self, handle_positions, start=None, iterations: int | None = None) -> np.ndarray:
        """(n, D) new positions with the handles at ``handle_positions`` (len(handles), D).

        With ``rotations="arap"``, ``start`` (n, D) is the first guess of the local–global
        iteration (default: the linear edit) and ``iterations`` overrides the editor's count:
        an interactive drag continues from the previous frame with a few iterations."""
        H = np.asarray(handle_positions, dtype=float)
        if H.shape != (len(self.handles), self.X.shape[1]):
            raise ElementError(f"LaplacianEditor.deform: handle_positions must be ({len(self.handles)}, "
                               f"{self.X.shape[1]}), got {H.shape}")
        C = np.concatenate([self.X[self.anchors], H])
        if self.rotations == "none":
            return self._least_squares(self.delta, C)
        if start is None:
            X = self._least_squares(self.L @ self.X, C)
        else:
            X = np.asarray(start, dtype=float)
            if X.shape != self.X.shape:
                raise ElementError(f"LaplacianEditor.deform: start must be {self.X.shape}, got {X.shape}")
        for _ in range(self.iterations if iterations is None else int(iterations)):
            X = self._least_squares(self._arap_rhs(X), C)
        return X

    def translation_field(self) -> np.ndarray:
        """(n,) the displacement of every vertex per unit translation of all handles together.

        Linear editing (``rotations="none"``) is linear in the constraint positions and acts on
        each coordinate alike, so moving every handle by d gives ``X + field[:, None] * d``
        (the anchors' entries are 0, the handles' 1): one back-substitution for the whole
        drag, each frame an O(n) update."""
        if self.rotations != "none":
            raise ElementError("LaplacianEditor.translation_field: ARAP editing is not linear in the handles' "
                               "positions; call deform")
        C = np.zeros((len(self.c), 1))
        C[len(self.anchors):] = 1.0
        return self._least_squares(np.zeros((self.X.shape[0], 1)), C)[:, 0]

    def _arap_rhs(self, Y: np.ndarray) -> np.ndarray:
        """The right-hand side Σ_j w_ij/2 (R_i + R_j)(x_i − x_j) of ARAP's global step, with
        the best rotations R_i of the current positions (Sorkine & Alexa 2007, Eq. 5, 9)."""
        i, j, w = self._i, self._j, self._w
        n, d = self.X.shape
        e0 = self.X[i] - self.X[j]
        e1 = Y[i] - Y[j]
        outer = (w[:, None, None] * e0[:, :, None] * e1[:, None, :]).reshape(len(i), d * d)
        S = np.stack([np.bincount(i, outer[:, c], minlength=n) for c in range(d * d)], 1).reshape(n, d, d)
        U, _, Vt = np.linalg.svd(S)
        R = np.einsum("nji,nkj->nik", Vt, U)  # V Uᵀ
        flip = np.linalg.det(R) < 0
        if flip.any():
            U[flip, :, -1] *= -1
            R[flip] = np.einsum("nji,nkj->nik", Vt[flip], U[flip])
        b = 0.5 * w[:, None] * np.einsum("nij,nj->ni", R[i] + R[j], e0)
        out = np.stack([np.bincount(i, b[:, c], minlength=n) for c in range(d)], 1)
        return -out  # the global step solves (−K) x = b with L = −K

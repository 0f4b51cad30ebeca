"""The properties of a discrete Laplacian (Wardetzky, Mathur, Kälberer & Grinspun 2007,
*Discrete Laplace operators: no free lunch*, Sec. 2; the table of the "Laplace–Beltrami in
the wild" notes), measured on a mesh rather than typed:

- ``SYM``: the operator's weights are symmetric (K = Kᵀ for the elements; the rows of L for
  uniform and mean value);
- ``LOC``: it couples only vertices of a common face;
- ``LIN``: linear precision, L x = 0 at interior vertices of a planar mesh (``None`` on
  surfaces);
- ``POS``: non-negative weights (no positive off-diagonal entry in K, no negative one in L);
- ``PSD``: K is positive semi-definite (the smallest eigenvalue ≥ −1e-10 of the largest;
  ``None`` for the operators without a weak form);
- ``CON``: the measured rate of a Dirichlet problem under refinement, given a family
  (:func:`convergence_rate`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from polyfem.assembly import mass, stiffness
from polyfem.elements import get_element
from polyfem.errors import PolyfemError
from polyfem.geometry.laplacians import OPERATOR_NAMES, laplacian, vertex_element
from polyfem.problems import Poisson
from polyfem.lazy import lazy_module

ex = lazy_module("polyfem.expressions")  # loaded with the first expression (start-up time)
sympy = lazy_module("sympy")  # loaded with the first expression (start-up time)

PROPERTY_KEYS = ("SYM", "LOC", "LIN", "POS", "PSD")


def _face_pairs(mesh) -> sp.csr_matrix:
    """(n, n) pattern of the vertex pairs that share a face."""
    n = mesh.n_vertices
    rows, cols = [], []
    for k, (_, block) in mesh.faces.groups().items():
        rows.append(np.repeat(block, k, axis=1).ravel())
        cols.append(np.tile(block, (1, k)).ravel())
    r, c = np.concatenate(rows), np.concatenate(cols)
    return sp.coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n)).tocsr()


def _smallest_eigenvalue(K: sp.csr_matrix) -> float:
    n = K.shape[0]
    if n <= 3000:
        return float(np.linalg.eigvalsh(K.toarray())[0])
    shift = 1e-8 * abs(K).max()
    return float(spla.eigsh((K + shift * sp.identity(n)).tocsc(), k=1, sigma=0, which="LM",
                            return_eigenvectors=False)[0] - shift)


def operator_properties(mesh, element="p1", **params) -> dict:
    """SYM, LOC, LIN, POS and PSD of an operator on ``mesh`` (see the module docstring),
    with the figures behind them.

    Parameters
    ----------
    mesh : Mesh (planar or surface; LIN only on planar meshes)
    element : "uniform", "mean_value", "cotan" or any element name

    Returns
    -------
    dict: the five flags (bool, or None where a property does not apply), and
    ``asymmetry`` (max ``|K − Kᵀ|`` / max ``|K|``), ``nonlocal`` (entries outside common faces),
    ``linear_residual`` (max ``|L x|`` at interior vertices over max ``|L|`` · extent),
    ``positive_offdiagonal`` (count of wrong-signed weights), ``min_eigenvalue`` (of K,
    relative to its largest entry).
    """
    weak = element not in OPERATOR_NAMES
    if weak:
        el = vertex_element(mesh, element, "operator_properties", **params)
        A = stiffness(mesh, el).tocsr()
        sign = -1.0  # off-diagonal weights of K are −w_ij
    else:
        A = laplacian(mesh, element)
        sign = 1.0
    scale = abs(A).max()
    out = {}
    out["asymmetry"] = float(abs(A - A.T).max() / scale) if scale else 0.0
    out["SYM"] = bool(out["asymmetry"] <= 1e-12)
    off = A - sp.diags(A.diagonal())
    off.eliminate_zeros()
    tol = 1e-12 * scale
    big = off.multiply(abs(off) > tol)
    outside = big - big.multiply(_face_pairs(mesh) > 0)
    outside.eliminate_zeros()
    out["nonlocal"] = int(outside.nnz)
    out["LOC"] = outside.nnz == 0
    wrong = (sign * off.data) < -tol
    out["positive_offdiagonal"] = int(wrong.sum())
    out["POS"] = not bool(wrong.any())
    if mesh.kind == "planar":
        inner = np.flatnonzero(~mesh.is_boundary_vertex)
        X = mesh.points
        ext = float(np.ptp(X, axis=0).max())
        L = laplacian(mesh, element, **params) if weak and _diagonal_lumped(mesh, element, params) else A
        r = max(float(abs((L @ X[:, d])[inner]).max()) if len(inner) else 0.0 for d in range(2))
        out["linear_residual"] = r / (abs(L).max() * ext)
        out["LIN"] = bool(out["linear_residual"] <= 1e-10)
    else:
        out["linear_residual"], out["LIN"] = None, None
    if weak:
        lam = _smallest_eigenvalue(A)
        out["min_eigenvalue"] = lam / scale
        out["PSD"] = bool(lam >= -1e-10 * scale)
    else:
        out["min_eigenvalue"], out["PSD"] = None, None
    return out


def _diagonal_lumped(mesh, element, params) -> bool:
    try:
        M = mass(mesh, "p1" if element == "cotan" else element, lumped=True, **params)
    except PolyfemError:  # families without a mass: K itself
        return False
    return abs(M - sp.diags(M.diagonal())).max() == 0 and (M.diagonal() > 0).all()


def convergence_rate(meshes, element="p1", exact="sin(pi*x)*sinh(pi*y)", **params) -> float:
    """The rate of the nodal RMSE of −Δu = f with Dirichlet data (u exact) over ``meshes``
    (planar, refined by halving h), by least squares of log error against log h."""
    errs, hs = [], []
    for m in meshes:
        if element in OPERATOR_NAMES:  # no weak form: −L u = f at the interior vertices
            u, f = _exact_and_source(exact)
            X = m.points
            ue, fe = u(X[:, 0], X[:, 1]), f(X[:, 0], X[:, 1])
            L = laplacian(m, element)
            b = m.is_boundary_vertex
            i = np.flatnonzero(~b)
            uh = ue.copy()
            uh[i] = spla.spsolve(L[i][:, i].tocsc(), -fe[i] - L[i][:, np.flatnonzero(b)] @ ue[b])
            errs.append(float(np.sqrt(np.mean((uh - ue) ** 2))))
        else:
            s = Poisson(exact=exact).solve(m, get_element("p1" if element == "cotan" else element, m, **params))
            errs.append(s.errors["rmse"])
        hs.append(float(m.mean_edge_length))
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def _exact_and_source(exact: str):
    """u and f = −Δu of a planar expression, as numpy functions of (x, y)."""
    x, y = sympy.symbols("x y")
    u = ex.parse(exact, "exact")
    f = -(sympy.diff(u, x, 2) + sympy.diff(u, y, 2))
    return (np.vectorize(sympy.lambdify((x, y), u, "numpy"), otypes=[float]),
            np.vectorize(sympy.lambdify((x, y), f, "numpy"), otypes=[float]))


def property_table(meshes: dict, elements: list) -> list[dict]:
    """One row per (mesh name, element): :func:`operator_properties` and the flags."""
    rows = []
    for mname, mesh in meshes.items():
        for el in elements:
            name, params = (el, {}) if isinstance(el, str) else (el[0], dict(el[1]))
            p = operator_properties(mesh, name, **params)
            rows.append({"mesh": mname, "element": name if not params else f"{name} {params}", **p})
    return rows

"""Symbolic expressions in x, y, z (sympy): exact solutions, data, boundary selections.

Manufactured solutions are differentiated symbolically: f = −Δu, ∇u, and on surfaces given
by an implicit function φ the Laplace–Beltrami operator of the extension u,
Δ_Γ u = Δu − nᵀ(∇²u)n − (∇·n)(n·∇u) with n = ∇φ/|∇φ|.
Expressions are parsed with sympy's ``parse_expr`` (``^`` means power); case files are
code: run only cases you trust.
"""

from __future__ import annotations

import functools

import numpy as np
import sympy
from sympy.parsing.sympy_parser import convert_xor, parse_expr, standard_transformations

from polyfem.errors import ExpressionError

X, Y, Z = sympy.symbols("x y z", real=True)
NX, NY, NZ = sympy.symbols("nx ny nz", real=True)
COORDS = (X, Y, Z)
_LOCALS = {"x": X, "y": Y, "z": Z, "nx": NX, "ny": NY, "nz": NZ, "pi": sympy.pi, "e": sympy.E}
_TRANSFORMS = standard_transformations + (convert_xor,)


def parse(expr, key: str, allow_normal: bool = False) -> sympy.Expr:
    """Parse a number or string into a sympy expression of x, y, z (and nx, ny, nz when
    ``allow_normal``). ``key`` names the case entry in error messages."""
    if isinstance(expr, bool):
        return sympy.true if expr else sympy.false
    if isinstance(expr, (int, float)):
        return sympy.Float(expr) if isinstance(expr, float) else sympy.Integer(expr)
    if isinstance(expr, sympy.Basic):
        out = expr
    elif isinstance(expr, str):
        if not expr.strip():
            raise ExpressionError(f"{key}: empty expression")
        try:
            out = parse_expr(expr, local_dict=dict(_LOCALS), transformations=_TRANSFORMS, evaluate=True)
        except Exception as exc:  # sympy raises SyntaxError, TokenError, TypeError, ...
            raise ExpressionError(f"{key}: cannot parse {expr!r} ({type(exc).__name__}: {exc})") from None
    else:
        raise ExpressionError(f"{key}: expected an expression string or a number, got {type(expr).__name__}")
    allowed = {X, Y, Z} | ({NX, NY, NZ} if allow_normal else set())
    free = getattr(out, "free_symbols", set())
    unknown = sorted(str(s) for s in free - allowed)
    if unknown:
        names = "x, y, z" + (", nx, ny, nz" if allow_normal else "")
        raise ExpressionError(f"{key}: unknown symbol {unknown[0]!r} in {expr!r}; expressions may use {names}")
    if isinstance(out, sympy.Basic) and out.atoms(sympy.core.function.AppliedUndef):
        f = sorted(str(a.func) for a in out.atoms(sympy.core.function.AppliedUndef))[0]
        raise ExpressionError(f"{key}: unknown function {f!r} in {expr!r}")
    return out


@functools.lru_cache(maxsize=512)
def _compiled(expr: sympy.Expr):
    """The numpy function of ``expr`` (x, y, z, nx, ny, nz): compiled once per expression,
    as the error norms evaluate the same expressions on every batch."""
    return sympy.lambdify((X, Y, Z, NX, NY, NZ), expr, modules="numpy")


def evaluate(expr: sympy.Expr, points: np.ndarray, normals: np.ndarray | None = None, key: str = "expression") -> np.ndarray:
    """Values of ``expr`` at ``points`` (n, D) (optionally with unit ``normals``), as (n,)."""
    n = len(points)
    cols = [points[:, i] if i < points.shape[1] else np.zeros(n) for i in range(3)]
    nrm = [normals[:, i] if normals is not None and i < normals.shape[1] else np.zeros(n) for i in range(3)]
    if isinstance(expr, sympy.logic.boolalg.BooleanAtom):
        return np.full(n, bool(expr))
    f = _compiled(expr)
    with np.errstate(all="ignore"):
        try:
            v = f(*cols, *nrm)
        except Exception as exc:
            raise ExpressionError(f"{key}: cannot evaluate {expr} ({type(exc).__name__}: {exc})") from None
    v = np.broadcast_to(np.asarray(v), (n,)).copy()
    if v.dtype != bool and not np.all(np.isfinite(v)):
        bad = int(np.flatnonzero(~np.isfinite(v))[0])
        raise ExpressionError(f"{key}: {expr} is not finite at point {points[bad].tolist()}")
    return v


@functools.lru_cache(maxsize=256)
def _gradient(u: sympy.Expr, dim: int) -> tuple:
    return tuple(sympy.diff(u, c) for c in COORDS[:dim])


def gradient(u: sympy.Expr, dim: int) -> list[sympy.Expr]:
    """[∂u/∂x, ∂u/∂y, ...] (the first ``dim`` coordinates; cached: the loads and the H1
    error of one case differentiate the same expressions)."""
    return list(_gradient(u, dim))


def laplacian(u: sympy.Expr, dim: int) -> sympy.Expr:
    """Σ ∂²u/∂x_i², as the divergence of the cached gradient (sympy differentiates the
    first derivatives faster than it takes second derivatives of u)."""
    return sum(sympy.diff(g, c) for g, c in zip(_gradient(u, dim), COORDS[:dim]))


def surface_normal(phi: sympy.Expr) -> list[sympy.Expr]:
    g = gradient(phi, 3)
    norm = sympy.sqrt(sum(gi**2 for gi in g))
    return [gi / norm for gi in g]


def laplace_beltrami(u: sympy.Expr, phi: sympy.Expr) -> sympy.Expr:
    """Δ_Γ u on the level set φ = 0 of the extension u (see the module docstring)."""
    n = surface_normal(phi)
    gu = gradient(u, 3)
    hess_nn = sum(sympy.diff(u, COORDS[i], COORDS[j]) * n[i] * n[j] for i in range(3) for j in range(3))
    div_n = sum(sympy.diff(n[i], COORDS[i]) for i in range(3))
    du_dn = sum(gu[i] * n[i] for i in range(3))
    return laplacian(u, 3) - hess_nn - div_n * du_dn


def tangential_gradient(u: sympy.Expr, phi: sympy.Expr) -> list[sympy.Expr]:
    n = surface_normal(phi)
    gu = gradient(u, 3)
    du_dn = sum(gu[i] * n[i] for i in range(3))
    return [gu[i] - du_dn * n[i] for i in range(3)]


def strain_stress(u: list[sympy.Expr], lmbda: float, mu: float):
    """Symbolic strain and stress tensors of a displacement (plane strain in 2D)."""
    d = len(u)
    eps = [[(sympy.diff(u[i], COORDS[j]) + sympy.diff(u[j], COORDS[i])) / 2 for j in range(d)] for i in range(d)]
    tr = sum(eps[i][i] for i in range(d))
    sig = [[lmbda * tr * (1 if i == j else 0) + 2 * mu * eps[i][j] for j in range(d)] for i in range(d)]
    return eps, sig


def body_force(u: list[sympy.Expr], lmbda: float, mu: float) -> list[sympy.Expr]:
    """f = −div σ(u), the body force of a manufactured displacement."""
    _, sig = strain_stress(u, lmbda, mu)
    d = len(u)
    return [-sum(sympy.diff(sig[i][j], COORDS[j]) for j in range(d)) for i in range(d)]

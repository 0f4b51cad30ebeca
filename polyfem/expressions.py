"""Symbolic expressions in x, y, z (sympy): exact solutions, data, boundary selections.

Manufactured solutions are differentiated symbolically: f = −Δu, ∇u, and on surfaces given
by an implicit function φ the Laplace–Beltrami operator of the extension u,
Δ_Γ u = Δu − nᵀ(∇²u)n − (∇·n)(n·∇u) with n = ∇φ/|∇φ|.
Expression text is translated by :mod:`polyfem.expression_parser`, a whitelist over Python's
syntax tree (``^`` means power); nothing in a case file is evaluated as code.
"""

from __future__ import annotations

import functools

import math

import numpy as np
import sympy

from polyfem.errors import ExpressionError
from polyfem.expression_parser import CONSTANTS, FUNCTIONS, translate
from polyfem.text import clip

X, Y, Z = sympy.symbols("x y z", real=True)
NX, NY, NZ = sympy.symbols("nx ny nz", real=True)
COORDS = (X, Y, Z)

# The names an expression may use besides its variables and the case's constants are those
# of polyfem.expression_parser, not all of sympy's: there, E is Euler's number, I the
# imaginary unit, S, N, O, Q are sympy objects, and gamma, beta, zeta are functions; a
# cantilever written with E, I for Young's modulus and the second moment of area would be
# silently wrong. Every other name becomes a plain symbol, an error unless it is a constant.
_VARIABLES = {"x": X, "y": Y, "z": Z, "nx": NX, "ny": NY, "nz": NZ}
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS) | frozenset(_VARIABLES)


#: the most constants a case may define
MAX_CONSTANTS = 1000


def constants(values: dict | None, key: str = "constants") -> dict[str, sympy.Expr]:
    """Resolve a case's ``constants:`` mapping (name -> number or expression of the other
    constants, e.g. ``{D: 12, I: "D^3/12"}``) into numbers; raises ExpressionError naming
    the constant for an undefined name, a cycle, a reserved name or a non-numeric value."""
    if not values:
        return {}
    if not isinstance(values, dict):
        raise ExpressionError(f"{key}: a mapping of names to numbers, e.g. {{P: 1000, L: 48}}")
    if len(values) > MAX_CONSTANTS:
        raise ExpressionError(f"{key}: {len(values)} constants, more than {MAX_CONSTANTS}")
    raw = {}
    for name, v in values.items():
        k = f"{key}.{name}"
        if not isinstance(name, str) or not name.isidentifier():
            raise ExpressionError(f"{k}: a constant's name must be an identifier")
        if name in RESERVED:
            raise ExpressionError(f"{k}: {name!r} is a variable or function of expressions; choose another name")
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            raise ExpressionError(f"{k}: expected a number or an expression of other constants, got {v!r}")
        if isinstance(v, float) and not math.isfinite(v):
            raise ExpressionError(f"{k}: must be a finite number, got {v}")
        raw[name] = v
    symbols = {name: sympy.Symbol(name) for name in raw}
    parsed = {}
    for name, v in raw.items():
        # a decimal number is taken exactly as written (0.3 -> 3/10), so that expressions of
        # constants simplify exactly (a manufactured solution's body force cancels to 0)
        parsed[name] = (sympy.Rational(repr(v)) if isinstance(v, float) else sympy.Integer(v) if isinstance(v, int)
                        else translate(v, f"{key}.{name}", symbols))
        bad = sorted(str(s) for s in parsed[name].free_symbols if str(s) not in raw)
        if bad:
            raise ExpressionError(f"{key}.{name}: unknown symbol {bad[0]!r} in {v!r}; a constant may use numbers "
                                  "and the other constants")
    done: dict[str, sympy.Expr] = {}

    def resolve(name, chain):
        if name in done:
            return done[name]
        if name in chain:
            raise ExpressionError(f"{key}.{name}: the constants refer to each other in a cycle "
                                  f"({' -> '.join(chain + (name,))})")
        e = parsed[name]
        out = e.subs({symbols[s]: resolve(s, chain + (name,)) for s in map(str, e.free_symbols)})
        value = out if out.is_Rational else out.evalf()
        if not value.is_number or not value.is_real:
            raise ExpressionError(f"{key}.{name}: {raw[name]!r} is not a real number")
        done[name] = value
        return value

    try:
        for name in raw:
            resolve(name, ())
    except RecursionError:
        raise ExpressionError(f"{key}: the constants refer to each other in a chain too deep to resolve; "
                              "define them with fewer steps") from None
    return done


def parse(expr, key: str, allow_normal: bool = False, constants: dict | None = None,
          condition: bool | None = None) -> sympy.Expr:
    """Parse a number or string into a sympy expression of x, y, z (and nx, ny, nz when
    ``allow_normal``), with the resolved ``constants`` (see :func:`constants`) substituted.
    ``key`` names the case entry in error messages. ``condition``: the expression must be a
    condition (True: a ``where``) or a value (False); None: either."""
    consts = constants or {}
    if isinstance(expr, bool):
        if condition is False:
            raise ExpressionError(f"{key}: {expr} is a condition where a value is expected")
        return sympy.true if expr else sympy.false
    if isinstance(expr, (int, float)):
        if isinstance(expr, float) and not math.isfinite(expr):
            raise ExpressionError(f"{key}: must be a finite number, got {expr}")
        return sympy.Float(expr) if isinstance(expr, float) else sympy.Integer(expr)
    if isinstance(expr, sympy.Basic):
        out = expr
    elif isinstance(expr, str):
        out = translate(expr, key, {**_VARIABLES, **{k: sympy.Symbol(k) for k in consts}})
        if consts:
            out = out.subs({sympy.Symbol(k): v for k, v in consts.items()})
    else:
        raise ExpressionError(f"{key}: expected an expression string or a number, got {type(expr).__name__}")
    allowed = {X, Y, Z} | ({NX, NY, NZ} if allow_normal else set())
    free = getattr(out, "free_symbols", set())
    unknown = sorted(str(s) for s in free - allowed)
    if unknown:
        names = "x, y, z" + (", nx, ny, nz" if allow_normal else "")
        raise ExpressionError(f"{key}: unknown symbol {unknown[0]!r} in {expr!r}; expressions may use {names}"
                              + (f", the constants {', '.join(consts)}" if consts else "")
                              + " (define others under constants:)")
    if isinstance(out, sympy.Basic) and out.atoms(sympy.core.function.AppliedUndef):
        f = sorted(str(a.func) for a in out.atoms(sympy.core.function.AppliedUndef))[0]
        raise ExpressionError(f"{key}: unknown function {f!r} in {expr!r}")
    if isinstance(out, sympy.Expr) and out.has(sympy.I, sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise ExpressionError(f"{key}: {expr!r} is not real-valued")
    is_cond = isinstance(out, sympy.logic.boolalg.Boolean) and not isinstance(out, sympy.Expr)
    if condition and not is_cond:
        raise ExpressionError(f"{key}: {expr!r} is not a condition (use comparisons such as 'x < 1e-9', combined "
                              "with & and |)")
    if condition is False and is_cond:
        raise ExpressionError(f"{key}: {expr!r} is a condition where a value is expected (Piecewise((value, "
                              "condition), ...) gives a value by cases)")
    return out


def number(e: sympy.Expr, key: str) -> float:
    """The float of a numeric expression; ExpressionError naming ``key`` when it is not a
    finite real number."""
    try:
        v = float(e)
    except (TypeError, ValueError, OverflowError):
        v = math.nan
    if not math.isfinite(v):
        raise ExpressionError(f"{key}: {clip(str(e))} is not a finite real number")
    return v


@functools.lru_cache(maxsize=512)
def compiled(expr: sympy.Expr):
    """The numpy function of ``expr`` (x, y, z, nx, ny, nz): compiled once per expression,
    as the error norms evaluate the same expressions on every batch."""
    # without the generated docstring: it prints the whole expression a second time
    return sympy.lambdify((X, Y, Z, NX, NY, NZ), expr, modules="numpy", docstring_limit=0)


def evaluate(expr: sympy.Expr, points: np.ndarray, normals: np.ndarray | None = None, key: str = "expression") -> np.ndarray:
    """Values of ``expr`` at ``points`` (n, D) (optionally with unit ``normals``), as (n,)."""
    n = len(points)
    cols = [points[:, i] if i < points.shape[1] else np.zeros(n) for i in range(3)]
    nrm = [normals[:, i] if normals is not None and i < normals.shape[1] else np.zeros(n) for i in range(3)]
    if isinstance(expr, sympy.logic.boolalg.BooleanAtom):
        return np.full(n, bool(expr))
    f = compiled(expr)
    with np.errstate(all="ignore"):
        try:
            v = f(*cols, *nrm)
        except Exception as exc:
            raise ExpressionError(f"{key}: cannot evaluate {clip(str(expr))} ({type(exc).__name__}: "
                                  f"{clip(str(exc))})") from None
    v = np.broadcast_to(np.asarray(v), (n,)).copy()
    if v.dtype != bool and not np.all(np.isfinite(v)):
        bad = int(np.flatnonzero(~np.isfinite(v))[0])
        raise ExpressionError(f"{key}: {clip(str(expr))} is not finite at point {points[bad].tolist()}")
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


def strain_stress(u: list[sympy.Expr], lmbda: float, mu: float, pressure: sympy.Expr | None = None):
    """Symbolic strain and stress tensors of a displacement (plane strain in 2D): σ = λ tr ε I
    + 2μ ε, or with a ``pressure`` (mixed formulation) σ = 2μ ε + p I."""
    d = len(u)
    eps = [[(sympy.diff(u[i], COORDS[j]) + sympy.diff(u[j], COORDS[i])) / 2 for j in range(d)] for i in range(d)]
    vol = lmbda * sum(eps[i][i] for i in range(d)) if pressure is None else pressure
    sig = [[vol * (1 if i == j else 0) + 2 * mu * eps[i][j] for j in range(d)] for i in range(d)]
    return eps, sig


def body_force(u: list[sympy.Expr], lmbda: float, mu: float, pressure: sympy.Expr | None = None) -> list[sympy.Expr]:
    """f = −div σ(u) (σ with the ``pressure`` as in :func:`strain_stress`), the body force of a
    manufactured displacement."""
    _, sig = strain_stress(u, lmbda, mu, pressure)
    d = len(u)
    return [-sum(sympy.diff(sig[i][j], COORDS[j]) for j in range(d)) for i in range(d)]

"""Error norms by the element's own quadrature: the consistent-mass norm, the H1
seminorm and the elasticity energy of u − u_h."""

from __future__ import annotations

from typing import Callable

import numpy as np

from polyfem.assembly.operators import mass_batches, resolve
from polyfem.elements.base import AssembledElement
from polyfem.errors import ElementError


def mass_norms(mesh, element, U: np.ndarray, **params) -> np.ndarray | None:
    """(c,) uᵀ M u of every column of U (n, c) with the consistent mass (without assembling
    M where the family can); None if the family has no consistent mass."""
    el = resolve(mesh, element, None, **params)
    if isinstance(el, AssembledElement):
        return el.mass_norms(mesh, U)
    if "mass" not in el.operators:
        return None
    try:
        batches = mass_batches(el, mesh)
    except ElementError:
        return None
    U = np.asarray(U).reshape(el.layout(mesh).n_dofs, -1)
    out = np.zeros(U.shape[1])
    for b in batches:  # Σ over the cells of u_cᵀ M_c u_c: no assembly
        u = U[b.dofs]
        out += np.einsum("mic,mij,mjc->c", u, b.blocks, u)
    return out


def energy_error(mesh, element, U: np.ndarray, exact_gradients: list[Callable], lmbda: float, mu: float,
                 keep: np.ndarray | None = None, **params) -> float | None:
    """∫ σ(e) : ε(e) for e = u − u_h (the squared energy norm of the elasticity error) by
    the element's gradient quadrature, or None when the family gives no basis gradients.

    Parameters
    ----------
    U : (n, d) displacement DoF values
    exact_gradients : d callables, (N, D) points -> (N, D) gradients of the components
    lmbda, mu : the Lamé parameters of the law used
    keep : optional boolean mask over the entities of the element's ``gradient_support``
        (cells or facets): the integral over their points only
    """
    el = resolve(mesh, element, None, **params)
    U = np.asarray(U).reshape(el.layout(mesh).n_dofs, -1)
    d = U.shape[1]
    total, found = 0.0, False
    for w, p, gh in field_gradient_rules(mesh, el, U, keep):
        found = True
        m, q = w.shape
        pts = p.reshape(m * q, -1)
        # H[..., i, j] = ∂e_i/∂x_j
        H = np.stack([gh[..., i] - np.asarray(exact_gradients[i](pts)).reshape(m, q, -1)[..., :d] for i in range(d)],
                     axis=2)
        eps = 0.5 * (H + np.swapaxes(H, 2, 3))
        tr = np.trace(eps, axis1=2, axis2=3)
        total += float(np.einsum("mq,mq->", w, lmbda * tr**2 + 2 * mu * np.einsum("mqij,mqij->mq", eps, eps)))
    return total if found else None


def field_gradient_rules(mesh, el, U, keep=None):
    """(weights (m, q), points (m, q, D), gradients (m, q, d, c)) of the fields U (n, c): the
    assembled gradient operator of the families that have one, else the element's rules;
    ``keep``: the entities whose points count (the others get weight 0)."""
    if isinstance(el, AssembledElement) and "gradient" in el.operators:
        op = el.global_gradient(mesh)
        if op.n_cols == U.shape[0] and op.blocks is not None:
            for w, p, cells, g in op.blocks(U):
                yield (w if keep is None else w * keep[cells])[None, :], p[None], g[None]
            return
        if op.n_cols == U.shape[0]:
            g = np.stack([op.apply(U[:, i]) for i in range(U.shape[1])], axis=-1)  # (N, d, c)
            w = op.weights if keep is None else op.weights * keep[op.cells]
            yield w[None, :], op.points[None], g[None]
            return
    yield from el.field_gradients(mesh, U, keep)


#: quadrature points per block of :func:`gradient_error`
POINT_BLOCK = 1 << 20


def gradient_error(mesh, element, U: np.ndarray, exact_gradients: list[Callable], keep: np.ndarray | None = None,
                   **params) -> float | None:
    """Σ_components ∫ |∇u_h − ∇u|² by the element's quadrature (the squared H1 seminorm
    of the error), or None when the family gives no basis gradients.

    Parameters
    ----------
    U : (n, c) DoF values per component
    exact_gradients : c callables, (N, D) points -> (N, D) gradients (only the first d
        components are compared)
    keep : optional boolean mask over the entities of the element's ``gradient_support``
        (cells or facets): the integral over their points only (a rank's share)
    """
    el = resolve(mesh, element, None, **params)
    U = np.asarray(U).reshape(el.layout(mesh).n_dofs, -1)
    total, found = 0.0, False
    for w, p, gh in field_gradient_rules(mesh, el, U, keep):
        found = True
        m, q = w.shape
        pts, w, gh = p.reshape(m * q, -1), w.reshape(m * q), gh.reshape(m * q, *gh.shape[2:])
        d = gh.shape[1]
        # the exact gradients in blocks of points: at 10⁵ polyhedra the virtual refinement
        # has 10⁷ points, and every (N, 3) temporary of the expression is 0.2 GB
        for lo in range(0, len(w), POINT_BLOCK):
            hi = min(lo + POINT_BLOCK, len(w))
            for i, grad in enumerate(exact_gradients):
                gx = np.asarray(grad(pts[lo:hi])).reshape(hi - lo, -1)[:, :d]
                total += float(np.einsum("n,nd->", w[lo:hi], (gh[lo:hi, :, i] - gx) ** 2))
    return total if found else None

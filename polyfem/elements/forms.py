"""Local bilinear forms on stacked basis data: the dense (m, k, k) blocks that every
gradient- or value-based family shares. Pure array code (no mesh, no family)."""

from __future__ import annotations

import numpy as np


def stiffness_form(weights: np.ndarray, grad: np.ndarray) -> np.ndarray:
    """Σ_q w_q ∇φ_i·∇φ_j.

    Parameters
    ----------
    weights : (m, q) quadrature weights
    grad : (m, q, d, k) basis gradients

    Returns
    -------
    (m, k, k) local stiffness blocks
    """
    return np.einsum("mq,mqdi,mqdj->mij", weights, grad, grad, optimize=True)


def mass_form(weights: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Σ_r w_r φ_i φ_j for ``weights`` (m, r) and ``values`` (m, r, k): (m, k, k) blocks."""
    return np.einsum("mr,mri,mrj->mij", weights, values, values, optimize=True)


def elasticity_form(weights: np.ndarray, grad: np.ndarray, lmbda: float, mu: float) -> np.ndarray:
    """Local linear-elasticity stiffness, DoF index a·d + i (node a, component i).

    K[(a,i),(b,j)] = Σ_q w_q [λ ∂_i φa ∂_j φb + μ (δ_ij ∇φa·∇φb + ∂_j φa ∂_i φb)].

    Parameters
    ----------
    weights : (m, q)
    grad : (m, q, d, k)
    lmbda, mu : Lamé parameters: numbers, or (m,) arrays (one material per cell)

    Returns
    -------
    (m, k·d, k·d) blocks, DoFs interleaved per node
    """
    m, q, d, k = grad.shape
    div = np.einsum("mq,mqia,mqjb->maibj", weights, grad, grad, optimize=True)
    lap = np.einsum("mq,mqca,mqcb->mab", weights, grad, grad, optimize=True)
    lam5, mu5 = (np.reshape(v, (-1, 1, 1, 1, 1)) if np.ndim(v) else v for v in (lmbda, mu))
    out = lam5 * div + mu5 * div.transpose(0, 1, 4, 3, 2)
    out[:, :, np.arange(d), :, np.arange(d)] += (np.reshape(mu, (-1, 1, 1)) if np.ndim(mu) else mu) * lap[None]
    return out.reshape(m, k * d, k * d)


def hrz_diagonal(mass_blocks: np.ndarray) -> np.ndarray:
    """The HRZ lumped mass (Hinton, Rock & Zienkiewicz 1976) of consistent mass blocks
    (m, k, k): the diagonal scaled so that every cell keeps its total mass; (m, k). The
    lumping of quadratic elements, whose row sums vanish at the vertices."""
    diag = np.diagonal(mass_blocks, axis1=1, axis2=2)
    return diag * (mass_blocks.sum(axis=(1, 2)) / diag.sum(axis=1))[:, None]

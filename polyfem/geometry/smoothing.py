"""Implicit fairing and mean-curvature flow (Desbrun, Meyer, Schröder & Barr 1999,
*Implicit fairing of irregular meshes using diffusion and curvature flow*, Sec. 2–4):
each step solves (M + t K) x' = M x, with K and M of the current positions (the flow) or
of the input (``flow=False``: one linear diffusion)."""

from __future__ import annotations

import numpy as np

from polyfem.assembly import mass, stiffness
from polyfem.geometry.laplacians import vertex_element
from polyfem.errors import ElementError
from polyfem.mesh import Mesh
from polyfem.solvers import factorized


def smooth(mesh, t: float, element="p1", steps: int = 1, flow: bool = True, fix_boundary: bool = True,
           t_unit: str = "absolute", **params) -> Mesh:
    """Smooth a surface (or planar) mesh by ``steps`` implicit steps of time ``t``.

    Parameters
    ----------
    t : step; with ``t_unit="absolute"`` in units of length² (t ≈ h² smooths at the scale of
        the edges), with ``t_unit="h2"`` in units of the mean edge length squared, so that
        the same number smooths a model alike at any size (the bunny, 0.15 units tall with
        h = 1.5e-3, loses its ears at t = 1e-4 absolute, which is 46 h²)
    t_unit : "absolute" or "h2"
    element : "cotan" (p1) or any element with stiffness and mass
    flow : rebuild K and M on the new positions every step (mean-curvature flow)
    fix_boundary : keep boundary vertices in place

    Returns
    -------
    a new Mesh with the same faces
    """
    if mesh.kind == "volume":
        raise ElementError("smooth: a surface or planar mesh is smoothed (got a volume mesh; smooth its boundary surface)")
    if not (isinstance(t, (int, float)) and np.isfinite(t) and t > 0):
        raise ElementError(f"smooth: t must be a positive number, got {t!r}")
    if t_unit not in ("absolute", "h2"):
        raise ElementError(f"smooth: t_unit must be 'absolute' or 'h2', got {t_unit!r}")
    if t_unit == "h2":
        t = t * float(mesh.mean_edge_length) ** 2
    if not (isinstance(steps, (int, np.integer)) and steps >= 1):
        raise ElementError(f"smooth: steps must be a positive integer, got {steps!r}")
    name = "p1" if element == "cotan" else element
    X = np.array(mesh.points, dtype=float)
    f = mesh.faces
    k = f.lengths
    faces = (f.values.reshape(-1, int(k[0])).copy() if k.min() == k.max()
             else [f.values[a:b].tolist() for a, b in zip(f.offsets[:-1], f.offsets[1:])])
    current = mesh
    fixed = np.flatnonzero(mesh.is_boundary_vertex) if fix_boundary else np.zeros(0, dtype=np.int64)
    free = np.setdiff1d(np.arange(mesh.n_vertices), fixed)
    solve = None
    for _ in range(int(steps)):
        if solve is None or flow:
            el = vertex_element(current, name, "smooth", **params)
            K, M = stiffness(current, el), mass(current, el, lumped=True)
            A = (M + t * K).tocsr()
            solve = factorized(A[free][:, free])
            Mf, Afix = M[free], A[free][:, fixed]
        rhs = Mf @ X - Afix @ X[fixed]
        X[free] = solve(rhs)
        current = Mesh(X.copy(), faces)  # the mesh freezes its points
    return current

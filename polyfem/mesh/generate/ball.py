"""Unit-ball volume meshes: cube-sphere hexahedra and fTetWild tetrahedra."""

from __future__ import annotations

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.generate.common import check_n, hex_rows
from polyfem.mesh.generate.cube import hex_cube, tet_cube
from polyfem.mesh.mesh import Mesh


def _ball_map(p01: np.ndarray, core: float) -> np.ndarray:
    """Map [0, 1]³ onto the unit ball: the inner cube (half-width ``core`` of [−1, 1]³)
    is scaled by 0.9 and the outer shell blended from the cube onto the sphere."""
    if not 0 < core < 1:
        raise MeshError(f"ball meshes: core must be in (0, 1), got {core}")
    p = p01 * 2.0 - 1.0
    s = np.abs(p).max(axis=1)
    out = p * 0.9  # the inner cube shrinks to half-width 0.9·core: keeps the shell cells fat
    sh = s > core + 1e-12
    u = p[sh] / s[sh, None]
    w = u / np.linalg.norm(u, axis=1, keepdims=True)
    t = ((s[sh] - core) / (1 - core))[:, None]
    out[sh] = (1 - t) * (0.9 * core) * u + t * w
    return out


def hex_ball(n: int, core: float = 0.5) -> Mesh:
    """Unit ball of 8 n³ hexahedra: the hex grid of [−1, 1]³ mapped by a cube-sphere map
    (inner cube scaled, outer shell blended onto the sphere; boundary vertices on the unit
    sphere)."""
    check_n(n)
    return Mesh(_ball_map(hex_cube(2 * n).points, core), cells=hex_rows(2 * n))


def tet_ball(n: int, core: float = 0.5) -> Mesh:
    """Unit ball of 48 n³ tetrahedra: :func:`tet_cube` of [−1, 1]³ under the map of
    :func:`hex_ball` (deterministic; for unstructured tets of any surface see
    :func:`tetrahedralize`)."""
    check_n(n)
    t = tet_cube(2 * n)
    return Mesh(_ball_map(t.points, core), cells=t.tets)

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
    """Unit ball of 48 n³ tetrahedra: the mirrored Kuhn tetrahedra of [−1, 1]³
    (:func:`mirrored_kuhn`) under the map of :func:`hex_ball` (deterministic; for
    unstructured tets of any surface see :func:`tetrahedralize`)."""
    check_n(n)
    pts, tets = mirrored_kuhn(n)
    return Mesh(_ball_map((pts + 1.0) / 2.0, core), cells=tets)


def mirrored_kuhn(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Kuhn tetrahedra of [−1, 1]³ (n cubes per unit), each octant the mirror image of
    [0, 1]³, so that every cube's diagonal points away from the centre.

    Why: the ball map switches branch on the planes |x_i| = |x_j| (which coordinate is the
    largest) and bends there; those planes are faces of the mirrored Kuhn tetrahedra in
    every octant (of the plain Kuhn grid only in two), so no tetrahedron straddles a bend,
    and none inverts however fine the grid (the plain grid's do from level 3 on).

    Returns
    -------
    points (N, 3), tetrahedra (48 n³, 4), positively oriented
    """
    t = tet_cube(n)
    pts, tets = [], []
    for k, sign in enumerate(np.array(np.meshgrid([1, -1], [1, -1], [1, -1], indexing="ij")).reshape(3, -1).T):
        pts.append(t.points * sign)
        cells = t.tets + k * len(t.points)
        tets.append(cells[:, [1, 0, 2, 3]] if np.prod(sign) < 0 else cells)  # a reflection flips the orientation
    pts = np.concatenate(pts)
    key = np.round(pts * n).astype(np.int64)  # grid coordinates: the octants' shared vertices merge
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    return uniq / n, inv.ravel()[np.concatenate(tets)]

"""Mapped domains of the generated square and cube families: boxes (rectangles, cuboids)
and, in 2D, the bilinear image of the unit square (Cook's membrane).

A box keeps the cells isotropic: the families that can build a rectangle or box directly
(structured triangles and quads, Delaunay triangles, Voronoi cells) do so with ``n``
cells along the box's shortest side (``cells`` counts the cells of a square or cube of
that side); the other structured families tile their unit-square or unit-cube mesh, once
per shortest side along every axis (the tile counts are the side ratios, rounded; a
non-integer ratio stretches the cells by the rest), merge the shared vertices, then jitter
the inner vertices and map affinely onto the box. A quad domain maps the unit-square mesh
by the bilinear map of its four corners.
"""

from __future__ import annotations

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.generate.common import jitter_inside
from polyfem.mesh.mesh import CellLoops, Mesh, unique_rows
from polyfem.mesh.ragged import Ragged

SHAPES = ("box", "quad")


def check_domain(domain, dim: int, family: str) -> tuple[str, np.ndarray]:
    """``("box", (2, d) [lo, hi])`` or ``("quad", (4, 2) corners)`` from a ``{box: ...}`` /
    ``{quad: ...}`` mapping; MeshError naming the key otherwise."""
    if not isinstance(domain, dict) or len(domain) != 1 or next(iter(domain)) not in SHAPES:
        raise MeshError(f"mesh.domain: give {{box: [[x0, y0], [x1, y1]]}} or (2D) {{quad: [p0, p1, p2, p3]}}, "
                        f"got {domain!r}")
    kind, value = next(iter(domain.items()))
    try:
        pts = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise MeshError(f"mesh.domain.{kind}: a list of points, got {value!r}") from None
    if kind == "box":
        if pts.shape != (2, dim):
            raise MeshError(f"mesh.domain.box: family {family!r} is {dim}D: give two corners [lo, hi] of {dim} "
                            f"coordinates each, got {value!r}")
        if np.any(pts[1] <= pts[0]):
            raise MeshError(f"mesh.domain.box: the second corner must be above the first in every coordinate, "
                            f"got {value!r}")
        return kind, pts
    if dim != 2:
        raise MeshError(f"mesh.domain.quad: maps the unit square; family {family!r} is {dim}D (use box)")
    if pts.shape != (4, 2):
        raise MeshError(f"mesh.domain.quad: four corners [[x, y], ...] counter-clockwise, got {value!r}")
    # the bilinear map is one-to-one iff its Jacobian is positive at the four corners
    e = np.roll(pts, -1, axis=0) - pts
    prev = np.roll(e, 1, axis=0)
    cross = prev[:, 0] * e[:, 1] - prev[:, 1] * e[:, 0]
    if np.any(cross <= 0):
        raise MeshError(f"mesh.domain.quad: the corners must form a convex quadrilateral in counter-clockwise "
                        f"order, got {value!r}")
    return kind, pts


def contains(domain: dict, x: np.ndarray, tol: float = 1e-9) -> bool:
    """Whether the point x lies in a ``{box: [lo, hi]}`` or (convex, counter-clockwise)
    ``{quad: corners}`` domain, up to ``tol`` times its size."""
    if "box" in domain:
        lo, hi = np.asarray(domain["box"], dtype=float)
        t = tol * float(np.max(hi - lo))
        return bool(np.all(x >= lo - t) and np.all(x <= hi + t))
    q = np.asarray(domain["quad"], dtype=float)
    e = np.roll(q, -1, axis=0) - q
    r = x - q
    t = tol * float(np.ptp(q, axis=0).max()) ** 2
    return bool(np.all(e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0] >= -t))


def bilinear(points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The image of unit-square points under the bilinear map with corners p0 (0, 0),
    p1 (1, 0), p2 (1, 1), p3 (0, 1)."""
    s, t = points[:, :1], points[:, 1:2]
    return ((1 - s) * (1 - t)) * corners[0] + (s * (1 - t)) * corners[1] + (s * t) * corners[2] + ((1 - s) * t) * corners[3]


def box_extent(lo_hi: np.ndarray) -> np.ndarray:
    """The box's side lengths relative to its shortest side."""
    lengths = lo_hi[1] - lo_hi[0]
    return lengths / lengths.min()


def tile_counts(extent: np.ndarray) -> np.ndarray:
    return np.maximum(1, np.rint(extent)).astype(int)


def tile(mesh: Mesh, counts) -> Mesh:
    """``counts[k]`` translated copies of a unit-square or unit-cube mesh along axis k,
    with the coincident vertices merged (vectorized: no loop over copies or cells). The
    tiled mesh spans [0, counts]; a family whose opposite sides do not carry the same
    vertices cannot be tiled (MeshError)."""
    d = mesh.dim
    counts = np.asarray(counts, dtype=int)
    grid = np.stack(np.meshgrid(*[np.arange(c) for c in counts], indexing="ij"), axis=-1).reshape(-1, d)
    k, nv = len(grid), mesh.n_vertices
    pts = (mesh.points[None, :, :] + grid[:, None, :]).reshape(-1, d)
    scale = 1e-9 * max(1.0, float(counts.max()))
    first, inv, _ = unique_rows(np.round(pts / scale).astype(np.int64))
    shift = (np.arange(k) * nv)[:, None]
    if mesh.kind == "volume":
        loops, owner = mesh.cell_face_loops
        values = inv[(loops.values[None, :] + shift).ravel()]
        lens = np.tile(loops.lengths, k)
        own = (owner[None, :] + (np.arange(k) * mesh.n_cells)[:, None]).ravel()
        out = Mesh(pts[first], cells=CellLoops(Ragged(values, np.concatenate([[0], np.cumsum(lens)])), own))
        surface = float(out.face_areas[out.boundary_faces].sum())
        want = 2 * sum(np.prod(np.delete(counts, a)) for a in range(3))
    else:
        faces = mesh.faces
        values = inv[(faces.values[None, :] + shift).ravel()]
        out = Mesh(pts[first], Ragged(values, np.concatenate([[0], np.cumsum(np.tile(faces.lengths, k))])))
        b = out.boundary_edges
        surface = float(np.linalg.norm(out.points[b[:, 0]] - out.points[b[:, 1]], axis=1).sum())
        want = 2 * float(counts.sum())
    if not np.isclose(surface, want, rtol=1e-9):
        raise MeshError("mesh.domain: this family's mesh does not repeat across the sides of its square or cube, "
                        "so it cannot be tiled onto a box; use a square or cube domain")
    return out


def map_points(mesh: Mesh, points: np.ndarray) -> Mesh:
    """The same mesh with new vertex positions."""
    if mesh.kind == "volume":
        loops, owner = mesh.cell_face_loops
        return Mesh(points, cells=CellLoops(loops, owner))
    return Mesh(points, faces=mesh.faces)


def jitter_box(mesh: Mesh, extent, h: float, amount: float, seed: int) -> Mesh:
    return map_points(mesh, jitter_inside(mesh.points, extent, h, amount, seed)) if amount > 0 else mesh

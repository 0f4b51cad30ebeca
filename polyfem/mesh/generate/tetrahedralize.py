"""Tetrahedra of the volume inside a closed triangle surface (fTetWild through pytetwild)."""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.mesh import Mesh, unique_rows
from polyfem.mesh.ragged import unique
from polyfem.lazy import import_held, lazy_module

# loaded when first used (start-up time of the command)
io_ = lazy_module("polyfem.mesh.io")


def _peel_flat_tets(v, t, rel=1e-3):
    """Remove the (nearly) flat tetrahedra fTetWild sometimes leaves on the boundary
    (volume < ``rel`` · longest edge³; its optimized tets are above 1e-2, a regular one is
    0.118), repeatedly, as peeling exposes others; flat ones inside are an error."""
    p = v[t]
    vol = np.abs(np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])) / 6
    longest = np.max([np.linalg.norm(p[:, i] - p[:, j], axis=1) for i in range(4) for j in range(i + 1, 4)], axis=0)
    flat = vol < rel * longest**3
    keep = np.ones(len(t), dtype=bool)
    while flat[keep].any():
        tt = t[keep]
        f = np.sort(tt[:, [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]].reshape(-1, 3), axis=1)
        _, inv, cnt = unique_rows(f)
        on_boundary = (cnt[inv].reshape(-1, 4) == 1).any(axis=1)
        drop = flat[keep] & on_boundary
        if not drop.any():
            raise MeshError(f"tetrahedralize: fTetWild left {int(flat[keep].sum())} flat tetrahedra inside the volume "
                            "(after 4 attempts with edge lengths 3 % apart); try another edge_length")
        keep[np.flatnonzero(keep)[drop]] = False
    return t[keep]


def tetrahedralize(surface, edge_length: float | None = None, edge_length_fac: float = 0.05, **opts) -> Mesh:
    """Tetrahedral mesh of the volume bounded by a closed triangle surface, with fTetWild
    (pytetwild). ``surface``: a surface Mesh, a mesh file, or (points, triangles).
    ``edge_length`` is the target edge length (absolute), else ``edge_length_fac`` times the
    bounding-box diagonal; ``opts`` go to ``pytetwild.tetrahedralize`` (give
    ``num_threads=1`` for a reproducible mesh: fTetWild's threads race)."""
    try:
        import pytetwild
    except ImportError as exc:  # pragma: no cover - it is a dependency
        raise MeshError("tetrahedralize needs pytetwild (pip install pytetwild)") from exc
    if isinstance(surface, (str, Path)):
        surface = io_.read_mesh(surface)
    if isinstance(surface, Mesh):
        if surface.kind != "surface":
            raise MeshError(f"tetrahedralize needs a closed surface mesh, got a {surface.kind} mesh")
        if len(surface.boundary_vertices):
            raise MeshError(f"tetrahedralize: the surface is not closed ({len(surface.boundary_vertices)} boundary vertices)")
        deg = surface.face_degrees
        if np.any(deg != 3):
            raise MeshError(f"tetrahedralize needs triangles; face {int(np.flatnonzero(deg != 3)[0])} has {int(deg[deg != 3][0])} corners")
        pts, tri = surface.points, surface.faces.values.reshape(-1, 3)
    else:
        pts, tri = surface
    pts = np.array(pts, dtype=np.float64, order="C")  # writable copies: nanobind refuses read-only arrays
    tri = np.array(tri, dtype=np.uint32, order="C")  # the compiled wrapper takes uint32 (its annotation says int32)
    # simplify=False: keep the input surface (fTetWild would coarsen it otherwise);
    # one thread: with several, fTetWild here sometimes returns a grossly over-refined mesh
    kw = {"edge_length_fac": edge_length_fac, "quiet": True, "simplify": False, "num_threads": 1} | opts
    if edge_length is not None:
        kw["edge_length_abs"] = float(edge_length)

    for attempt in range(4):
        # fTetWild writes a scratch file (__tracked_surface.stl) to the working directory
        with tempfile.TemporaryDirectory() as scratch, contextlib.chdir(scratch):
            v, t = pytetwild.tetrahedralize(pts, tri, **kw)
        if len(t) == 0:
            raise MeshError("tetrahedralize: fTetWild produced no tetrahedra (is the surface closed and non-degenerate?)")
        try:
            t = _peel_flat_tets(v, np.asarray(t, dtype=np.int64))
            target = kw.get("edge_length_abs") or 0.0
            if target and np.linalg.norm(v[t[:, 0]] - v[t[:, 1]], axis=1).mean() < 0.6 * target and attempt < 3:
                # fTetWild here now and then over-refines far below the target, and repeats it
                # for the same input: retry with the size nudged
                kw["edge_length_abs"] *= 0.97
                continue
            break
        except MeshError:
            if attempt == 3:
                raise
            # fTetWild occasionally leaves a flat tetrahedron inside: retry, nudging the size
            if "edge_length_abs" in kw:
                kw["edge_length_abs"] *= 0.97
            else:
                kw["edge_length_fac"] *= 0.97
    used = unique(t)
    remap = np.full(len(v), -1)
    remap[used] = np.arange(len(used))
    return Mesh(v[used], cells=remap[t].astype(np.int64))


def decimated(surface: Mesh, reduction: float) -> Mesh:
    """A triangle surface with about ``reduction`` (0..1) of its triangles removed by VTK's
    quadric decimation (pyvista): a scanned model of 10⁵ triangles made small enough for
    fTetWild at the sizes a solve needs. MeshError when it opens a closed surface."""
    pv = import_held("pyvista")  # a Ctrl-C during VTK's import would leave it half-built

    if not 0 <= reduction < 1:
        raise MeshError(f"decimate: the fraction of triangles to remove lies in [0, 1), got {reduction}")
    if surface.kind != "surface" or np.any(surface.face_degrees != 3):
        raise MeshError("decimate needs a triangle surface")
    if reduction == 0:
        return surface
    tri = surface.faces.values.reshape(-1, 3)
    poly = pv.PolyData(np.asarray(surface.points), np.column_stack([np.full(len(tri), 3), tri]).ravel())
    out = poly.decimate(reduction)
    mesh = Mesh(np.asarray(out.points), np.asarray(out.faces).reshape(-1, 4)[:, 1:], source=surface.source)
    if len(mesh.boundary_vertices) and not len(surface.boundary_vertices):
        raise MeshError(f"decimate: removing {reduction:.0%} of the triangles opened the surface; use a smaller "
                        "fraction")
    return mesh

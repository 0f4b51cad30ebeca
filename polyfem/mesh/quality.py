"""Mesh summaries and quality figures (``polyfem info``)."""

from __future__ import annotations

import numpy as np

from polyfem.mesh.tags import tag_table


def face_planarity(mesh) -> np.ndarray:
    """(nf,) largest distance of a face's vertices from its vector-area plane, over the
    face's mean edge length (0 for planar faces and for 2D meshes)."""
    if mesh.dim == 2:
        return np.zeros(mesh.n_faces)
    f = mesh.faces
    n = mesh.face_normals[f.row_of]
    d = np.abs(np.einsum("ij,ij->i", mesh.points[f.values] - mesh.face_vertex_means[f.row_of], n))
    dmax = np.maximum.reduceat(d, f.offsets[:-1])
    el = np.linalg.norm(mesh.points[f.values[f.next_index]] - mesh.points[f.values], axis=1)
    return dmax / (np.bincount(f.row_of, el) / f.lengths)


def face_convexity(mesh) -> np.ndarray:
    """(nf,) True where a face is convex (all turns of the loop, projected to the face's
    plane, go the same way)."""
    f = mesh.faces
    p = mesh.points
    prev = np.empty_like(f.next_index)
    prev[f.next_index] = np.arange(len(f.values))
    a = p[f.values[prev]]
    b = p[f.values]
    c = p[f.values[f.next_index]]
    if mesh.dim == 2:
        turn = (b - a)[:, 0] * (c - b)[:, 1] - (b - a)[:, 1] * (c - b)[:, 0]
    else:
        turn = np.einsum("ij,ij->i", np.cross(b - a, c - b), mesh.face_normals[f.row_of])
    bad = np.bincount(f.row_of, turn < -1e-14 * np.abs(turn).max(), minlength=len(f))
    return bad == 0


def cell_thinness(mesh) -> np.ndarray:
    """(n_cells,) size over diameter^d of every cell (faces of a polygon mesh): area / diameter²
    or volume / diameter³, with the diameter the longest vertex distance; near 0 for slivers."""
    if mesh.kind == "volume":
        loops = mesh.cell_vertices
        size = mesh.cell_volumes
        power = 3
    else:
        loops = mesh.faces
        size = mesh.face_areas
        power = 2
    diam = np.zeros(len(loops))
    for k, (rows, block) in loops.groups().items():
        x = mesh.points[block]  # (m, k, D)
        d = np.linalg.norm(x[:, :, None, :] - x[:, None, :, :], axis=3).max(axis=(1, 2))
        diam[rows] = d
    return size / np.where(diam > 0, diam, 1.0) ** power


def degenerate_cell_note(mesh) -> str:
    """"the thinnest cell is ..." for an error about a cell matrix that failed."""
    t = cell_thinness(mesh)
    i = int(np.argmin(t))
    what = "cell" if mesh.kind == "volume" else "face"
    return f"the mesh's thinnest {what} is {what} {i} (size / diameter^{3 if mesh.kind == 'volume' else 2} = {t[i]:.3g})"


def quality_summary(mesh) -> dict:
    """Counts, degrees, boundary and quality figures of a mesh as a JSON-friendly dict."""
    out = {
        "kind": mesh.kind,
        "vertices": mesh.n_vertices,
        "edges": mesh.n_edges,
        "faces": mesh.n_faces,
    }
    if mesh.kind == "volume":
        out["cells"] = mesh.n_cells
        types, counts = np.unique(mesh.cell_types, return_counts=True)
        out["cell_types"] = {str(t): int(c) for t, c in zip(types, counts)}
        out["boundary_faces"] = int(len(mesh.boundary_faces))
        v = mesh.cell_volumes
        out["volume"] = float(v.sum())
        out["cell_volume_min"] = float(v.min())
        out["cell_volume_max"] = float(v.max())
    else:
        out["boundary_edges"] = int(len(mesh.boundary_edges))
        out["area"] = float(mesh.face_areas.sum())
        nm = mesh.non_manifold_vertices
        out["non_manifold_vertices"] = int(len(nm))
        if len(nm):
            out["non_manifold_vertex_ids"] = nm[:20].tolist()  # the first 20
        # V − E + F, and the genus when the surface is closed, connected and manifold
        out["euler_characteristic"] = int(mesh.n_vertices - mesh.n_edges + mesh.n_faces)
    for name, vals in mesh.point_data.items():
        out[f"point_data.{name}"] = list(np.shape(vals))
    for kind, tid, name, count in tag_table(mesh):  # e.g. "cell_tag.steel (1)": 223 cells
        out[f"{kind}_tag.{name + ' ' if name else ''}({tid})"] = count
    deg, cnt = np.unique(mesh.faces.lengths, return_counts=True)
    out["face_degrees"] = {int(d): int(c) for d, c in zip(deg, cnt)}
    out["boundary_vertices"] = int(len(mesh.boundary_vertices))
    el = mesh.edge_lengths
    out["edge_length_min"] = float(el.min())
    out["edge_length_mean"] = float(el.mean())
    out["edge_length_max"] = float(el.max())
    fa = mesh.face_areas
    out["face_area_min"] = float(fa.min())
    out["face_area_max"] = float(fa.max())
    f = mesh.faces
    eln = np.linalg.norm(mesh.points[f.values[f.next_index]] - mesh.points[f.values], axis=1)
    ratio = np.maximum.reduceat(eln, f.offsets[:-1]) / np.minimum.reduceat(eln, f.offsets[:-1])
    out["face_edge_ratio_max"] = float(ratio.max())
    out["nonconvex_faces"] = int((~face_convexity(mesh)).sum())
    if mesh.dim == 3:
        out["nonplanar_faces"] = int((face_planarity(mesh) > 1e-8).sum())
    return out

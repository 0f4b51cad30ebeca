"""Boundary parts and loads selected by mesh tags (``tag:`` of a case's boundary parts; see
:mod:`polyfem.mesh.tags`): the DoFs on tagged boundary facets, the facets of a
:class:`~polyfem.elements.batches.FacetBatch` that carry a tag, and per-cell values of
tagged regions."""

from __future__ import annotations

import numpy as np

from polyfem.errors import CaseError, MeshError
from polyfem.lazy import lazy_module
from polyfem.mesh.tags import NO_TAG, describe_tags, resolve_tag

spatial = lazy_module("scipy.spatial")  # loaded on first use (start-up of the polyfem command)


def tag_ids(mesh, tags, key: str, kind: str = "boundary", require: bool = True) -> np.ndarray:
    """The ids of a part's ``tag`` (a name, an id, or a list of them) on ``mesh``;
    CaseError naming ``key`` and the mesh's tags when one is unknown. ``require=False`` (a
    rank's part of a mesh): a tag that no facet of the part carries is no error."""
    tags = tags if isinstance(tags, (list, tuple)) else [tags]
    try:
        return np.array([resolve_tag(mesh, t, kind, f"{key}.tag", require=require) for t in tags], dtype=np.int64)
    except MeshError as exc:
        raise CaseError(str(exc)) from None


def _tagged_boundary_facets(mesh, ids, key, require: bool = True) -> np.ndarray:
    """Boolean mask over the facets (volume: faces, polygon meshes: edges) on the boundary
    with a tag in ``ids``."""
    if mesh.kind == "volume":
        on = np.zeros(mesh.n_faces, dtype=bool)
        on[mesh.boundary_faces] = True
    else:
        on = mesh.edge_face_counts == 1
    sel = on & np.isin(mesh.facet_tags, ids) if mesh.facet_tags is not None else np.zeros(len(on), dtype=bool)
    if not sel.any() and require:
        raise CaseError(f"{key}.tag: the tag names only interior {'faces' if mesh.kind == 'volume' else 'edges'}; a "
                        f"boundary part needs boundary facets (the boundary tags: {describe_tags(mesh, 'boundary')})")
    return sel


def tagged_dofs(mesh, layout, ids, key: str, require: bool = True) -> np.ndarray:
    """(n_dofs,) bool: the DoFs on boundary facets tagged with ``ids`` (their vertices,
    edges and, in volumes, the DoFs inside the faces)."""
    sel = _tagged_boundary_facets(mesh, ids, key, require)
    vmask = np.zeros(mesh.n_vertices, dtype=bool)
    emask = np.zeros(mesh.n_edges, dtype=bool)
    fmask = np.zeros(mesh.n_faces, dtype=bool)
    if mesh.kind == "volume":
        f = mesh.faces
        on = sel[f.row_of]
        vmask[f.values[on]] = True
        emask[mesh.face_edges[on]] = True
        fmask = sel
    else:
        vmask[mesh.edges[sel].ravel()] = True
        emask = sel
    out = np.zeros(layout.n_dofs, dtype=bool)
    for dim, mask in ((0, vmask), (1, emask), (2, fmask if mesh.kind == "volume" else None)):
        d = layout.entity_dim == dim
        if mask is not None and d.any():
            out[d] = mask[layout.entity[d]]
    return out


def tagged_facets(mesh, bt, centroids, ids, key: str, require: bool = True) -> np.ndarray:
    """(m,) bool: the facets of a FacetBatch ``bt`` whose mesh facet carries a tag in
    ``ids``. Volume batches name their mesh faces (``bt.cells``); on polygon meshes a
    facet is found by its centroid (an edge's midpoint)."""
    sel = _tagged_boundary_facets(mesh, ids, key, require)
    if mesh.kind == "volume":
        return sel[bt.cells]
    e = np.flatnonzero(sel)
    if len(e) == 0:
        return np.zeros(len(centroids), dtype=bool)
    mid = mesh.points[mesh.edges[e]].mean(axis=1)
    dist, _ = spatial.cKDTree(mid).query(centroids)
    return dist <= 1e-9 * max(float(mesh.mean_edge_length), 1e-300)


def cell_regions(mesh, regions, key: str, default: bool) -> np.ndarray:
    """(n_cells,) the index of every cell's region in ``regions`` (cell tags: names or ids),
    −1 for the other cells; without a ``default`` every cell must be in a listed region."""
    if mesh.cell_tags is None:
        raise CaseError(f"{key}: the mesh has no cell tags ({mesh.source or 'a generated mesh'}); regions need a mesh "
                        "file with tagged cells (Gmsh physical groups, an integer cell-data array such as "
                        "'gmsh:physical', 'tag' or 'CellEntityIds')")
    owner = np.full(mesh.n_cells, -1)
    for j, name in enumerate(regions):
        owner[mesh.cell_tags == tag_ids(mesh, name, f"{key}.{name}", kind="cell")[0]] = j
    if not default:
        miss = np.flatnonzero(owner < 0)
        if len(miss):
            t = int(mesh.cell_tags[miss[0]])
            raise CaseError(f"{key}: {len(miss)} cells are in no listed region (first: cell {int(miss[0])}, "
                            f"{'untagged' if t == NO_TAG else f'tag {t}'}); list its region or give a material for "
                            "the other cells")
    return owner

"""Tags of a mesh: integer labels of its cells (regions, materials) and of its boundary
facets (boundary faces of a volume mesh, boundary edges of a polygon mesh), with optional
names, as Gmsh physical groups, VTU/XDMF integer cell data, OBJ groups and OVM properties
carry them.

A mesh holds

- ``cell_tags``: (n_cells,) int64, :data:`NO_TAG` where a cell has none (or None);
- ``facet_tags``: volume meshes (n_faces,) over ``mesh.faces``, polygon meshes (n_edges,)
  over ``mesh.edges``, :data:`NO_TAG` on untagged facets (or None);
- ``tag_names``: name -> (dimension, id); dimension ``mesh.tdim`` names a cell tag,
  ``mesh.tdim - 1`` a facet tag (Gmsh's convention).

Cases select them with ``tag:`` (a name or an id) in boundary parts and material regions.
"""

from __future__ import annotations

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.cells import unique_rows
from polyfem.mesh.ragged import Ragged

#: the value of an untagged cell or facet
NO_TAG = -1
#: the cell-data names that hold tags (Gmsh, meshio's Medit and XDMF readers, VTK's
#: CellEntityIds and MaterialIds, and common spellings)
TAG_ARRAYS = ("gmsh:physical", "medit:ref", "tag", "tags", "cell_tags", "CellEntityIds", "MaterialIds",
              "material", "materials", "region", "regions", "subdomain", "domain", "physical", "PhysicalGroup")


def tag_values(values, what: str, source) -> np.ndarray:
    """Integer tags of a cell-data array (−1: untagged, as polyfem writes them); MeshError
    naming the array for values that are not integers (floats that are whole numbers are
    taken) or below −1."""
    v = np.asarray(values)
    if v.ndim > 1:
        if v.shape[1:] != (1,) * (v.ndim - 1):
            raise MeshError(f"{source}: {what} has {v.shape[1]} components; a tag is one integer per cell")
        v = v.reshape(len(v))
    if v.dtype.kind == "f":
        bad = np.flatnonzero(~np.isfinite(v) | (v != np.round(v)))
        if len(bad):
            raise MeshError(f"{source}: {what} holds non-integer values (cell {int(bad[0])}: {v[bad[0]]}); tags are "
                            "integers (write them as an integer array)")
        v = v.astype(np.int64)
    elif v.dtype.kind not in "iu":
        raise MeshError(f"{source}: {what} holds {v.dtype} values; tags are integers")
    v = v.astype(np.int64)
    bad = np.flatnonzero(v < NO_TAG)
    if len(bad):
        raise MeshError(f"{source}: {what} has the negative tag {int(v[bad[0]])} (cell {int(bad[0])}); tags are "
                        f"non-negative integers ({NO_TAG}: untagged)")
    return v


def _sorted_rows(loops: Ragged, width: int | None = None) -> np.ndarray:
    """Every row's vertices sorted, then padded with −1 to ``width`` (default: the longest
    row): equal rows are the same vertex set."""
    k = loops.lengths
    w = int(k.max()) if width is None else width
    out = np.full((len(loops), w), np.iinfo(np.int64).max, dtype=np.int64)
    out[loops.row_of, np.arange(len(loops.values)) - np.repeat(loops.offsets[:-1], k)] = loops.values
    out.sort(axis=1)
    out[out == np.iinfo(np.int64).max] = -1
    return out


def match_facets(mesh, loops: Ragged, what: str) -> np.ndarray:
    """The mesh facet of every row of ``loops`` (vertex lists of the file's lower-dimensional
    elements: triangles and quads of a volume mesh, lines of a polygon mesh); MeshError
    naming the first that is no facet of the mesh."""
    if len(loops) == 0:
        return np.zeros(0, dtype=np.int64)
    if mesh.kind != "volume":
        if np.any(loops.lengths != 2):
            i = int(np.flatnonzero(loops.lengths != 2)[0])
            raise MeshError(f"{mesh.source}: {what} element {i} has {int(loops.lengths[i])} vertices; the boundary of a "
                            "polygon mesh is tagged on its edges (lines)")
        v = loops.values.reshape(-1, 2)
        ids = mesh.edge_index(v[:, 0], v[:, 1])
    else:
        width = max(int(mesh.faces.lengths.max()), int(loops.lengths.max()))
        mine = _sorted_rows(mesh.faces, width)
        theirs = _sorted_rows(loops, width)
        both = np.concatenate([mine, theirs])
        _, inv, _ = unique_rows(both)
        face_of_group = np.full(inv.max() + 1, -1, dtype=np.int64)
        face_of_group[inv[: len(mine)]] = np.arange(len(mine))
        ids = face_of_group[inv[len(mine):]]
    bad = np.flatnonzero(ids < 0)
    if len(bad):
        i = int(bad[0])
        raise MeshError(f"{mesh.source}: {what} element {i} (vertices {loops[i].tolist()}) is no "
                        f"{'face' if mesh.kind == 'volume' else 'edge'} of the mesh ({len(bad)} such elements); "
                        "tag boundary facets with elements of the mesh's faces")
    return ids


def set_facet_tags(mesh, loops: Ragged, values: np.ndarray, what: str) -> None:
    """Tag the facets that ``loops`` name with ``values`` (a facet named twice with two tags:
    MeshError)."""
    ids = match_facets(mesh, loops, what)
    n = mesh.n_faces if mesh.kind == "volume" else mesh.n_edges
    tags = mesh.facet_tags if mesh.facet_tags is not None else np.full(n, NO_TAG, dtype=np.int64)
    values = np.asarray(values, dtype=np.int64)
    order = np.lexsort((values, ids))
    i, v = ids[order], values[order]
    clash = np.flatnonzero((i[1:] == i[:-1]) & (v[1:] != v[:-1]))
    if len(clash):
        k = clash[0]
        raise MeshError(f"{mesh.source}: facet {int(i[k])} has two tags ({int(v[k])} and {int(v[k + 1])}) in {what}; "
                        "polyfem keeps one tag per facet")
    tags[ids] = values
    mesh.facet_tags = tags


def set_cell_tags(mesh, values: np.ndarray) -> None:
    mesh.cell_tags = np.asarray(values, dtype=np.int64)


def tag_table(mesh) -> list[tuple[str, int, str, int]]:
    """(``cell`` | ``boundary``, id, name or "", count) of every tag of the mesh."""
    rows = []
    names = {(d, i): n for n, (d, i) in mesh.tag_names.items()}
    for kind, tags, dim in (("cell", mesh.cell_tags, mesh.tdim), ("boundary", mesh.facet_tags, mesh.tdim - 1)):
        if tags is None:
            continue
        ids, counts = np.unique(tags[tags != NO_TAG], return_counts=True)
        rows += [(kind, int(i), names.get((dim, int(i)), ""), int(c)) for i, c in zip(ids, counts)]
    return rows


def describe_tags(mesh, kind: str) -> str:
    """The tags of one kind as 'name (id), id, ...' for messages; 'none' without any."""
    rows = [r for r in tag_table(mesh) if r[0] == kind]
    return ", ".join(f"{n} ({i})" if n else str(i) for _, i, n, _ in rows) or "none"


def resolve_tag(mesh, tag, kind: str, key: str, require: bool = True) -> int:
    """The id of ``tag`` (a name or an id) among the mesh's ``kind`` ("cell" or
    "boundary") tags; MeshError naming ``key`` and the tags the mesh has. ``require=False``:
    a known name or an id that no cell or facet carries is no error (a part of a mesh)."""
    dim = mesh.tdim if kind == "cell" else mesh.tdim - 1
    tags = mesh.cell_tags if kind == "cell" else mesh.facet_tags
    src = f" of {mesh.source}" if mesh.source else ""
    have = f"its {kind} tags: {describe_tags(mesh, kind)}"
    other = "boundary" if kind == "cell" else "cell"
    if isinstance(tag, str):
        hit = mesh.tag_names.get(tag)
        if hit is None or hit[0] != dim:
            why = (f"a {other} tag{src}, not a {kind} tag" if hit is not None else f"not a tag name{src}")
            raise MeshError(f"{key}: {tag!r} is {why} ({have})")
        tid = hit[1]
    else:
        tid = int(tag)
    if require and (tags is None or not np.any(tags == tid)):
        raise MeshError(f"{key}: no {'cell' if kind == 'cell' else 'boundary facet'} has the tag {tag!r}{src} ({have})")
    return tid

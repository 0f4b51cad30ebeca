"""XDMF output (``output.format: xdmf``): the levels of a case as one temporal collection
(``NAME.xdmf``, level i at time i) with their arrays in one HDF5 file (``NAME.h5``).

XDMF keeps the heavy data binary and out of the XML, so large runs write and open fast;
ParaView and VisIt read it. meshio's XDMF writer has no polygon or polyhedron cells, so the
topology is written here as XDMF's ``Mixed`` type, every cell in mesh order (cell data
stay in mesh order):

- polygons: ``4`` triangle, ``5`` quadrilateral, else ``3, k`` polygon, then the vertices;
- volume cells: ``6`` tetrahedron, ``7`` pyramid, ``8`` wedge, ``9`` hexahedron with the
  vertices in VTK's order (:meth:`polyfem.Mesh.vtk_connectivity`), and general polyhedra as
  ``16, n_faces`` then per outward face ``k`` and its vertices.

Point fields of two components are padded to 3-vectors (ParaView's vectors). Quadratic
fields are written at the vertices only (their P2 simplices are in the VTU output).
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from polyfem.errors import CaseError

XDMF_CODES = {"tetra": 6, "pyramid": 7, "wedge": 8, "hexahedron": 9}


def _rows(lengths: np.ndarray):
    """Start of every row in the flat array of rows of the given lengths, and its size."""
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return starts, int(np.sum(lengths))


def xdmf_topology(mesh) -> np.ndarray:
    """The ``Mixed`` topology array of ``mesh`` (int64), cells in mesh order."""
    if mesh.kind != "volume":
        f = mesh.faces
        k = f.lengths
        head = np.where(k > 4, 2, 1)
        starts, n = _rows(head + k)
        out = np.empty(n, dtype=np.int64)
        out[starts] = np.select([k == 3, k == 4], [4, 5], 3)
        big = k > 4
        out[starts[big] + 1] = k[big]
        out[np.repeat(starts + head, k) + (np.arange(len(f.values)) - np.repeat(f.offsets[:-1], k))] = f.values
        return out
    types = mesh.cell_types
    loops, owner = mesh.cell_face_loops
    nfaces = mesh.cells.lengths
    lengths = np.zeros(mesh.n_cells, dtype=np.int64)
    fixed = {t: np.flatnonzero(types == t) for t in XDMF_CODES}
    for t, cells in fixed.items():
        lengths[cells] = 1 + {"tetra": 4, "pyramid": 5, "wedge": 6, "hexahedron": 8}[t]
    poly = types == "polyhedron"
    loop_len = loops.lengths + 1  # k, then the vertices
    per_cell = np.bincount(owner, weights=loop_len, minlength=mesh.n_cells).astype(np.int64)
    lengths[poly] = 2 + per_cell[poly]
    starts, n = _rows(lengths)
    out = np.empty(n, dtype=np.int64)
    for t, cells in fixed.items():
        if len(cells):
            conn = mesh.vtk_connectivity(cells, t)
            out[starts[cells]] = XDMF_CODES[t]
            out[starts[cells][:, None] + 1 + np.arange(conn.shape[1])] = conn
    if poly.any():
        pc = np.flatnonzero(poly)
        out[starts[pc]] = 16
        out[starts[pc] + 1] = nfaces[pc]
        sel = poly[owner]  # the loops of polyhedral cells, cell-major
        lid = np.flatnonzero(sel)
        ll = loop_len[lid]
        # a loop's place: its cell's start + 2 + the lengths of the cell's earlier loops
        csum = np.cumsum(ll) - ll
        first = np.concatenate([[0], np.flatnonzero(np.diff(owner[lid])) + 1])
        cell_base = np.repeat(csum[first], np.diff(np.concatenate([first, [len(lid)]])))
        lstart = starts[owner[lid]] + 2 + (csum - cell_base)
        out[lstart] = loops.lengths[lid]
        k = loops.lengths[lid]
        ent = np.repeat(loops.offsets[lid], k) + (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k))
        out[np.repeat(lstart + 1, k) + (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k))] = loops.values[ent]
    return out


def _attribute(h5, group: str, name: str, values, center: str, fname: str) -> str:
    a = np.asarray(values)
    if a.ndim == 2 and a.shape[1] == 2 and center == "Node":
        a = np.column_stack([a, np.zeros(len(a))])
    if a.ndim == 1:
        kind, dims = "Scalar", f"{len(a)}"
    elif a.shape[1] == 3:
        kind, dims = "Vector", f"{len(a)} 3"
    elif a.shape[1] == 6:
        kind, dims = "Tensor6", f"{len(a)} 6"
    else:
        kind, dims = "Matrix", f"{a.shape[0]} {a.shape[1]}"
    if np.issubdtype(a.dtype, np.integer):
        a = a.astype(np.int64)
        ntype = 'NumberType="Int" Precision="8"'
    else:
        a = a.astype(np.float64)
        ntype = 'NumberType="Float" Precision="8"'
    h5[f"{group}/{center.lower()}/{name}"] = a
    return (f'      <Attribute Name={quoteattr(name)} AttributeType="{kind}" Center="{center}">\n'
            f'        <DataItem Dimensions="{dims}" {ntype} Format="HDF">{fname}:/{group}/{center.lower()}/{name}'
            "</DataItem>\n      </Attribute>\n")


def write_xdmf(path, levels) -> list[str]:
    """Write ``levels`` (LevelResult) to ``path`` (``.xdmf``) and its ``.h5``; returns both
    paths."""
    try:
        import h5py
    except ImportError:
        raise CaseError("output.format: xdmf needs h5py (pip install h5py), or use output.format: vtu") from None
    path = Path(path)
    h5path = path.with_suffix(".h5")
    grids = []
    with h5py.File(h5path, "w") as h5:
        for i, lv in enumerate(levels):
            mesh = lv.mesh
            g = f"level{i}"
            pts = mesh.points if mesh.dim == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
            topo = xdmf_topology(mesh)
            h5[f"{g}/points"] = pts.astype(np.float64)
            h5[f"{g}/topology"] = topo
            attrs = "".join(_attribute(h5, g, n, v, "Node", h5path.name) for n, v in lv.point_fields().items())
            attrs += "".join(_attribute(h5, g, n, v, "Cell", h5path.name) for n, v in lv.cell_fields().items())
            grids.append(
                f'    <Grid Name={quoteattr(f"level{i}_{lv.label}")} GridType="Uniform">\n'
                f'      <Time Value="{i}"/>\n'
                f'      <Topology TopologyType="Mixed" NumberOfElements="{mesh.n_cells}">\n'
                f'        <DataItem Dimensions="{len(topo)}" NumberType="Int" Precision="8" Format="HDF">'
                f"{h5path.name}:/{g}/topology</DataItem>\n      </Topology>\n"
                '      <Geometry GeometryType="XYZ">\n'
                f'        <DataItem Dimensions="{len(pts)} 3" NumberType="Float" Precision="8" Format="HDF">'
                f"{h5path.name}:/{g}/points</DataItem>\n      </Geometry>\n{attrs}    </Grid>\n")
    path.write_text('<?xml version="1.0"?>\n<Xdmf Version="3.0">\n  <Domain>\n'
                    '   <Grid Name="levels" GridType="Collection" CollectionType="Temporal">\n'
                    + "".join(grids) + "   </Grid>\n  </Domain>\n</Xdmf>\n")
    return [str(path), str(h5path)]

"""Reading and writing meshes: meshio formats plus OpenVolumeMesh (OVM) ASCII, OFF and OBJ.

meshio covers VTK, VTU (polygon and VTK_POLYHEDRON cells), Gmsh MSH and more; the polyhedral
benchmark meshes of polyLaplace are OVM ASCII, read here; OFF (any face degree) and OBJ
(texture coordinates, normals, groups, materials, faces written ``f a/b/c``) are read here
too, naming the file and line of every malformed statement.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import re
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from polyfem.errors import MeshError
from polyfem.lazy import lazy_module
from polyfem.mesh.mesh import CELL_FACES, CellLoops, Mesh
from polyfem.mesh.ragged import Ragged
from polyfem.mesh.tags import NO_TAG, TAG_ARRAYS, set_cell_tags, set_facet_tags, tag_values
from polyfem.mesh.vtk_files import Polyhedra, file_order, pyvista_multiblock, read_vtk, to_pyvista, write_vtu
from polyfem.mesh.xdmf import (CELL_GID, GHOST, GID, OWNER, is_polyfem_grid, read_xdmf_grid, uniform_grids,
                               write_xdmf_mesh, xdmf_pieces)

# meshio (and its VTK tables) load with the first file read or written: scripts and
# commands that generate their meshes do not pay for them
meshio = lazy_module("meshio")

_POLY2D = ("triangle", "quad", "polygon")
_VOL = ("tetra", "hexahedron", "wedge", "pyramid")
_IGNORED = ("vertex", "line", "line3")


def read_mesh(path) -> Mesh:
    """Read a mesh file.

    Parameters
    ----------
    path : str or Path
        ``.ovm`` (OpenVolumeMesh ASCII) or any format meshio reads (``.obj``, ``.off``,
        ``.vtk``, ``.vtu``, ``.msh``, ...). A file with volume cells gives a volume mesh;
        otherwise its polygons give a planar (all z = 0) or surface mesh. The pieces of a
        distributed run (``.pvtu``, or the ``.xdmf`` index) are read as one mesh; an
        ``.xdmf`` written by polyfem with several levels gives its last level (with a
        warning); other ``.xdmf`` files are read by meshio.

    Raises
    ------
    MeshError
        Missing or unreadable file, unknown format, no usable cells, or any defect
        :class:`Mesh` validation finds; the message names the file.
    """
    path = Path(path)
    src = str(path)
    if not path.is_file():
        raise MeshError(f"{src}: no such mesh file")
    if path.suffix.lower() == ".ovm":
        return read_ovm(path)
    suffix = path.suffix.lower()
    if suffix == ".pvtu":
        if not _is_polyfem_pvtu(path):
            for piece in pvtu_pieces(path):
                if not piece.is_file():
                    raise MeshError(f"{piece}: piece file missing (named by {src})")
            return _checked(from_meshio(read_vtk(path, merge_points=True), source=src))
        return read_pieces(path)
    if suffix in _VTK_ONLY:
        return _checked(from_meshio(read_vtk(path), source=src))
    if path.suffix.lower() == ".xdmf":
        mesh = _read_polyfem_xdmf(path)
        if mesh is not None:
            return mesh
    if path.suffix.lower() == ".off":
        mesh = read_off(path)
        _note_non_manifold(mesh)
        return mesh
    if path.suffix.lower() == ".obj":
        mesh = read_obj(path)
    else:
        try:
            with _unknown_vtk_types() as unknown, contextlib.redirect_stdout(None), contextlib.redirect_stderr(None):
                m = meshio.read(src)
        except meshio.ReadError as exc:
            if suffix in (".vtu", ".vtk"):
                return _checked(_read_through_vtk(path, exc))
            raise MeshError(f"{src}: meshio cannot read it ({exc})") from None
        except (Exception, SystemExit) as exc:  # meshio raises many kinds (even SystemExit) on bad files
            if suffix in (".vtu", ".vtk") and not _xml_defect(path):
                return _checked(_read_through_vtk(path, exc))
            raise MeshError(f"{src}: not a valid mesh file ({_xml_defect(path) or f'{type(exc).__name__}: {exc}'})") \
                from None
        if unknown and suffix in (".vtu", ".vtk") and set(unknown) <= {8, 11}:
            return _checked(from_meshio(read_vtk(path), source=src))  # pixels and voxels: VTK knows them
        if unknown:
            types = ", ".join(f"{t}{_VTK_NAMES.get(t, '')} ({c} cell{'s' if c > 1 else ''})"
                              for t, c in sorted(unknown.items()))
            raise MeshError(f"{src}: cells of VTK type {types} that meshio cannot read; they would be dropped (convert "
                            "them to standard cells or polyhedra, or remove them)")
        mesh = from_meshio(m, source=src)
    _note_non_manifold(mesh)
    return mesh


#: files only VTK reads (multiblock, structured grids, PolyData)
_VTK_ONLY = (".vtm", ".vtmb", ".vti", ".vtr", ".vts", ".vtp")


def _checked(mesh: Mesh) -> Mesh:
    _note_non_manifold(mesh)
    return mesh


def _read_through_vtk(path: Path, exc: BaseException) -> Mesh:
    """A .vtu or .vtk file meshio cannot read (VTK 9's XML version 2.x, legacy files with
    polyhedra), read by VTK; when VTK fails too, both reasons are given."""
    try:
        return from_meshio(read_vtk(path), source=str(path))
    except MeshError as vtk_exc:
        raise MeshError(f"{vtk_exc} (meshio: {type(exc).__name__}: {exc})") from None


def _is_polyfem_pvtu(path: Path) -> bool:
    """Whether a .pvtu index holds the pieces of a distributed polyfem run (their arrays
    declared in its PPointData)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return True  # pvtu_pieces names the defect
    return any(a.get("Name") == GID for a in root.iter("PDataArray"))


def _xml_defect(path: Path) -> str | None:
    """Where an XML mesh file (.vtu, .vtk XML) stops being well-formed: meshio only says
    that it cannot read it (and exits)."""
    if path.suffix.lower() not in (".vtu", ".pvtu", ".xdmf", ".xmf"):
        return None
    try:
        with open(path, "rb") as fh:
            if b'encoding="raw"' in fh.read(1 << 16):
                return None  # raw appended data: bytes after the XML, not well-formed by design
    except OSError:
        return None
    try:
        ET.parse(path)
    except ET.ParseError as exc:
        return f"the XML is cut off or malformed: {exc}; an interrupted write leaves such a file"
    except OSError:
        return None
    return None


#: names of the VTK cell types meshio does not read (vtkCellType.h)
_VTK_NAMES = {2: " (VTK_POLY_VERTEX)", 4: " (VTK_POLY_LINE)", 6: " (VTK_TRIANGLE_STRIP)",
              8: " (VTK_PIXEL: a pyvista ImageData cast to an unstructured grid)",
              11: " (VTK_VOXEL: a pyvista ImageData cast to an unstructured grid)",
              15: " (VTK_PENTAGONAL_PRISM)", 16: " (VTK_HEXAGONAL_PRISM)"}


@contextlib.contextmanager
def _unknown_vtk_types():
    """{VTK type: cell count} of the cells a VTK/VTU read meets and meshio does not know:
    meshio skips them with a printed note only, and a mesh without them would be silently
    another mesh. Wraps meshio's cell decoding for the duration of one read."""
    common = importlib.import_module("meshio._vtk_common")
    found: dict[int, int] = {}
    original = common.vtk_cells_from_data

    def counting(connectivity, offsets, types, *args, **kwargs):
        t = np.asarray(types)
        known = np.isin(t, list(common.vtk_to_meshio_type))
        for k, c in zip(*np.unique(t[~known], return_counts=True)):
            found[int(k)] = found.get(int(k), 0) + int(c)
        return original(connectivity, offsets, types, *args, **kwargs)

    modules = [mod for name in ("meshio.vtu._vtu", "meshio.vtk._vtk_51") if (mod := sys.modules.get(name)) is not None
               and getattr(mod, "vtk_cells_from_data", None) is original]
    for mod in modules:
        mod.vtk_cells_from_data = counting
    try:
        yield found
    finally:
        for mod in modules:
            mod.vtk_cells_from_data = original


def _note_non_manifold(mesh: Mesh) -> None:
    """Warn about pinched vertices of a polygon mesh read from a file (the families are
    assembled face by face and accept them; geometry processing on such a surface usually
    wants to know)."""
    nm = mesh.non_manifold_vertices
    if len(nm):
        warnings.warn(f"{mesh.source}: {len(nm)} non-manifold vertex{'es' if len(nm) > 1 else ''} (first: vertex "
                      f"{int(nm[0])}, where two sheets of the surface touch); `polyfem info` lists them",
                      stacklevel=3)


def _written_order(m, used: list[int]) -> np.ndarray | None:
    """The polyfem cell index of every cell of the blocks ``used`` when the file has
    polyfem's ``cell`` array (see :func:`to_meshio`) and it is a permutation, else None."""
    ids = m.cell_data.get("cell")
    if ids is None:
        return None
    try:
        ids = np.concatenate([np.asarray(ids[i]).ravel() for i in used]).astype(np.int64)
    except (IndexError, ValueError):
        return None
    if len(ids) and np.array_equal(np.sort(ids), np.arange(len(ids))):
        return ids
    return None


def from_meshio(m, source: str | None = None) -> Mesh:
    """Convert a ``meshio.Mesh`` (volume cells take precedence over polygons); a file
    written by polyfem gets its cell order back from its ``cell`` array. Tags (Gmsh physical
    groups, an integer cell-data array named as in :data:`polyfem.mesh.tags.TAG_ARRAYS`) of
    the cells become ``cell_tags``, those of the lower-dimensional elements (triangles and
    quads of a volume mesh, lines of a polygon mesh) ``facet_tags``; Gmsh's names become
    ``tag_names``."""
    blocks = [(c.type, c.data) for c in m.cells]
    kinds = [t for t, _ in blocks]
    vol_ids = [i for i, t in enumerate(kinds) if t in _VOL or t.startswith("polyhedron")]
    poly_ids = [i for i, t in enumerate(kinds) if t in _POLY2D or t.startswith("polygon")]
    vol = [blocks[i] for i in vol_ids]
    poly = [blocks[i] for i in poly_ids]
    other = sorted({t for t, _ in blocks} - {t for t, _ in vol + poly} - set(_IGNORED))
    if other and not vol:
        raise MeshError(f"{source}: unsupported cell types {other}; polyfem reads polygons and 3D cells")
    points = np.asarray(m.points, dtype=np.float64)
    if vol:
        used = vol_ids
        order = _written_order(m, used)
        if all(t in _VOL for t, _ in vol) and (order is None or len(vol) == 1):
            if order is not None:  # one block: reorder its rows
                vol = [(vol[0][0], np.asarray(vol[0][1])[np.argsort(order)])]
            mesh = Mesh(points, cells=[(t, np.asarray(d)) for t, d in vol], source=source)
        else:
            mesh = Mesh(points, cells=_volume_loops(vol, order, source), source=source)
        facets = [i for i in poly_ids if kinds[i] in ("triangle", "quad") or kinds[i].startswith("polygon")]
    else:
        if not poly:
            gmsh = "gmsh:physical" in m.cell_data
            raise MeshError(f"{source}: the file has no polygons or volume cells"
                            + (" (Gmsh saves only the elements of physical groups: add a physical group of the "
                               "surface or volume, or set Mesh.SaveAll = 1)" if gmsh else ""))
        used = poly_ids
        faces = []
        for _, d in poly:
            if isinstance(d, np.ndarray):
                faces.extend(d.tolist())
            else:
                faces.extend([list(map(int, f)) for f in d])
        order = _written_order(m, used)
        if order is not None:
            back = [None] * len(faces)
            for i, f in zip(order, faces):
                back[i] = f
            faces = back
        mesh = Mesh(points, faces, source=source)
        facets = [i for i in range(len(kinds)) if kinds[i] == "line"]
    _read_tags(mesh, m, blocks, used, order, facets, source)
    return mesh


def _read_tags(mesh, m, blocks, used, order, facets, source) -> None:
    """Cell and facet tags of a meshio mesh (see :func:`from_meshio`)."""
    name = next((n for n in TAG_ARRAYS if n in m.cell_data), None)
    field = getattr(m, "field_data", None) or {}
    if name is None:
        return
    gmsh = name == "gmsh:physical"
    data = m.cell_data[name]
    what = f"cell data {name!r}" if not gmsh else "the physical groups"

    def values(i):
        v = tag_values(data[i], what, source)
        return np.where(v == 0, NO_TAG, v) if gmsh else v  # Gmsh numbers its physical groups from 1

    cells = np.concatenate([values(i) for i in used])
    if order is not None:
        cells = cells[np.argsort(order)]
    if np.any(cells != NO_TAG):
        set_cell_tags(mesh, cells)
    if facets:
        arrays = [np.asarray(blocks[i][1], dtype=np.int64) for i in facets]  # fixed-size element blocks
        lengths = np.concatenate([np.full(len(b), b.shape[1]) for b in arrays])
        loops = Ragged(np.concatenate([b.ravel() for b in arrays]), np.r_[0, np.cumsum(lengths)])
        vals = np.concatenate([values(i) for i in facets])
        keep = np.flatnonzero(vals != NO_TAG)
        if len(keep):
            set_facet_tags(mesh, Mesh._subset(loops, keep), vals[keep], what)
    if gmsh:
        dims = {"vertex": 0, "line": 1, "line3": 1, "triangle": 2, "quad": 2, "polygon": 2}
        for i, (t, _) in enumerate(blocks):
            d = dims.get(t, 3)
            if d < mesh.tdim - 1 and i < len(data) and np.any(np.asarray(data[i]) > 0):
                tag = int(np.asarray(data[i]).ravel()[np.asarray(data[i]).ravel() > 0][0])
                named = next((n for n, (tid, dim) in _gmsh_groups(field) if tid == tag and dim == d), None)
                raise MeshError(f"{source}: physical group {named + ' ' if named else ''}(id {tag}) has dimension {d}; "
                                f"a {mesh.tdim}D mesh takes tags on its cells (dimension {mesh.tdim}) and boundary "
                                f"{'faces' if mesh.tdim == 3 else 'edges'} ({mesh.tdim - 1}): remove the group or "
                                "mesh its entities of those dimensions")
        mesh.tag_names = {n: (dim, tid) for n, (tid, dim) in _gmsh_groups(field) if dim in (mesh.tdim, mesh.tdim - 1)}


def _gmsh_groups(field: dict):
    """(name, (id, dim)) of meshio's field_data of a Gmsh file."""
    for n, v in field.items():
        v = np.asarray(v).ravel()
        if len(v) >= 2:
            yield n, (int(v[0]), int(v[1]))


def _volume_loops(blocks, order, source) -> CellLoops:
    """The face loops of meshio's volume blocks (polyhedra: a list of faces per cell;
    standard cells: their faces from :data:`CELL_FACES`) as one Ragged, without a Python
    object per vertex index; cell i of the file is polyfem's cell ``order[i]`` (identity
    when None)."""
    values, lengths, owner, start = [], [], [], 0
    for t, d in blocks:
        if isinstance(d, Polyhedra):
            few = np.flatnonzero(d.n_faces < 4)
            if len(few):
                raise MeshError(f"{source}: cell {start + int(few[0])} has {int(d.n_faces[few[0]])} faces; a closed "
                                "polyhedron needs at least 4")
            nf = d.n_faces
            lengths.append(d.faces.lengths)
            values.append(d.faces.values)
        elif t.startswith("polyhedron"):
            nf = np.fromiter((len(c) for c in d), dtype=np.int64, count=len(d))
            few = np.flatnonzero(nf < 4)
            if len(few):
                raise MeshError(f"{source}: cell {start + int(few[0])} has {int(nf[few[0]])} faces; a closed "
                                "polyhedron needs at least 4")
            faces = [f for c in d for f in c]
            lengths.append(np.fromiter((len(f) for f in faces), dtype=np.int64, count=len(faces)))
            values.append(np.concatenate(faces).astype(np.int64) if faces else np.zeros(0, dtype=np.int64))
        else:
            d = np.asarray(d, dtype=np.int64)
            tmpl = CELL_FACES[t]
            nf = np.full(len(d), len(tmpl), dtype=np.int64)
            lengths.append(np.tile([len(f) for f in tmpl], len(d)))
            values.append(np.concatenate([d[:, list(f)] for f in tmpl], axis=1).ravel())
        owner.append(np.repeat(start + np.arange(len(nf)), nf))
        start += len(nf)
    owner = np.concatenate(owner)
    loops = Ragged(np.concatenate(values), np.concatenate([[0], np.cumsum(np.concatenate(lengths))]))
    if order is not None:  # faces grouped by polyfem's cell order
        owner = np.asarray(order, dtype=np.int64)[owner]
        by = np.argsort(owner, kind="stable")
        loops, owner = Mesh._subset(loops, by), owner[by]
    return CellLoops(loops, owner)


def read_ovm(path) -> Mesh:
    """Read an OpenVolumeMesh ASCII file (``OVM ASCII`` header; vertices, edges, faces as
    half-edge lists, polyhedra as half-face lists; half-entity ``2i`` is entity ``i`` as
    stored, ``2i+1`` reversed)."""
    src = str(path)
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise MeshError(f"{src}: cannot read OVM file ({exc})") from None
    lines = [ln.strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln and not ln.startswith("#")]
    if not lines or not lines[0].upper().startswith("OVM ASCII"):
        raise MeshError(f"{src}: not an OVM ASCII file (first line must be 'OVM ASCII')")
    pos = 1

    def section(name):
        nonlocal pos
        if pos >= len(lines) or lines[pos].lower() != name.lower():
            got = lines[pos] if pos < len(lines) else "end of file"
            raise MeshError(f"{src}: expected section '{name}' at data line {pos + 1}, found {got!r}")
        try:
            n = int(lines[pos + 1])
        except (IndexError, ValueError):
            raise MeshError(f"{src}: section '{name}' needs its entry count on the next line") from None
        rows = lines[pos + 2 : pos + 2 + n]
        if len(rows) < n:
            raise MeshError(f"{src}: section '{name}' announces {n} entries but the file ends after {len(rows)}")
        pos += 2 + n
        return rows

    def flat(rows, name, dtype):
        try:
            return np.array(" ".join(rows).split(), dtype=dtype)
        except ValueError as exc:
            raise MeshError(f"{src}: bad number in section '{name}' ({exc})") from None

    def ragged(rows, name):
        vals = flat(rows, name, np.int64)
        lengths = np.fromiter((len(r.split()) for r in rows), dtype=np.int64, count=len(rows))
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        if len(rows) and np.any(vals[starts] != lengths - 1):
            i = int(np.flatnonzero(vals[starts] != lengths - 1)[0])
            raise MeshError(f"{src}: entry {i} of section '{name}' announces {vals[starts[i]]} items but lists {lengths[i] - 1}")
        keep = np.ones(len(vals), dtype=bool)
        keep[starts] = False
        off = np.concatenate([[0], np.cumsum(lengths - 1)])
        return Ragged(vals[keep], off)

    vrows = section("Vertices")
    points = flat(vrows, "Vertices", np.float64)
    if points.size != 3 * len(vrows):
        raise MeshError(f"{src}: every vertex needs 3 coordinates")
    points = points.reshape(-1, 3)
    erows = section("Edges")
    edges = flat(erows, "Edges", np.int64)
    if edges.size != 2 * len(erows):
        raise MeshError(f"{src}: every edge needs 2 vertex indices")
    edges = edges.reshape(-1, 2)
    faces_he = ragged(section("Faces"), "Faces")
    cells_hf = ragged(section("Polyhedra"), "Polyhedra")
    ne, nf = len(edges), len(faces_he)
    he = faces_he.values
    bad = np.flatnonzero((he < 0) | (he >= 2 * ne))
    if len(bad):
        i = int(faces_he.row_of[bad[0]])
        raise MeshError(f"{src}: face {i} has a bad half-edge list {faces_he[i].tolist()} (the file has {ne} edges)")
    e = edges[he // 2]
    loops = Ragged(np.where(he % 2 == 0, e[:, 0], e[:, 1]), faces_he.offsets)
    hf = cells_hf.values
    bad = np.flatnonzero((hf < 0) | (hf >= 2 * nf))
    if len(bad):
        i = int(cells_hf.row_of[bad[0]])
        raise MeshError(f"{src}: polyhedron {i} has a bad half-face list {cells_hf[i].tolist()} (the file has {nf} faces)")
    if len(cells_hf) == 0:
        raise MeshError(f"{src}: the file has no polyhedra")
    sub = Mesh._subset(loops, hf // 2)
    # OVM half-faces of a cell point into it: reverse the even (as stored) ones
    cell_loops = sub.reversed_rows(hf % 2 == 0)
    mesh = Mesh(points, cells=CellLoops(cell_loops, cells_hf.row_of), source=src)
    _ovm_tags(mesh, lines[pos:], loops, src)
    return mesh


_OVM_PROP = re.compile(r'^(VProp|EProp|HEProp|FProp|HFProp|CProp|MProp)\s+(?:(\w+)\s+"([^"]*)"|"([^"]*)"\s+(\w+))$')
_OVM_INT = ("int", "uint", "long", "ulong", "short", "ushort", "char", "uchar", "int32_t", "int64_t", "uint32_t",
            "size_t", "bool")


def _ovm_tags(mesh: Mesh, rest: list[str], face_loops: Ragged, src: str) -> None:
    """Cell and face tags of an OVM file's properties: a ``CProp`` or ``FProp`` whose name
    is a tag name (:data:`polyfem.mesh.tags.TAG_ARRAYS`), one value per polyhedron / face
    (−1: untagged); the other properties are skipped."""
    i = 0
    counts = {"CProp": mesh.n_cells, "FProp": len(face_loops)}
    while i < len(rest):
        m = _OVM_PROP.match(rest[i])
        if m is None:
            i += 1
            continue
        kind, typ, name = m.group(1), m.group(2) or m.group(5), m.group(3) if m.group(3) is not None else m.group(4)
        n = counts.get(kind)
        if n is None or name not in TAG_ARRAYS:
            i += 1
            continue
        rows = rest[i + 1 : i + 1 + n]
        if len(rows) < n:
            raise MeshError(f"{src}: property {kind} {name!r} lists {len(rows)} values for {n} entities")
        try:
            raw = np.array(rows, dtype=np.float64)
        except ValueError:
            raise MeshError(f"{src}: property {kind} {name!r} has a value that is not a number") from None
        if typ not in _OVM_INT and np.any(raw != np.round(raw)):
            bad = int(np.flatnonzero(raw != np.round(raw))[0])
            raise MeshError(f"{src}: property {kind} {name!r} holds non-integer values (entity {bad}: {raw[bad]}); "
                            "tags are integers")
        vals = np.full(n, NO_TAG, dtype=np.int64)
        keep = raw != -1
        vals[keep] = tag_values(raw[keep], f"property {kind} {name!r}", src)
        if kind == "CProp":
            set_cell_tags(mesh, vals)
        elif keep.any():
            set_facet_tags(mesh, Mesh._subset(face_loops, np.flatnonzero(keep)), vals[keep], f"property {name!r}")
        i += 1 + n


def read_off(path) -> Mesh:
    """Read an OFF file with polygons of any degree (meshio's reader takes triangles only)."""
    src = str(path)
    try:
        tokens = []
        for ln in Path(path).read_text().splitlines():
            ln = ln.split("#", 1)[0].strip()
            if ln:
                tokens.append(ln)
    except (OSError, UnicodeDecodeError) as exc:
        raise MeshError(f"{src}: cannot read OFF file ({exc})") from None
    if not tokens or not tokens[0].upper().endswith("OFF"):
        raise MeshError(f"{src}: not an OFF file (first line must be 'OFF')")
    head = tokens[0].split()[1:] or tokens[1].split()
    body = tokens[1:] if len(tokens[0].split()) > 1 else tokens[2:]
    try:
        nv, nf = int(head[0]), int(head[1])
        pts = np.array([list(map(float, ln.split()[:3])) for ln in body[:nv]])
        faces = []
        for i, ln in enumerate(body[nv : nv + nf]):
            parts = list(map(int, ln.split()))
            if len(parts) < parts[0] + 1:
                raise MeshError(f"{src}: face {i} announces {parts[0]} vertices but lists {len(parts) - 1}")
            faces.append(parts[1 : parts[0] + 1])
    except (ValueError, IndexError) as exc:
        raise MeshError(f"{src}: malformed OFF data ({exc})") from None
    if len(pts) != nv or len(faces) != nf:
        raise MeshError(f"{src}: the header announces {nv} vertices and {nf} faces, the file has {len(pts)} and {len(faces)}")
    return Mesh(pts.reshape(-1, 3), faces, source=src)


# OBJ statements that carry no polygon-mesh data: grouping, smoothing, materials, lines
# and points (Wavefront OBJ specification, "Grouping" and "Display/render attributes")
_OBJ_IGNORED = {"g", "o", "s", "usemtl", "mtllib", "l", "p", "vp", "mg", "lod", "bevel", "c_interp", "d_interp",
                "usemap", "maplib", "shadow_obj", "trace_obj"}


def _obj_index(tok: str, n: int, what: str, where: str) -> int:
    """A 1-based (or negative, relative) OBJ index into ``n`` entries, 0-based."""
    try:
        i = int(tok)
    except ValueError:
        raise MeshError(f"{where}: {what} index {tok!r} is not an integer") from None
    if i == 0 or i > n or i < -n:
        plural = "vertices" if what == "vertex" else what + "s"
        raise MeshError(f"{where}: {what} index {i} is out of range (the file has {n} {plural} before this line; "
                        "OBJ counts from 1, negative indices count back)")
    return i - 1 if i > 0 else n + i


def read_obj(path) -> Mesh:
    """Read a Wavefront OBJ polygon mesh.

    Vertices (``v x y z``; a fourth value and vertex colours are ignored), faces of any
    degree (``f a``, ``f a/b``, ``f a//c``, ``f a/b/c``, negative indices relative to the
    end), texture coordinates (``vt``) and normals (``vn``); groups, smoothing groups,
    materials, lines and points are skipped. Texture coordinates are kept as the point data
    ``obj:vt`` when every vertex has a single one, otherwise dropped with a warning (a seam
    gives a vertex several). Vertices that no face uses are dropped with a warning, and the
    file's 0-based vertex numbers kept as the point data ``source_vertex``.

    Raises
    ------
    MeshError naming the file, the line and the defect (a bad number, an index out of
    range, a face with fewer than 3 vertices, an unknown statement, no faces).
    """
    src = str(path)
    try:
        text = Path(path).read_text(errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise MeshError(f"{src}: cannot read OBJ file ({exc})") from None
    fast = _obj_fast(text)
    if fast is not None:
        return _with_obj_groups(_obj_mesh(src, *fast), text)
    pts, vts, faces, face_vt, face_line = [], [], [], [], []
    n_vn = 0
    for ln, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.endswith("\\"):  # a continued statement is not used by polygon meshes
            raise MeshError(f"{src}:{ln}: line continuations are not supported")
        key, *args = line.split()
        where = f"{src}:{ln}"
        if key == "v":
            if len(args) < 3:
                raise MeshError(f"{where}: a vertex needs 3 coordinates, got {len(args)} ({raw.strip()!r})")
            try:
                pts.append([float(a) for a in args[:3]])
            except ValueError:
                raise MeshError(f"{where}: a vertex coordinate is not a number ({raw.strip()!r})") from None
        elif key == "vt":
            try:
                vts.append([float(a) for a in args[:2]] + [0.0] * (2 - len(args[:2])))
            except ValueError:
                raise MeshError(f"{where}: a texture coordinate is not a number ({raw.strip()!r})") from None
        elif key == "vn":
            n_vn += 1
        elif key == "f":
            if len(args) < 3:
                raise MeshError(f"{where}: a face needs at least 3 vertices, got {len(args)} ({raw.strip()!r})")
            vs, ts = [], []
            for a in args:
                parts = a.split("/")
                if len(parts) > 3 or parts[0] == "":
                    raise MeshError(f"{where}: {a!r} is not a face vertex (v, v/vt, v//vn or v/vt/vn)")
                vs.append(_obj_index(parts[0], len(pts), "vertex", where))
                ts.append(_obj_index(parts[1], len(vts), "texture coordinate", where)
                          if len(parts) > 1 and parts[1] != "" else -1)
            faces.append(vs)
            face_vt.append(ts)
            face_line.append(ln)
        elif key in _OBJ_IGNORED:
            continue
        else:
            raise MeshError(f"{where}: unsupported OBJ statement {key!r} (polyfem reads v, vt, vn and f; "
                            f"free-form geometry is not a polygon mesh)")
    if not faces:
        raise MeshError(f"{src}: the file has no faces ({len(pts)} vertices)")
    points = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
    tv = np.array([t for ts in face_vt for t in ts], dtype=np.int64)
    uv = np.asarray(vts, dtype=np.float64).reshape(-1, 2)
    return _with_obj_groups(_obj_mesh(src, points, Ragged.from_rows(faces), uv, tv, face_line), text)


_OBJ_CORNER = re.compile(r"(\S+?)(?:/(\S*?))?(?:/\S*)?(?=\s|$)")


def _obj_fast(text: str):
    """The common OBJ file parsed with array operations: (points, faces, texture
    coordinates, each face corner's texture coordinate (−1: none), each face's line), or None
    for anything unusual (then the line-by-line reader runs and names the defect)."""
    try:
        if "\\" in text:
            return None
        lines = text.splitlines()
        if "#" in text:
            lines = [ln.split("#", 1)[0] for ln in lines]
        v, vt, f, fl = [], [], [], []
        for i, ln in enumerate(lines, start=1):
            if ln.startswith("v "):
                v.append(ln[2:])
            elif ln.startswith("f "):
                f.append(ln[2:])
                fl.append(i)
            elif ln.startswith("vt "):
                vt.append(ln[3:])
            elif ln.startswith("vn ") or not ln.strip() or ln.split(None, 1)[0] in _OBJ_IGNORED:
                continue
            else:
                return None
        if not f:
            return None
        points = np.array(" ".join(v).split(), dtype=np.float64)
        if points.size != 3 * len(v):
            return None
        uv = np.array(" ".join(vt).split(), dtype=np.float64)
        if uv.size != 2 * len(vt):
            return None
        lengths = np.fromiter((len(ln.split()) for ln in f), dtype=np.int64, count=len(f))
        ftext = " ".join(f)
        if "/" in ftext:
            if re.search(r"/[^\s/]*/[^\s/]*/", ftext):  # a corner with more than three parts
                return None
            pairs = _OBJ_CORNER.findall(ftext)  # (vertex, texture coordinate or "")
            if len(pairs) != lengths.sum():
                return None
            vi = np.array([a for a, _ in pairs], dtype=np.int64)
            ti = np.array([b or "0" for _, b in pairs], dtype=np.int64)
        else:
            vi = np.array(ftext.split(), dtype=np.int64)
            ti = np.zeros(len(vi), dtype=np.int64)
        nv, nt = len(v), len(vt)
        if lengths.min() < 3 or np.any(vi < 1) or np.any(vi > nv) or np.any(ti < 0) or np.any(ti > nt):
            return None  # negative (relative) indices and defects: the careful reader
        offsets = np.concatenate([[0], np.cumsum(lengths)])
        return points.reshape(-1, 3), Ragged(vi - 1, offsets), uv.reshape(-1, 2), ti - 1, fl
    except (ValueError, IndexError, OverflowError):
        return None


def _with_obj_groups(mesh: Mesh, text: str) -> Mesh:
    """Cell tags of the OBJ's groups (``g``; without groups its materials, ``usemtl``): tag
    ids 1, 2, ... in the order the names first appear, the names in ``tag_names``; faces
    before the first group are untagged."""
    if "g " not in text and "usemtl " not in text:
        return mesh
    by = {"g": [], "usemtl": []}
    current = {"g": None, "usemtl": None}
    for ln in text.splitlines():
        key, _, rest = ln.partition(" ")
        if key in current:
            current[key] = rest.split("#", 1)[0].strip() or None
        elif key == "f":
            by["g"].append(current["g"])
            by["usemtl"].append(current["usemtl"])
    names = by["g"] if any(n is not None for n in by["g"]) else by["usemtl"]
    if len(names) != mesh.n_faces or all(n is None for n in names):
        return mesh
    ids = {}
    for n in names:
        if n is not None and n not in ids:
            ids[n] = len(ids) + 1
    set_cell_tags(mesh, np.array([ids.get(n, NO_TAG) for n in names], dtype=np.int64))
    mesh.tag_names = {n: (2, i) for n, i in ids.items()}
    return mesh


def _obj_mesh(src, points, loops, vts, tv, face_line) -> Mesh:
    """The Mesh of parsed OBJ data (texture coordinates, unused vertices; see read_obj)."""
    point_data = {}
    if len(vts) and np.all(tv >= 0):
        # one texture coordinate per vertex, or none kept
        code = np.unique(loops.values.astype(np.int64) * len(vts) + tv)  # (vertex, vt) used together
        pairs = np.stack([code // len(vts), code % len(vts)], axis=1)
        consistent = len(pairs) == len(np.unique(pairs[:, 0]))
        if consistent:
            uv = np.zeros((len(points), 2))
            uv[pairs[:, 0]] = np.asarray(vts)[pairs[:, 1]]
            point_data["obj:vt"] = uv
        else:
            warnings.warn(f"{src}: texture coordinates dropped: some vertices have several (seams); polyfem keeps "
                          "them only when each vertex has one", stacklevel=2)
    used = np.zeros(len(points), dtype=bool)
    used[loops.values] = True
    if not used.all():
        keep = np.flatnonzero(used)
        renumber = np.full(len(points), -1, dtype=np.int64)
        renumber[keep] = np.arange(len(keep))
        dropped = len(points) - len(keep)
        warnings.warn(f"{src}: dropped {dropped} vert{'ex' if dropped == 1 else 'ices'} that no face uses (first: vertex "
                      f"{int(np.flatnonzero(~used)[0]) + 1} of the file); the file's numbers are the point data "
                      "'source_vertex'", stacklevel=2)
        loops = Ragged(renumber[loops.values], loops.offsets)
        points = points[keep]
        point_data = {k: v[keep] for k, v in point_data.items()}
        point_data["source_vertex"] = keep
    try:
        mesh = Mesh(points, loops, source=src)
    except MeshError as exc:
        raise _with_obj_line(exc, src, face_line, point_data.get("source_vertex", np.arange(len(points)))) from None
    mesh.point_data.update(point_data)
    return mesh


def _with_obj_line(exc: MeshError, src: str, face_line: list[int], file_vertex: np.ndarray) -> MeshError:
    """The mesh validation's message in the file's terms: the line of the first face it
    names, the faces' lines, and vertex numbers as the file's (1-based, before unused
    vertices were dropped)."""
    msg = str(exc)
    faces = [int(i) for m in re.finditer(r"\bfaces? \[?([\d, ]+)\]?", msg) for i in re.findall(r"\d+", m.group(1))]
    faces = [i for i in faces if i < len(face_line)]

    def vertex(m):
        ids = [int(i) for i in re.findall(r"\d+", m.group(2))]
        named = [str(int(file_vertex[i]) + 1) if i < len(file_vertex) else str(i) for i in ids]
        return f"{m.group(1)} {' and '.join(named)} of the file"

    msg = re.sub(r"\b(vertex|vertices) (\d+(?: and \d+)?)", vertex, msg)
    if faces:
        lines = sorted({face_line[i] for i in faces})
        msg = msg.replace(f"{src}: ", f"{src}:{face_line[faces[0]]}: ", 1)
        if len(lines) > 1:
            msg += f" (lines {', '.join(map(str, lines))})"
    return MeshError(msg)


def write_obj(path, mesh: Mesh):
    """Write a polygon mesh as OBJ (any face degree, the face order kept; texture
    coordinates ``obj:vt`` when the mesh has them)."""
    pts = mesh.points if mesh.dim == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
    lines = ["# written by polyfem"] + ["v " + " ".join(repr(float(c)) for c in p) for p in pts]
    uv = mesh.point_data.get("obj:vt")
    if uv is not None:
        lines += ["vt " + " ".join(repr(float(c)) for c in t[:2]) for t in np.asarray(uv)]
        faces = ["f " + " ".join(f"{i + 1}/{i + 1}" for i in f.tolist()) for f in mesh.faces]
    else:
        faces = ["f " + " ".join(str(i + 1) for i in f.tolist()) for f in mesh.faces]
    if mesh.cell_tags is not None:  # the cell tags as groups, named as the mesh names them
        names = {i: n for n, (d, i) in mesh.tag_names.items() if d == 2}
        t = mesh.cell_tags
        start = np.flatnonzero(np.r_[True, t[1:] != t[:-1]])
        for k in start[::-1]:
            faces.insert(int(k), "g" if t[k] == NO_TAG else f"g {names.get(int(t[k]), f'tag{int(t[k])}')}")
    lines += faces
    Path(path).write_text("\n".join(lines) + "\n")


def write_off(path, mesh: Mesh):
    """Write a polygon mesh as OFF (any face degree)."""
    pts = mesh.points if mesh.dim == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
    lines = ["OFF", f"{mesh.n_vertices} {mesh.n_faces} {mesh.n_edges}"]
    lines += [" ".join(repr(float(c)) for c in p) for p in pts]
    lines += [" ".join(map(str, [len(f), *f.tolist()])) for f in mesh.faces]
    Path(path).write_text("\n".join(lines) + "\n")


def _runs(keys):
    """Consecutive runs of equal keys: list of (key, start, stop)."""
    keys = np.asarray(keys)
    if len(keys) == 0:
        return []
    cut = np.flatnonzero(keys[1:] != keys[:-1]) + 1
    starts = np.concatenate([[0], cut])
    stops = np.concatenate([cut, [len(keys)]])
    return [(keys[a], int(a), int(b)) for a, b in zip(starts, stops)]


# meshio orders a wedge's vertices as Gmsh does (the first triangle's normal pointing into
# the cell, VTK's pointing out) and permutes them when it writes VTK files (meshio
# _vtk_common.meshio_to_vtk_order); the permutation is its own inverse
MESHIO_WEDGE = np.array([0, 2, 1, 3, 5, 4])
# the order of the blocks of a volume mesh: VTK's linear cells, then general polyhedra
_VTK_ORDER = ("tetra", "pyramid", "wedge", "hexahedron", "polyhedron")


def to_meshio(mesh: Mesh, point_data=None, cell_data=None):
    """A ``meshio.Mesh`` of ``mesh`` with ``cell_data`` rows (one per cell) attached.

    Cells are grouped by type: polygons by degree (``triangle``, ``quad``, ``polygon``);
    volume cells as VTK's tetrahedra, pyramids, wedges and hexahedra — or, when the mesh
    has general polyhedra (meshio's VTU writer cannot mix them with other types), all as
    VTK_POLYHEDRON blocks by vertex count (meshio regroups them that way when it reads).
    Within a group the cell order is kept; when the grouping reorders the cells, the cell
    data follow and a ``cell`` array holds the polyfem cell index (``read_mesh`` restores
    the order from it)."""
    pts = mesh.points if mesh.dim == 3 else np.column_stack([mesh.points, np.zeros(mesh.n_vertices)])
    blocks = []
    if mesh.kind == "volume":
        types = mesh.cell_types
        if (types == "polyhedron").any():  # meshio's VTU writer cannot mix VTK_POLYHEDRON with other types
            types = np.full(len(types), "polyhedron")
        rank = np.array([_VTK_ORDER.index(t) for t in types])
        nv = mesh.cell_vertices.lengths
        order = np.lexsort((np.where(types == "polyhedron", nv, 0), rank))
        loops, _ = mesh.cell_face_loops
        for t in _VTK_ORDER[:-1]:
            cells = order[types[order] == t]
            if len(cells):
                conn = mesh.vtk_connectivity(cells, t)
                blocks.append((t, conn[:, MESHIO_WEDGE] if t == "wedge" else conn))
        poly = order[types[order] == "polyhedron"]
        for k, a, b in _runs(nv[poly]):
            cells = []
            for c in poly[a:b]:
                lo, hi = mesh.cells.offsets[c], mesh.cells.offsets[c + 1]
                cells.append([loops[j] for j in range(lo, hi)])
            blocks.append((f"polyhedron{int(k)}", cells))
    else:
        f = mesh.faces
        order = np.argsort(f.lengths, kind="stable")
        for k, a, b in _runs(f.lengths[order]):
            rows = order[a:b]
            arr = f.values[f.offsets[rows][:, None] + np.arange(int(k))]
            blocks.append(({3: "triangle", 4: "quad"}.get(int(k), "polygon"), arr))
    cd = {}
    cell_data = dict(cell_data or {})
    if not np.array_equal(order, np.arange(mesh.n_cells)):
        cell_data.setdefault("cell", np.arange(mesh.n_cells))
    runs = [(a, b) for _, a, b in _split_bounds(blocks)]
    for name, vals in cell_data.items():
        vals = np.asarray(vals)
        if len(vals) != mesh.n_cells:
            raise MeshError(f"cell_data[{name!r}] has {len(vals)} rows, the mesh has {mesh.n_cells} cells")
        vals = vals[order]
        cd[name] = [vals[a:b] for a, b in runs]
    pd = {}
    for name, vals in {**mesh.point_data, **(point_data or {})}.items():
        vals = np.asarray(vals)
        vals = vals if vals.dtype.kind in "iu" else vals.astype(float)  # indices stay integers
        if len(vals) != mesh.n_vertices:
            raise MeshError(f"point_data[{name!r}] has {len(vals)} rows, the mesh has {mesh.n_vertices} vertices")
        if vals.ndim == 2 and vals.shape[1] == 2:
            vals = np.column_stack([vals, np.zeros(len(vals))])  # ParaView wants 3-vectors
        pd[name] = vals
    return meshio.Mesh(pts, blocks, point_data=pd, cell_data=cd)


def _split_bounds(blocks):
    start = 0
    for name, data in blocks:
        n = len(data)
        yield name, start, start + n
        start += n


#: the cell types of the formats written through meshio that do not hold every polygon or
#: volume cell (Gmsh 2.2, STL, PLY, Medit, Abaqus), as meshio's writers take them
FORMAT_CELLS = {".msh": {"line", "triangle", "quad", "tetra", "hexahedron", "wedge", "pyramid"}, ".stl": {"triangle"},
                ".ply": {"triangle", "quad", "polygon"}, ".mesh": {"triangle", "quad", "tetra", "hexahedron"},
                ".inp": {"triangle", "quad", "tetra", "hexahedron", "wedge"}}
#: what write_mesh writes, by extension
WRITE_FORMATS = (".vtu", ".vtk", ".vtm", ".ovm", ".off", ".obj", ".xdmf", ".msh", ".ply", ".stl", ".mesh", ".med")


def write_mesh(path, mesh: Mesh, point_data=None, cell_data=None, component_names=None):
    """Write a mesh file.

    Parameters
    ----------
    path : str or Path
        The format follows the extension: ``.vtu`` (:func:`polyfem.mesh.vtk_files.write_vtu`:
        native VTK cell types, also inside meshes that mix them with general polyhedra),
        ``.vtk`` (legacy VTK, written by VTK), ``.ovm`` (OpenVolumeMesh ASCII, volume
        meshes), ``.off`` and ``.obj`` (polygon meshes), ``.xdmf`` (XDMF ``Mixed`` topology
        with an ``.h5`` beside it), and the other formats of meshio (``.msh``, ``.ply``,
        ``.stl``, ...) for the cells they hold.
    mesh : Mesh
    point_data : dict of name -> (n_vertices, ...) arrays, optional
    cell_data : dict of name -> (n_cells, ...) arrays, optional
        Per face (polygon meshes) or per cell (volume meshes), in cell order.
    component_names : dict of name -> list of str, optional
        The components' names of an array (VTU: ParaView shows them).

    Returns
    -------
    The arrays written (``.vtu``: a :class:`~polyfem.mesh.vtk_files.Written`; meshio
    formats: the ``meshio.Mesh``), or None.

    Raises
    ------
    MeshError naming the file: a format that cannot hold the mesh's kind (OFF/OBJ volume
    meshes, OVM polygon meshes, STL of polygons with more than 3 corners), or a failed write.
    """
    path = Path(path)
    if path.parent and not path.parent.exists():
        os.makedirs(path.parent, exist_ok=True)
    suffix = path.suffix.lower()
    if suffix in (".off", ".obj"):
        if mesh.kind == "volume":
            raise MeshError(f"{path}: {suffix[1:].upper()} holds polygon meshes; write volume meshes as .vtu or .ovm")
        return (write_off if suffix == ".off" else write_obj)(path, mesh)
    if suffix == ".ovm":
        return write_ovm(path, mesh)
    try:
        if suffix in (".vtu", ".vtk", ".vtm", ".xdmf", ".xmf"):
            point_data = {**mesh.point_data, **(point_data or {})}
            if mesh.cell_tags is not None:  # the cell tags written back (read again as tags)
                cell_data = {"tag": mesh.cell_tags, **(cell_data or {})}
        if suffix == ".vtu":
            return write_vtu(path, mesh, point_data, cell_data, component_names)
        if suffix in (".vtk", ".vtm"):
            cells = dict(cell_data or {})
            if not np.array_equal(file_order(mesh), np.arange(mesh.n_cells)):
                cells.setdefault("cell", np.arange(mesh.n_cells))  # readers regroup the cells by type
            grid = to_pyvista(mesh, point_data, cells)
            (pyvista_multiblock(grid) if suffix == ".vtm" else grid).save(str(path), binary=True)
            return None
        if suffix in (".xdmf", ".xmf"):
            return write_xdmf_mesh(path, mesh, point_data, cell_data)
    except OSError as exc:
        raise MeshError(f"{path}: cannot write mesh ({exc})") from None
    m = to_meshio(mesh, point_data, cell_data) if suffix != ".msh" else _gmsh_meshio(mesh, point_data, cell_data)
    if mesh.kind == "volume" and any(c.type.startswith("polyhedron") for c in m.cells):
        raise MeshError(f"{path}: the {suffix} format has no general polyhedra; write the mesh as .vtu, .vtk, .ovm "
                        "or .xdmf")
    held = FORMAT_CELLS.get(suffix)
    if held is not None:
        bad = next((c.type for c in m.cells if c.type not in held), None)
        if bad is not None:
            raise MeshError(f"{path}: the {suffix} format has no {bad} cells (it holds {', '.join(sorted(held))}); "
                            "write the mesh as .vtu, .vtk or .xdmf")
    # Gmsh 2.2 (meshio would take .msh for ANSYS; 4.1 needs Gmsh's entity records)
    fmt = {".msh": "gmsh22"}.get(suffix)
    said = io.StringIO()
    try:
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # Gmsh as text: meshio reads its own binary $ElementData wrongly
            meshio.write(str(path), m, file_format=fmt, **({"binary": False} if fmt == "gmsh22" else {}))
    except Exception as exc:
        raise MeshError(f"{path}: cannot write mesh ({type(exc).__name__}: {exc})") from None
    # meshio's writers skip the cells their format has no type for with a printed note only
    dropped = [ln.strip() for ln in said.getvalue().splitlines()
               if any(w in ln for w in ("not supported", "Discarding", "skipping", "No triangle cells"))]
    if dropped:
        path.unlink(missing_ok=True)
        raise MeshError(f"{path}: the {suffix} format cannot hold this {mesh.kind} mesh's cells (meshio: "
                        f"{dropped[0].removeprefix('Warning: ')}); write it as .vtu, .vtk or .xdmf")
    return m


def _gmsh_meshio(mesh: Mesh, point_data, cell_data):
    """The meshio mesh of a Gmsh file: the cell tags as physical groups of the cells, the
    tagged facets as elements of their physical groups (triangles and quads of a volume
    mesh, lines of a polygon mesh), the tag names as $PhysicalNames."""
    tags = np.zeros(mesh.n_cells, dtype=np.int64) if mesh.cell_tags is None else \
        np.where(mesh.cell_tags == NO_TAG, 0, mesh.cell_tags)
    m = to_meshio(mesh, point_data, {**(cell_data or {}), "gmsh:physical": tags, "gmsh:geometrical": tags})
    m.cell_data.pop("cell", None)  # Gmsh keeps the element order of every block
    if mesh.facet_tags is not None:
        on = np.flatnonzero(mesh.facet_tags != NO_TAG)
        if mesh.kind == "volume":
            loops = Mesh._subset(mesh.faces, on)
            groups = [(k, on[rows], block) for k, (rows, block) in loops.groups().items()]
            kinds = {3: "triangle", 4: "quad"}
        else:
            groups = [(2, on, mesh.edges[on])]
            kinds = {2: "line"}
        for k, ids, block in groups:
            if k not in kinds:
                raise MeshError(f"Gmsh .msh: a tagged face with {k} corners has no Gmsh element type")
            m.cells.append(meshio.CellBlock(kinds[k], np.asarray(block)))
            for name in m.cell_data:
                m.cell_data[name].append(mesh.facet_tags[ids] if name.startswith("gmsh:")
                                         else np.zeros((len(ids),) + np.shape(m.cell_data[name][0])[1:]))
    m.field_data = {n: np.array([i, d]) for n, (d, i) in mesh.tag_names.items()}
    return m


def write_ovm(path, mesh: Mesh) -> None:
    """Write a volume mesh as OpenVolumeMesh ASCII (the format :func:`read_ovm` reads):
    the mesh's edges, faces as half-edge loops, polyhedra as half-faces (``2f + 1``: face f
    reversed, pointing into the cell, when its stored loop points out of it)."""
    if mesh.kind != "volume":
        raise MeshError(f"{path}: OVM holds volume meshes here; write polygon meshes as .obj, .off or .vtu")
    e = mesh.edges
    f = mesh.faces
    fe = mesh.face_edges
    he = 2 * fe + (e[fe, 0] != f.values)  # 2e when the loop runs along the edge's direction
    # OVM: a cell lists its faces as the half-faces whose normals point into it
    hf = 2 * mesh.cells.values + (mesh.cell_face_signs > 0)

    def rows(r: Ragged) -> list[str]:
        parts = np.split(r.values, r.offsets[1:-1])
        return [f"{len(p)} " + " ".join(map(str, p.tolist())) for p in parts]

    lines = ["OVM ASCII", "Vertices", str(mesh.n_vertices)]
    lines += [" ".join(repr(float(c)) for c in p) for p in mesh.points]
    lines += ["Edges", str(len(e))] + [f"{a} {b}" for a, b in e.tolist()]
    lines += ["Faces", str(len(f))] + rows(Ragged(he, f.offsets))
    lines += ["Polyhedra", str(mesh.n_cells)] + rows(Ragged(hf, mesh.cells.offsets))
    if mesh.cell_tags is not None:  # tags as OVM properties (−1: untagged), read back by read_ovm
        lines += ['CProp int "tag"'] + [str(int(t)) for t in mesh.cell_tags]
    if mesh.facet_tags is not None:
        lines += ['FProp int "tag"'] + [str(int(t)) for t in mesh.facet_tags]
    Path(path).write_text("\n".join(lines) + "\n")


# ------------------------------------------------------------------ VTU pieces (.pvtu)


def _read_polyfem_xdmf(path: Path) -> Mesh | None:
    """The mesh of an XDMF file polyfem wrote (the pieces' index, or the last level of a
    run's collection); None for other XDMF files."""
    pieces = xdmf_pieces(path)
    if pieces:
        return _merge_pieces(path, pieces)
    grids = uniform_grids(path)
    if not grids or not all(is_polyfem_grid(g) for g in grids):
        return None
    if len(grids) > 1:
        warnings.warn(f"{path}: {len(grids)} levels; the mesh of the last one ({grids[-1].get('Name')}) is read",
                      stacklevel=3)
    mesh, _, cells = read_xdmf_grid(path, grids[-1])
    name = next((n for n in TAG_ARRAYS if n in cells), None)
    if name is not None:  # the cell tags polyfem wrote (cells in mesh order)
        set_cell_tags(mesh, tag_values(cells[name], f"cell data {name!r}", str(path)))
    return mesh


def mesh_pieces(path) -> list[Path]:
    """The pieces of a distributed run's index: a ``.pvtu`` (VTU pieces) or an ``.xdmf``
    (XDMF pieces; [] for an XDMF file that is no such index)."""
    return xdmf_pieces(path) if Path(path).suffix.lower() == ".xdmf" else pvtu_pieces(path)


def pvtu_pieces(path) -> list[Path]:
    """The piece files of a ``.pvtu`` index, in order (paths relative to the index)."""
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"{path}: no such mesh file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise MeshError(f"{path}: not a valid .pvtu file ({exc})") from None
    grid = root.find("PUnstructuredGrid")
    if grid is None:
        raise MeshError(f"{path}: no PUnstructuredGrid element (a .pvtu index of VTU pieces is expected)")
    pieces = [p.get("Source") for p in grid.findall("Piece")]
    if not pieces or any(p is None for p in pieces):
        raise MeshError(f"{path}: a Piece without Source (or no Piece at all)")
    return [path.parent / p for p in pieces]


def read_piece(piece: Path):
    """(mesh, point arrays, cell arrays in mesh order) of one VTU or XDMF piece."""
    piece = Path(piece)
    if not piece.is_file():
        raise MeshError(f"{piece}: piece file missing")
    if piece.suffix.lower() == ".xdmf":
        mesh, pd, cd = read_xdmf_grid(piece)
        cd = {k: np.asarray(v).ravel() for k, v in cd.items() if k in (CELL_GID, GHOST)}
    else:
        try:
            with contextlib.redirect_stdout(None), contextlib.redirect_stderr(None):
                m = meshio.read(str(piece))
        except (Exception, SystemExit):  # meshio raises many kinds (and cannot read mixed polyhedra)
            m = read_vtk(piece)
        mesh = from_meshio(m, source=str(piece))
        cd = {k: np.concatenate([np.asarray(b).ravel() for b in v]) for k, v in m.cell_data.items()
              if k in (CELL_GID, GHOST, "cell")}
        if "cell" in cd:  # the piece's rows in file order -> mesh order (see polyfem.mesh.io.to_meshio)
            order = cd.pop("cell").astype(np.int64)
            if np.array_equal(np.sort(order), np.arange(len(order))):
                cd = {k: v[np.argsort(order)] for k, v in cd.items()}
        pd = m.point_data
    pd = {k: np.asarray(v) for k, v in pd.items() if k in (GID, OWNER)}
    missing = [k for k in (GID, OWNER) if k not in pd] + [k for k in (CELL_GID, GHOST) if k not in cd]
    if missing:
        raise MeshError(f"{piece}: no {missing[0]} array (pieces of a distributed polyfem run carry "
                        f"{GID}, {OWNER}, {CELL_GID} and {GHOST}); read a serial mesh file instead")
    return mesh, pd, cd


def read_pieces(path):
    """The whole mesh of the pieces of a distributed polyfem run (``.pvtu`` or ``.xdmf``
    index): every piece's own cells (ghost cells dropped), vertices merged by their global
    index, cells in the order of their global index."""
    return _merge_pieces(path, mesh_pieces(path))


def _merge_pieces(path, pieces: list[Path]) -> Mesh:
    if not pieces:
        raise MeshError(f"{path}: not an index of pieces (a .pvtu or .xdmf written by a distributed polyfem run)")
    parts = [read_piece(p) for p in pieces]
    n = max(int(pd[GID].max(initial=-1)) for _, pd, _ in parts) + 1
    points = np.zeros((n, parts[0][0].points.shape[1]))
    values, lengths, owner, claimed = [], [], [], 0
    for mesh, pd, cd in parts:
        claimed += int((cd[GHOST] == 0).sum())
        gid = pd[GID].astype(np.int64).ravel()
        points[gid] = mesh.points
        loops, of = mesh.cell_face_loops if mesh.kind == "volume" else (mesh.faces, np.arange(mesh.n_cells))
        keep = np.flatnonzero(cd[GHOST][of] == 0)
        sub = Mesh._subset(loops, keep)
        values.append(gid[sub.values])
        lengths.append(sub.lengths)
        owner.append(cd[CELL_GID].astype(np.int64)[of[keep]])
    owner = np.concatenate(owner)
    by = np.argsort(owner, kind="stable")
    owner = owner[by]
    cells = np.unique(owner)
    if claimed != len(cells):
        raise MeshError(f"{path}: a cell is the own cell of two pieces (pieces of different runs?)")
    if not np.array_equal(cells, np.arange(len(cells))):
        raise MeshError(f"{path}: the pieces' own cells are not numbered 0..{len(cells) - 1} (pieces missing or of "
                        "different runs?)")
    loops = Mesh._subset(Ragged(np.concatenate(values), np.r_[0, np.cumsum(np.concatenate(lengths))]), by)
    if parts[0][0].kind == "volume":
        return Mesh(points, cells=CellLoops(loops, owner), source=str(path))
    return Mesh(points, loops, source=str(path))

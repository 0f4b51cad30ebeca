"""The polyfem mesh model: planar and surface polygon meshes, polyhedral volume meshes.

Storage is made for vectorized work: faces (vertex loops) and cells (lists of faces) are
:class:`~polyfem.mesh.ragged.Ragged` arrays, and derived connectivity and geometry are
computed once, on first use, and cached.

Kinds
-----
``planar``  points (n, 2), polygon faces (counter-clockwise after validation).
``surface`` points (n, 3), polygon faces, consistently oriented; faces need be neither
            planar nor convex.
``volume``  points (n, 3), cells made of faces; every cell is closed, its faces are stored
            once and ``cell_face_signs`` tells whether a face's loop points out of a cell.
"""

from __future__ import annotations

import warnings
from types import MappingProxyType

import numpy as np

from polyfem.errors import MeshError
from polyfem.text import shorten_lists
from polyfem.mesh.ragged import Ragged
from polyfem.mesh.geometry import MeshGeometry
from polyfem.mesh.topology import MeshTopology
from polyfem.mesh.validation import MeshValidation
from polyfem.mesh.cells import CELL_FACES, MAX_COORDINATE, CellLoops, unique_rows


class Mesh(MeshValidation, MeshTopology, MeshGeometry):
    """A polygon (planar or surface) or polyhedral volume mesh.

    Parameters
    ----------
    points : (n, 2) or (n, 3) array_like
        Vertex coordinates. 3D points whose z are all zero, given with faces, make a
        planar mesh (z is dropped).
    faces : list of index sequences or (m, k) int array, optional
        Polygons as vertex loops (planar and surface meshes).
    cells : optional
        Volume cells: an (m, 4) array of tetrahedra, an (m, 8) array of hexahedra (VTK
        order), or a list where each cell is a list of faces (vertex loops).
    source : str, optional
        File the mesh came from; named in error messages.

    Raises
    ------
    MeshError
        Indices out of range, faces with fewer than 3 or repeated vertices, non-finite
        coordinates, zero-area faces, zero-volume cells, non-manifold edges or faces,
        non-orientable surfaces, cells that are not closed. Faces or cells whose orientation
        is merely inconsistent are re-oriented with a warning.

    Examples
    --------
    >>> import polyfem
    >>> polyfem.Mesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2, 3]])
    Mesh(planar, 4 vertices, 1 faces)
    >>> import numpy as np
    >>> cube = polyfem.Mesh([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)],
    ...                     cells=np.array([[0, 1, 3, 2, 4, 5, 7, 6]]))  # an (m, 8) array: hexahedra
    >>> cube.kind, cube.n_cells, round(float(cube.cell_volumes[0]), 12)
    ('volume', 1, 1.0)
    >>> polyfem.Mesh([[0, 0], [1, 0], [2, 0]], [[0, 1, 2]])
    Traceback (most recent call last):
    ...
    polyfem.errors.MeshError: face 0 has zero area (its vertices are collinear or repeated)
    """

    # defaults of meshes made without __init__ (set per instance by every constructor)
    cell_tags = None
    facet_tags = None
    tag_names = MappingProxyType({})

    def __init__(self, points, faces=None, cells=None, *, source: str | None = None):
        self.source = source
        #: per-vertex arrays that came with the file (e.g. ``obj:vt``, ``source_vertex``);
        #: written with the mesh
        self.point_data: dict[str, np.ndarray] = {}
        #: tags (see :mod:`polyfem.mesh.tags`): per cell, per facet (volume: faces, polygon
        #: meshes: edges), and their names (name -> (dimension, id))
        self.cell_tags: np.ndarray | None = None
        self.facet_tags: np.ndarray | None = None
        self.tag_names: dict[str, tuple[int, int]] = {}
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] not in (2, 3):
            raise self._error(f"points must be an (n, 2) or (n, 3) array, got shape {pts.shape}")
        bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
        if len(bad):
            raise self._error(f"vertex {bad[0]} has a non-finite coordinate {pts[bad[0]].tolist()} ({len(bad)} such vertices)")
        if len(pts) and np.abs(pts).max() > MAX_COORDINATE:
            far = int(np.argmax(np.abs(pts).max(axis=1)))
            raise self._error(f"vertex {far} has a coordinate of {np.abs(pts[far]).max():.3g}: beyond "
                              f"{MAX_COORDINATE:.0e} the volumes and squared lengths overflow; rescale the mesh")
        if (faces is None) == (cells is None):
            raise self._error("give exactly one of faces= (polygon mesh) or cells= (volume mesh)")
        if cells is not None:
            if pts.shape[1] != 3:
                raise self._error("a volume mesh needs 3D points")
            self.kind = "volume"
            self.points = pts
            self._build_volume(cells)
        else:
            if pts.shape[1] == 3 and len(pts) and np.all(pts[:, 2] == 0.0):
                pts = pts[:, :2].copy()
            self.points = pts
            self.kind = "planar" if pts.shape[1] == 2 else "surface"
            self._build_polygons(faces)
        self.points.setflags(write=False)

    @classmethod
    def from_oriented_faces(cls, points, faces: Ragged, cells: Ragged, signs) -> "Mesh | None":
        """A volume mesh from its distinct faces (vertex loops) and every cell's face ids with
        orientation signs (+1: the loop points out of the cell), for generators whose cells
        are closed and oriented by construction (the Voronoi generator): the checks of
        :meth:`MeshValidation._build_oriented` run on the distinct faces instead of every
        cell's loops. The faces are stored as given; when each is given as it appears in the
        first cell that lists it (sign +1 there), the mesh equals
        ``Mesh(points, cells=CellLoops(...))`` of the same cells given as oriented loops
        (faces numbered and stored alike). Returns None when a check fails; build the mesh
        from the loops then, for the message that names the defect."""
        out = cls.__new__(cls)
        out.source, out.point_data, out.kind = None, {}, "volume"
        out.cell_tags, out.facet_tags, out.tag_names = None, None, {}
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.isfinite(pts).all() or \
                (len(pts) and np.abs(pts).max() > MAX_COORDINATE):
            return None
        out.points = pts
        if not out._build_oriented(faces, cells, np.asarray(signs)):
            return None
        out.points.setflags(write=False)
        return out

    @classmethod
    def of_cells(cls, mesh: "Mesh", cells: np.ndarray) -> tuple["Mesh", np.ndarray]:
        """The cells ``cells`` (sorted indices; faces of a polygon mesh) of a mesh that is
        already valid, as a mesh of their own, without validating them again (a subset of
        valid cells is valid; orientations are kept): (sub-mesh, vertices), ``vertices[i]``
        the input vertex of the sub-mesh's vertex i."""
        out = cls.__new__(cls)
        out.source = mesh.source
        out.point_data = {}
        out.kind = mesh.kind
        out.tag_names = dict(mesh.tag_names)
        out.cell_tags = None if mesh.cell_tags is None else mesh.cell_tags[cells]
        out.facet_tags = None
        if mesh.kind == "volume":
            take = np.zeros(mesh.n_cells, dtype=bool)
            take[cells] = True
            sel = take[mesh.cells.row_of]
            face_ids = mesh.cells.values[sel]
            used_f = np.zeros(mesh.n_faces, dtype=bool)  # a mask, not np.unique: linear time
            used_f[face_ids] = True
            kept = np.flatnonzero(used_f)  # the faces of the cells
        else:
            kept = cells
        f = mesh.faces
        fsel = np.zeros(mesh.n_faces, dtype=bool)
        fsel[kept] = True
        fvals = f.values[fsel[f.row_of]]
        used_v = np.zeros(mesh.n_vertices, dtype=bool)
        used_v[fvals] = True
        used = np.flatnonzero(used_v)
        vmap = np.full(mesh.n_vertices, -1)
        vmap[used] = np.arange(len(used))
        out.points = mesh.points[used]
        out.faces = Ragged(vmap[fvals], np.r_[0, np.cumsum(f.lengths[kept])])
        if mesh.kind == "volume":
            fmap = np.full(mesh.n_faces, -1)
            fmap[kept] = np.arange(len(kept))
            out.cells = Ragged(fmap[face_ids], np.r_[0, np.cumsum(mesh.cells.lengths[cells])])
            out.cell_face_signs = mesh.cell_face_signs[sel]
            out.cell_face_signs.setflags(write=False)
            out._cell_volumes = mesh.cell_volumes[cells]
            if mesh.facet_tags is not None:
                out.facet_tags = mesh.facet_tags[kept]
        out.points.setflags(write=False)
        if mesh.facet_tags is not None and mesh.kind != "volume":  # the part's edges, found in the whole mesh
            e = out.edges
            out.facet_tags = mesh.facet_tags[mesh.edge_index(used[e[:, 0]], used[e[:, 1]])]
        return out, used

    # ------------------------------------------------------------------ basics
    def _error(self, msg: str) -> MeshError:
        msg = shorten_lists(msg)
        return MeshError(f"{self.source}: {msg}" if self.source else msg)

    def _warn(self, msg: str):
        warnings.warn(f"{self.source}: {msg}" if self.source else msg, stacklevel=3)

    @property
    def dim(self) -> int:
        """Ambient dimension of the points (2 or 3)."""
        return self.points.shape[1]

    @property
    def tdim(self) -> int:
        """Topological dimension: 2 for polygon meshes, 3 for volume meshes."""
        return 3 if self.kind == "volume" else 2

    @property
    def n_vertices(self) -> int:
        return len(self.points)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @property
    def n_cells(self) -> int:
        """Number of elements: cells of a volume mesh, faces of a polygon mesh."""
        return len(self.cells) if self.kind == "volume" else len(self.faces)

    @property
    def n_edges(self) -> int:
        return len(self.edges)

    def faces_array(self) -> np.ndarray:
        """(m, k) int64 corner indices of the faces when every face has k corners (a
        triangle mesh: (m, 3), as libigl, potpourri3d and pyvista's ``faces`` reshaped take
        it); the faces of a volume mesh are its (unique) faces. MeshError naming the face
        degrees otherwise: :attr:`faces` (a ragged array) holds any polygons."""
        f = self.faces
        if not len(f):
            return np.zeros((0, 3), dtype=np.int64)
        k = np.unique(f.lengths)
        if len(k) != 1:
            counts = ", ".join(f"{int((f.lengths == d).sum())} with {int(d)} corners" for d in k[:4])
            raise self._error(f"faces_array: the faces have {len(k)} different degrees ({counts}"
                              f"{', ...' if len(k) > 4 else ''}); use mesh.faces (ragged) or triangulate")
        return f.values.reshape(-1, int(k[0]))

    def __repr__(self) -> str:
        extra = f", {self.n_cells} cells" if self.kind == "volume" else ""
        return f"Mesh({self.kind}, {self.n_vertices} vertices, {self.n_faces} faces{extra})"

    # ------------------------------------------------------------------ validation


__all__ = ["Mesh", "CellLoops", "CELL_FACES", "unique_rows"]

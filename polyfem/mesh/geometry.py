"""The measures of a mesh, computed once and cached: face areas, normals and centroids,
cell volumes and centroids, edge lengths, and the summary of :meth:`info`. A mixin of
:class:`polyfem.mesh.Mesh`."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from polyfem.errors import MeshError
from polyfem.mesh.quality import quality_summary
from polyfem.mesh.cells import fan_cross, loop_means


class MeshGeometry:
    """The geometry part of :class:`polyfem.mesh.Mesh` (its attributes are set there)."""

    @cached_property
    def face_vertex_means(self) -> np.ndarray:
        """(nf, dim) mean of every face's vertices."""
        return loop_means(self.points, self.faces)

    @cached_property
    def face_vector_areas(self) -> np.ndarray:
        """(nf, 3) vector areas of 3D faces; (nf,) signed areas of planar faces (> 0 after validation)."""
        return 0.5 * fan_cross(self.points, self.faces, self.face_vertex_means)

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(nf,) area of every face's vector area (the projected area for non-planar faces)."""
        va = self.face_vector_areas
        return np.abs(va) if va.ndim == 1 else np.linalg.norm(va, axis=1)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(nf, 3) unit normals of 3D faces (from the vector area)."""
        if self.dim == 2:
            raise MeshError("face_normals needs 3D points; planar faces have normal +z")
        return self.face_vector_areas / self.face_areas[:, None]

    @cached_property
    def face_centroids(self) -> np.ndarray:
        """(nf, dim) area-weighted centroids of the fan triangulation about the vertex mean."""
        f = self.faces
        c = self.face_vertex_means[f.row_of]
        a = self.points[f.values]
        b = self.points[f.values[f.next_index]]
        if self.dim == 2:
            w = 0.5 * ((a - c)[:, 0] * (b - c)[:, 1] - (a - c)[:, 1] * (b - c)[:, 0])
        else:
            w = 0.5 * np.linalg.norm(np.cross(a - c, b - c), axis=1)
        tc = (a + b + c) / 3.0
        wsum = np.bincount(f.row_of, w, minlength=len(f))
        out = np.stack([np.bincount(f.row_of, w * tc[:, i], minlength=len(f)) for i in range(self.dim)], axis=1)
        ok = wsum > 0
        out[ok] /= wsum[ok, None]
        out[~ok] = self.face_vertex_means[~ok]
        return out

    @property
    def cell_volumes(self) -> np.ndarray:
        """(nc,) volume of every cell (fan tetrahedra about face and cell vertex means)."""
        self._need_volume("cell_volumes")
        return self._cell_volumes

    @cached_property
    def cell_centroids(self) -> np.ndarray:
        """(nc, dim) element centroids: face centroids of polygon meshes, volume centroids of cells."""
        if self.kind != "volume":
            return self.face_centroids
        loops, owner = self.cell_face_loops
        nc = self.n_cells
        lm = loop_means(self.points, loops)
        ref = np.stack([np.bincount(owner, lm[:, i], minlength=nc) for i in range(3)], axis=1)
        ref /= np.bincount(owner, minlength=nc)[:, None]
        cell = owner[loops.row_of]
        r = ref[cell]
        c = lm[loops.row_of]
        x0 = self.points[loops.values]
        x1 = self.points[loops.values[loops.next_index]]
        det = np.einsum("ij,ij->i", c - r, np.cross(x0 - r, x1 - r)) / 6.0
        tc = (r + c + x0 + x1) / 4.0
        out = np.stack([np.bincount(cell, det * tc[:, i], minlength=nc) for i in range(3)], axis=1)
        return out / np.bincount(cell, det, minlength=nc)[:, None]

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        e = self.edges
        return np.linalg.norm(self.points[e[:, 1]] - self.points[e[:, 0]], axis=1)

    @cached_property
    def mean_edge_length(self) -> float:
        """Mean length of the unique edges: the ``h`` of convergence tables."""
        return float(self.edge_lengths.mean())

    @cached_property
    def face_degrees(self) -> np.ndarray:
        return self.faces.lengths

    def bounding_box(self) -> tuple[np.ndarray, np.ndarray]:
        return self.points.min(axis=0), self.points.max(axis=0)

    def _need_volume(self, what):
        if self.kind != "volume":
            raise MeshError(f"{what} is defined for volume meshes; this mesh is {self.kind}")

    # ------------------------------------------------------------------ summary
    def info(self) -> dict:
        """Counts, degrees, boundary and quality figures (what ``polyfem info`` prints)."""
        return quality_summary(self)

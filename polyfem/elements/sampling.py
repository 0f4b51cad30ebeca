"""Simplices on which an element's function is P1 or P2, for evaluating it at arbitrary
points (probes, :func:`polyfem.assembly.point_interpolation`).

Every family returns a :class:`SampleSimplices` from ``Element.sample_simplices``:

- virtual refinement (Bunge et al. 2020, 2022) and the Lagrange elements are P1 / P2 on their
  refined simplices (the fan about the virtual vertex, the tets about the cell and face
  points, the P2 simplices of the quadratic families): the samples are exact;
- families whose basis is not piecewise polynomial (harmonic) or that define operators but
  no pointwise basis (aw11, degoes20, diamond) get the piecewise-linear reconstruction on
  the fans about the vertex means (the centre's value is the mean of the corner values),
  flagged ``exact=False``. It is exact for linear fields.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


@dataclass
class SampleSimplices:
    """``points`` (P, D) nodes; ``simplices`` (s, d+1) corner indices (degree 1) or (s, 6 |
    10) nodes in VTK's order of ``triangle6`` / ``tetra10`` (degree 2); ``interp`` (P,
    n_dofs) CSR: the nodes' values from the DoF values; ``exact``: the samples are the
    family's own function (else a linear reconstruction)."""

    points: np.ndarray
    simplices: np.ndarray
    degree: int
    interp: sp.csr_matrix
    exact: bool = True
    #: (s,) the mesh cell (face of a planar mesh) of every simplex
    cells: np.ndarray | None = None


def _vertex_rows(mesh, layout) -> sp.csr_matrix:
    nv = mesh.n_vertices
    return sp.csr_matrix((np.ones(nv), (np.arange(nv), layout.vertex_dofs)), shape=(nv, layout.n_dofs))


def _mean_rows(loops, nv) -> sp.csr_matrix:
    """(len(loops), nv) rows averaging each loop's vertices."""
    return sp.csr_matrix((1.0 / loops.lengths[loops.row_of], (loops.row_of, loops.values)), shape=(len(loops), nv))


def polygon_fans(mesh, layout, centres=None, centre_weights=None, exact=True) -> SampleSimplices:
    """Triangles (centre, v_i, v_i+1) of every polygon. ``centres`` (nf, D) and
    ``centre_weights`` (nf, nv) CSR give each polygon's centre and its value from the vertex
    values; default: the vertex mean (a linear reconstruction, ``exact`` False)."""
    f = mesh.faces
    nv = mesh.n_vertices
    if centres is None:
        centre_weights = _mean_rows(f, nv)
        centres = centre_weights @ mesh.points
        exact = False
    V = _vertex_rows(mesh, layout)
    tri = np.stack([nv + f.row_of, f.values, f.values[f.next_index]], axis=1)
    return SampleSimplices(np.concatenate([mesh.points, centres]), tri, 1,
                           sp.vstack([V, sp.csr_matrix(centre_weights) @ V]).tocsr(), exact, f.row_of)


def polyhedron_fans(mesh, layout, face_points=None, cell_points=None, weights=None, exact=True) -> SampleSimplices:
    """Tetrahedra (cell point, face point, a, b) over every edge (a, b) of every face loop
    of every cell. ``weights`` ((nf + nc), nv) CSR gives the face and cell points' values
    from the vertex values; default: vertex means (a linear reconstruction)."""
    loops, owner = mesh.cell_face_loops
    nv, nf = mesh.n_vertices, mesh.n_faces
    if face_points is None:
        cv = mesh.cell_vertices
        weights = sp.vstack([_mean_rows(mesh.faces, nv), _mean_rows(cv, nv)]).tocsr()
        pts = weights @ mesh.points
        face_points, cell_points = pts[:nf], pts[nf:]
        exact = False
    face_of_loop = mesh.cells.values  # the stored face of every cell's loop
    row = loops.row_of
    tet = np.stack([nv + nf + owner[row], nv + face_of_loop[row], loops.values, loops.values[loops.next_index]], axis=1)
    V = _vertex_rows(mesh, layout)
    return SampleSimplices(np.concatenate([mesh.points, face_points, cell_points]), tet, 1,
                           sp.vstack([V, sp.csr_matrix(weights) @ V]).tocsr(), exact, owner[row])

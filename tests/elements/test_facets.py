"""Boundary facet quadrature for Neumann data: the polyhedral vr and diamond split every
boundary face about its own virtual point, which is their exact trace."""

import numpy as np
import pytest

import polyfem
from polyfem import expressions as ex
from polyfem.elements.facets import linear_facet_batches
from polyfem.elements.polyhedron import boundary_loop_weights, volume_virtual_points
from polyfem.mesh.generate import hex_cube, voronoi_cube
from polyfem.problems import BoundaryPart, Poisson


@pytest.fixture(scope="module")
def voronoi():
    return voronoi_cube(150, seed=3, lloyd=2)


def test_boundary_loop_weights_give_the_face_points(voronoi):
    vp = volume_virtual_points(voronoi, "area")
    loops = voronoi.boundary_face_loops
    w = boundary_loop_weights(voronoi, vp)
    pts = np.stack([np.bincount(loops.row_of, w * voronoi.points[loops.values, i]) for i in range(3)], 1)
    assert np.allclose(pts, vp.face_points[voronoi.boundary_faces], atol=1e-13)
    assert np.allclose(np.bincount(loops.row_of, w), 1.0)


def test_facet_fan_about_given_points_keeps_area_and_first_moments(voronoi):
    vp = volume_virtual_points(voronoi, "area")
    for w in (None, boundary_loop_weights(voronoi, vp)):
        bs = linear_facet_batches(voronoi, polyfem.elements.base.DofLayout.vertices(voronoi), w)
        area = sum(b.weights.sum() for b in bs)
        assert area == pytest.approx(6.0, rel=1e-12)  # the unit cube's surface
        # the values are a partition of unity and reproduce the coordinates at the points
        for b in bs:
            assert np.allclose(b.values.sum(axis=2), 1.0)
            assert np.allclose(np.einsum("mrk,mkd->mrd", b.values, voronoi.points[b.dofs]), b.points)


@pytest.mark.parametrize("el", ["vr", "diamond"])
def test_neumann_patch_test_is_exact_on_voronoi_cells(voronoi, el):
    # a linear solution with Dirichlet data on x = 0 and Neumann data on the five other sides:
    # with the vertex-mean fan the load was off by 4e-3 (the trace is the fan about the
    # family's face points)
    s = Poisson(exact="1 + 0.5*x - 0.3*y + 0.7*z", dirichlet=[BoundaryPart(ex.parse("x < 1e-9", "w"))],
                neumann=[BoundaryPart(ex.parse("x > 1e-9", "w"))]).solve(voronoi, el)
    assert s.errors["max"] < 1e-10


def test_neumann_patch_test_on_hexes_with_p1_shaped_faces():
    # hexahedra: every face's virtual point is its centre, so both fans agree
    s = Poisson(exact="2 - x + 0.25*y + z", dirichlet=[BoundaryPart(ex.parse("z < 1e-9", "w"))],
                neumann=[BoundaryPart(ex.parse("z > 1e-9", "w"))]).solve(hex_cube(3, jitter=0.15, seed=1), "vr")
    assert s.errors["max"] < 1e-10

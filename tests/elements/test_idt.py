"""Cotan on the intrinsic Delaunay triangulation (idt.py): one flip by hand, the Delaunay
property after the flips, and robust_laplacian (the tufted Laplacian equals iDT cotan on a
closed manifold) as an oracle."""

import numpy as np
import pytest
import scipy.sparse as sp

import polyfem
from polyfem.elements.idt import IntrinsicTriangulation
from polyfem.elements.polygon import corner_fans
from polyfem.mesh.generate import generate, perturb


def test_one_flip_by_hand():
    """A planar quad split along its long diagonal: the flip gives the cotan Laplacian of
    the other split (planar: the intrinsic and the extrinsic triangulations coincide)."""
    X = np.array([[0, 0], [2, 0], [2.2, 1], [0.3, 0.4]])
    bad = polyfem.Mesh(X, [[0, 1, 2], [0, 2, 3]])
    good = polyfem.Mesh(X, [[0, 1, 3], [1, 2, 3]])
    assert abs(polyfem.stiffness(bad, "idt") - polyfem.stiffness(good, "p1")).max() < 1e-14
    assert abs(polyfem.mass(bad, "idt") - polyfem.mass(good, "p1")).max() < 1e-15
    it = IntrinsicTriangulation.of_mesh(bad)
    assert it.flip_to_delaunay() == 1


def test_every_interior_edge_is_delaunay_and_weights_are_nonnegative():
    m = perturb(generate("triangles", 3), 0.15, seed=1)
    it = IntrinsicTriangulation.of_mesh(m)
    assert it.flip_to_delaunay() > 0
    cot = it.cotangents()
    h = np.flatnonzero(it.twin >= 0)
    assert np.all(cot[h] + cot[it.twin[h]] >= -1e-12)
    assert np.allclose(it.areas().sum(), 1.0)  # the metric is unchanged
    K = polyfem.stiffness(m, "idt")
    off = K - sp.diags(K.diagonal())
    inner = np.flatnonzero(~m.is_boundary_vertex)
    interior_rows = off[inner]
    assert interior_rows.data.max() <= 1e-12 * abs(K).max()  # boundary edges may keep an obtuse angle
    assert abs((K @ m.points[:, 0])[inner]).max() < 1e-12  # linear precision


@pytest.mark.parametrize("name", ["spot_triangulated.obj", "spot_quadrangulated.obj"])
def test_equals_the_tufted_laplacian_on_closed_surfaces(models, name):
    robust_laplacian = pytest.importorskip("robust_laplacian")
    m = polyfem.read_mesh(models / name)
    K, M = polyfem.stiffness(m, "idt"), polyfem.mass(m, "idt", lumped=True)
    Kr, Mr = robust_laplacian.mesh_laplacian(np.ascontiguousarray(m.points), corner_fans(m), mollify_factor=0.0)
    assert abs(K - Kr).max() <= 1e-12 * abs(Kr).max() and abs(M - Mr).max() <= 1e-12 * Mr.max()

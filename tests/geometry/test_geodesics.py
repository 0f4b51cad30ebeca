"""Heat-method geodesics (polyfem.geometry.geodesics): one factorization for all queries."""

import numpy as np

import polyfem.geometry.geodesics as G
from polyfem import Mesh
from polyfem.geometry import heat_geodesics
from polyfem.mesh.generate import generate


def test_queries_share_one_factorization_and_pieces_without_a_source_are_unreachable(monkeypatch):
    """Every query pins the same DoF per connected piece: the Poisson matrix is factorized
    once (a new source costs two back-substitutions); on two disjoint spheres the second
    one, without a source, is at infinite distance."""
    s = generate("sphere_triangles", 3)
    tri = s.faces.values.reshape(-1, 3)
    two = Mesh(np.concatenate([s.points, s.points + [3.0, 0, 0]]), np.concatenate([tri, tri + s.n_vertices]))
    calls = []
    hg = G.HeatGeodesics(two, "p1")
    real = G.factorized
    monkeypatch.setattr(G, "factorized", lambda A: calls.append(A.shape) or real(A))
    d0, d1 = hg.distance([0]), hg.distance([5])
    assert len(calls) == 1
    n = s.n_vertices
    assert np.all(np.isinf(d0[n:])) and d0[0] == 0 and abs(d0[:n].max() - np.pi) < 0.1
    assert d1[5] == 0 and np.allclose(d1[:n], heat_geodesics(s, [5], "p1"), atol=1e-10)

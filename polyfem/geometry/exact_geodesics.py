"""Exact polyhedral geodesic distance on triangle meshes: the Mitchell–Mount–Papadimitriou
window propagation (Mitchell, Mount & Papadimitriou 1987, *The discrete geodesic problem*)
in Kirsanov's implementation, through the ``pygeodesic`` package (``pip install
polyfem[exact]``; the test extra has it). It is the reference of the accuracy tables of the
approximate distances (heat method, point clouds): the distance along the surface of the
piecewise-flat mesh itself, not of a smooth surface it approximates.
"""

from __future__ import annotations

from importlib import import_module

import numpy as np

from polyfem.errors import ElementError, MeshError


def exact_geodesics(mesh, sources) -> np.ndarray:
    """(n,) the exact distance along the mesh from the nearest of ``sources`` (vertex
    indices) to every vertex; ``inf`` on pieces the sources do not reach.

    Raises
    ------
    MeshError for a mesh that is not a triangle surface (``mesh.faces_array()`` names the
    face degrees); ImportError naming the extra when pygeodesic is absent.
    """
    if mesh.kind == "volume":
        raise MeshError("exact_geodesics: a triangle surface is needed, got a volume mesh")
    F = mesh.faces_array()
    if F.shape[1] != 3:
        raise MeshError(f"exact_geodesics: the faces have {F.shape[1]} corners; exact polyhedral distance is "
                        "computed on triangle meshes (triangulate the polygons first)")
    s = np.atleast_1d(np.asarray(sources, dtype=np.int64)).ravel()
    n = mesh.n_vertices
    if not len(s) or s.min() < 0 or s.max() >= n:
        raise ElementError(f"exact_geodesics: sources must be vertex indices in [0, {n - 1}]")
    try:
        pygeodesic = import_module("pygeodesic.geodesic")  # loaded when first used
    except ImportError:
        raise ImportError("exact_geodesics needs the pygeodesic package: pip install 'polyfem[exact]'") from None
    X = np.asarray(mesh.points, dtype=float)
    if X.shape[1] == 2:
        X = np.c_[X, np.zeros(n)]
    alg = pygeodesic.PyGeodesicAlgorithmExact(np.ascontiguousarray(X), np.ascontiguousarray(F, dtype=np.int32))
    d, _ = alg.geodesicDistances(np.unique(s).astype(np.int32), None)
    d = np.asarray(d, dtype=float)
    d[~np.isfinite(d) | (d > 1e300)] = np.inf  # the library's "infinity" on unreached pieces
    return d

"""Cells at the edge of validity: every family either gives finite, symmetric cell matrices
with the constants in the kernel of K, or raises an ElementError (naming the element and the
cell) — never a raw numpy exception (hypothesis fuzz over slivers and many-sided polygons)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import polyfem
from polyfem.errors import ElementError, MeshError

FAMILIES = ["vr", "diamond", "harmonic", "aw11", "degoes20", ("vr", 2)]


def _element(spec, mesh):
    if isinstance(spec, tuple):
        return polyfem.get_element(spec[0], mesh, order=spec[1])
    return polyfem.get_element(spec, mesh)


def _check(mesh, spec):
    try:
        el = _element(spec, mesh)
        K = polyfem.stiffness(mesh, el)
        M = polyfem.mass(mesh, el)
    except ElementError as exc:
        assert "element" in str(exc) or "face" in str(exc)
        return "refused"
    for A in (K, M):
        assert np.all(np.isfinite(A.data))
        assert abs(A - A.T).max() <= 1e-8 * abs(A).max()
    assert np.abs(K @ np.ones(K.shape[0])).max() <= 1e-6 * abs(K).max()
    return "ok"


@settings(max_examples=25, deadline=None)
@given(thin=st.integers(0, 9), skew=st.floats(-0.5, 0.5), spec=st.sampled_from(FAMILIES))
def test_slivers(thin, skew, spec):
    h = 10.0 ** -thin
    pts = np.array([[0, 0], [1, 0], [1 + skew * h, h], [skew * h, h]])
    _check(polyfem.Mesh(pts, [[0, 1, 2, 3]]), spec)


@settings(max_examples=15, deadline=None)
@given(k=st.integers(3, 120), star=st.floats(0.0, 0.6), seed=st.integers(0, 100),
       spec=st.sampled_from(FAMILIES))
def test_star_polygons_of_many_sides(k, star, seed, spec):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 2 * np.pi, k)) if k > 3 else np.array([0, 2, 4.0])
    if np.any(np.diff(np.r_[t, t[0] + 2 * np.pi]) < 1e-6):
        return
    r = 1.0 - star * rng.uniform(0, 1, k)
    pts = np.c_[r * np.cos(t), r * np.sin(t)]
    try:
        mesh = polyfem.Mesh(pts, [list(range(k))])
    except MeshError:
        return  # refused by validation, naming the face: also a clear answer
    _check(mesh, spec)


def test_the_named_cases():
    """A 1e-9-thin quad (harmonic's local system is singular there, vr order 2's eigensolve
    does not converge): one ElementError naming the element and the thinnest face."""
    m = polyfem.Mesh(np.array([[0, 0], [1, 0], [1, 1e-9], [0, 1e-9]]), [[0, 1, 2, 3]])
    for spec in ("harmonic", ("vr", 2)):
        with pytest.raises(ElementError, match=r"thinnest face is face 0 \(size / diameter\^2 = 1e-09\)"):
            polyfem.stiffness(m, _element(spec, m))
    assert _check(m, "vr") == "ok" and _check(m, "diamond") == "ok"


@pytest.mark.parametrize("k", [200, pytest.param(1000, marks=pytest.mark.slow)])
@pytest.mark.parametrize("spec", FAMILIES)
def test_regular_polygons_of_many_sides(k, spec):
    """Constants in the kernel of K to round-off, K symmetric and semi-definite, on one
    regular k-gon (harmonic: its sources stay within half an edge of the boundary, so the
    fit keeps its conditioning; see harmonic_basis.EDGE_OFFSET)."""
    t = np.linspace(0, 2 * np.pi, k + 1)[:-1]
    m = polyfem.Mesh(np.c_[np.cos(t), np.sin(t)], [list(range(k))])
    if spec == "harmonic" and k > 256:  # its per-point basis would take gigabytes
        with pytest.raises(ElementError, match=f"face 0 has {k} corners; the harmonic basis is built for polygons of "
                                               "at most 256"):
            polyfem.stiffness(m, spec)
        return
    K = polyfem.stiffness(m, _element(spec, m))
    n = K.shape[0]
    assert np.abs(K @ np.ones(n)).max() <= 1e-10 * abs(K).max()
    assert abs(K - K.T).max() <= 1e-12 * abs(K).max()
    ev = np.linalg.eigvalsh(K.toarray())
    assert ev[0] >= -1e-12 * ev[-1] and ev[1] > 1e-12 * ev[-1]  # kernel: the constants only


@pytest.mark.parametrize("spec", FAMILIES + ["p1"])
def test_a_pinched_vertex_is_a_legal_vertex(spec):
    """Two fans that touch at one vertex (a non-manifold vertex, as on the cow model): every
    family is assembled face by face, so the operators stay symmetric with the constants in
    their kernel; no family needs a manifold, and none refuses it."""
    t = np.linspace(0, 2 * np.pi, 5)[:-1] + [0, 0.1, -0.2, 0.05]
    ring = np.c_[np.cos(t), np.sin(t), np.zeros(4)]
    pts = np.vstack([[0, 0, 0], ring + [0, 0, 1.3], ring - [0, 0, 0.8], [[0, 0, 1], [0, 0, -1]]])
    # two pyramids' side fans (apex 0 shared), closed by a quad each: two closed sheets
    tris = [[0, 1 + i, 1 + (i + 1) % 4] for i in range(4)] + [[0, 5 + (i + 1) % 4, 5 + i] for i in range(4)]
    quads = [[4, 3, 2, 1], [5, 6, 7, 8]]
    if spec == "p1":
        quads = [[4, 3, 2], [4, 2, 1], [5, 6, 7], [5, 7, 8]]
    m = polyfem.Mesh(pts[:9], tris + quads)
    assert m.non_manifold_vertices.tolist() == [0]
    assert _check(m, spec) == "ok"


def test_a_diamond_folded_onto_its_edge_gets_no_gradient_with_a_warning():
    """A square pyramid of height 1 over a unit ring: the base centre projects, in the plane
    of a side face, exactly onto the side centroid's line parallel to the base edge. The
    diamond has no gradient in that frame (the reference code zeroes it): a warning, and the
    operator stays finite with the constants in its kernel."""
    t = np.linspace(0, 2 * np.pi, 5)[:-1]
    pts = np.vstack([[0, 0, 0], np.c_[np.cos(t), np.sin(t), -np.ones(4)]])
    m = polyfem.Mesh(pts, [[0, 1 + (i + 1) % 4, 1 + i] for i in range(4)] + [[1, 2, 3, 4]])
    with pytest.warns(UserWarning, match=r"diamond: \d diamond\(s\) fold onto their edge's direction"):
        K = polyfem.stiffness(m, "diamond")
    assert np.all(np.isfinite(K.data)) and np.abs(K @ np.ones(K.shape[0])).max() <= 1e-12 * abs(K).max()

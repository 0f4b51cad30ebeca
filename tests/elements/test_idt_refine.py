"""Intrinsic Delaunay refinement (idt_refine.py, ``idt`` with ``refine: true``): the angle
bound reached, every inserted vertex found on the surface (exact lengths on planar and on
developable meshes), boundary splits on the boundary edges, the operator's properties, a
Poisson rate, and the heat method on a jittered sphere better than without refinement."""

import warnings

import numpy as np
import pytest
import scipy.sparse as sp

import polyfem
from polyfem.elements.idt import IntrinsicTriangulation
from polyfem.elements.idt_refine import refine_intrinsic
from polyfem.geometry import HeatGeodesics, laplacian, parameterize
from polyfem.mesh.generate import generate, perturb


def _angles(length):
    l0, l1, l2 = length.reshape(-1, 3).T
    c = np.stack([(l0**2 + l2**2 - l1**2) / (2 * l0 * l2), (l0**2 + l1**2 - l2**2) / (2 * l0 * l1),
                  (l1**2 + l2**2 - l0**2) / (2 * l1 * l2)], 1)
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def _refine(m, angle=25.0):
    it = IntrinsicTriangulation.of_mesh(m)
    return it, refine_intrinsic(it.tris, it.length, it.twin, m.n_vertices, angle, 10 * m.n_vertices + 100)


def _sliver_strip():
    """A 4 × 0.3 rectangle as four triangles about its centre: angles of 4.3°."""
    X = np.array([[0, 0], [4, 0], [4, 0.3], [0, 0.3], [2, 0.15]])
    return polyfem.Mesh(X, [[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])


@pytest.mark.parametrize("angle", [20.0, 25.0, 30.0])
def test_planar_refinement_reaches_the_angle_and_places_every_vertex(angle):
    m = perturb(generate("triangles", 3), 0.3, seed=2)
    it, r = _refine(m, angle)
    assert _angles(it.length).min() < 5 and _angles(r.length).min() >= angle - 1e-9
    assert r.skipped == 0 and not r.limited and len(r.host) > 0
    # planar: the intrinsic edges are straight, so their lengths are the distances of the
    # traced positions (a wrong trace would not match)
    X = np.vstack([m.points, np.einsum("ij,ijk->ik", r.bary, m.points[it.tris[r.host]])])
    a, b = r.tris.ravel(), r.tris[:, [1, 2, 0]].ravel()
    assert np.allclose(np.linalg.norm(X[b] - X[a], axis=1), r.length, rtol=1e-12, atol=0)
    tw = r.twin
    assert (tw[tw[tw >= 0]] == np.flatnonzero(tw >= 0)).all()
    assert np.isclose(IntrinsicTriangulation(r.tris, r.length, r.twin).areas().sum(), 1.0)


def test_positions_are_traced_across_folds_of_a_developable_surface():
    """A half prism (a folded strip, flat when unrolled): the intrinsic lengths equal the
    distances in the unrolled plane of the traced points."""
    k, nz = 7, 6
    ang = np.linspace(0, np.pi, k + 1)
    ring = np.c_[np.cos(ang), np.sin(ang)]
    s = np.r_[0, np.cumsum(np.linalg.norm(np.diff(ring, axis=0), axis=1))]
    zs = 2 * np.linspace(0, 1, nz + 1) ** 2  # rows of growing height: thin triangles below
    P = np.array([[ring[i, 0], ring[i, 1], z] for z in zs for i in range(k + 1)])
    U = np.array([[s[i], z] for z in zs for i in range(k + 1)])
    tris = []
    for j in range(nz):
        for i in range(k):
            v = j * (k + 1) + i
            tris += [[v, v + 1, v + k + 2], [v, v + k + 2, v + k + 1]]
    m = polyfem.Mesh(P, tris)
    it, r = _refine(m, 28.0)
    assert len(r.host) > 20 and _angles(r.length).min() >= 28 - 1e-9
    Ua = np.vstack([U, np.einsum("ij,ijk->ik", r.bary, U[it.tris[r.host]])])
    a, b = r.tris.ravel(), r.tris[:, [1, 2, 0]].ravel()
    assert np.allclose(np.linalg.norm(Ua[b] - Ua[a], axis=1), r.length, rtol=1e-11, atol=0)


def test_boundary_edges_are_split_and_their_dofs_are_boundary_dofs():
    m = _sliver_strip()
    el = polyfem.get_element("idt", m, refine=True)
    r = el.refinement(m)
    assert r.on_boundary.any() and _angles(r.length).min() >= 25
    lay = el.layout(m)
    b = m.n_vertices + np.flatnonzero(r.on_boundary)
    assert (lay.entity_dim[b] == 1).all()
    X = lay.positions[b]
    # on the rectangle's sides, on the edge the layout names
    assert np.all(np.isclose(X[:, 0], 0) | np.isclose(X[:, 0], 4) | np.isclose(X[:, 1], 0) | np.isclose(X[:, 1], 0.3))
    ends = m.edges[lay.entity[b]]
    A, B = m.points[ends[:, 0]], m.points[ends[:, 1]]
    cross = (B - A)[:, 0] * (X - A)[:, 1] - (B - A)[:, 1] * (X - A)[:, 0]
    assert np.abs(cross).max() < 1e-12
    assert set(b) <= set(lay.boundary_dofs(m)) and not set(m.n_vertices + np.flatnonzero(~r.on_boundary)) & set(
        lay.boundary_dofs(m))
    W = lay.vertex_interpolation(m)  # reproduces the positions from the vertices
    assert np.allclose(W @ m.points, lay.positions, atol=1e-14)


def test_refined_operator_properties_on_a_non_planar_mesh():
    """Symmetric, semi-definite, constants in the kernel, non-negative weights at interior
    DoFs (Delaunay), linear precision on a planar patch; the mass is the surface's area."""
    sphere = generate("sphere_triangles", 2)
    rng = np.random.default_rng(3)
    X = sphere.points + 0.4 * sphere.mean_edge_length * rng.uniform(-1, 1, sphere.points.shape)
    m = polyfem.Mesh(X / np.linalg.norm(X, axis=1, keepdims=True), sphere.faces.values.reshape(-1, 3))
    el = polyfem.get_element("idt", m, refine=True)
    K, M = polyfem.stiffness(m, el), polyfem.mass(m, el, lumped=True)
    n = el.layout(m).n_dofs
    assert n > m.n_vertices and K.shape == (n, n)
    assert abs(K - K.T).max() < 1e-13 * abs(K).max()
    assert abs(K @ np.ones(n)).max() < 1e-12 * abs(K).max()
    assert sp.linalg.eigsh(K, k=1, sigma=-1e-3, which="LM", return_eigenvectors=False)[0] > -1e-10
    assert ((K - sp.diags(K.diagonal())).data <= 1e-12 * abs(K).max()).all()
    assert np.isclose(M.diagonal().sum(), m.face_areas.sum())
    plane = perturb(generate("triangles", 3), 0.3, seed=1)
    el = polyfem.get_element("idt", plane, refine=True)
    lay = el.layout(plane)
    inner = np.setdiff1d(np.arange(lay.n_dofs), lay.boundary_dofs(plane))
    K = polyfem.stiffness(plane, el)
    for d in range(2):
        assert abs((K @ lay.positions[:, d])[inner]).max() < 1e-11


def test_poisson_converges_with_the_refined_operator_and_neumann_data():
    rates = []
    for refine in (False, True):
        r = polyfem.run({"problem": "poisson", "mesh": {"generate": "triangles", "levels": 4, "perturb": 0.3},
                         "element": {"name": "idt", "refine": refine}, "exact": "sin(x)*exp(y)",
                         "boundary": {"dirichlet": [{"where": "x < 1e-9"}]}}, write=False)
        rates.append(r.rates("rmse")[-1])
        assert r.levels[-1].errors["rmse"] < 1e-3
    assert rates[1] > 1.8
    from polyfem.problems.base import BoundaryPart
    from polyfem.problems.poisson import Poisson
    import sympy

    strip = _sliver_strip()
    p = Poisson(exact="x + 2*y", dirichlet=[BoundaryPart(sympy.sympify("x < 1e-9"), None, "dirichlet[0]")])
    s = p.solve(strip, polyfem.get_element("idt", strip, refine=True))
    assert s.n_dofs > strip.n_vertices and s.errors["max"] < 1e-12  # a linear solution, with Neumann pieces


def test_heat_geodesics_on_a_jittered_sphere_improve_with_refinement():
    base = generate("sphere_triangles", 4)
    rng = np.random.default_rng(0)
    X = base.points + 0.45 * base.mean_edge_length * rng.uniform(-1, 1, base.points.shape)
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    m = polyfem.Mesh(X, base.faces.values.reshape(-1, 3))
    exact = np.arccos(np.clip(X @ X[0], -1, 1))
    err = {}
    for name, params in (("cotan", {}), ("idt", {}), ("refined", {"refine": True})):
        hg = HeatGeodesics(m, "idt" if name != "cotan" else "cotan", **params)
        d = hg.distance([0])
        assert d.shape == (m.n_vertices,)
        err[name] = np.mean(np.abs(d - exact))
    assert err["refined"] < 0.75 * err["idt"] < 0.8 * err["cotan"]
    assert hg.distance([0], all_dofs=True).shape == (hg.n,) and hg.n > m.n_vertices


def test_refinement_input_errors():
    m = _sliver_strip()
    with pytest.raises(polyfem.ElementError, match="min_angle must be a finite number >= 1 and <= 30"):
        polyfem.get_element("idt", m, refine=True, min_angle=35)
    with pytest.raises(polyfem.ElementError, match="laplacian: element 'idt' has .* DoFs besides the mesh vertices"):
        laplacian(m, "idt", refine=True)
    with pytest.raises(polyfem.ElementError, match="parameterize"):
        parameterize(m, polyfem.get_element("idt", m, refine=True))
    with pytest.warns(UserWarning, match="refinement stopped at max_insertions = 3"):
        el = polyfem.get_element("idt", m, refine=True, max_insertions=3)
        assert el.layout(m).n_dofs == m.n_vertices + 3
    # a pinched vertex: two cones touching at their apex
    X = np.array([[0, 0, 0], [1, 0, 1], [0, 1, 1], [-1, -1, 1], [1, 0, -1], [0, 1, -1], [-1, -1, -1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pinched = polyfem.Mesh(X, [[0, 1, 2], [0, 2, 3], [0, 3, 1], [0, 5, 4], [0, 6, 5], [0, 4, 6]])
    with pytest.raises(polyfem.ElementError, match="refine needs a manifold mesh; vertex 0 is pinched"):
        polyfem.stiffness(pinched, "idt", refine=True)


def test_validate_refuses_a_bad_refinement_parameter():
    from polyfem.cases.runner import check_case

    case = {"problem": "poisson", "mesh": {"generate": "triangles"}, "exact": "x",
            "element": {"name": "idt", "refine": True, "min_angle": 40}}
    for call in (check_case, lambda c: polyfem.run(c, write=False)):
        with pytest.raises(polyfem.PolyfemError, match="min_angle"):
            call(case)


def test_one_split_by_hand():
    """A 4 × 1 rectangle split along its diagonal: both triangles' circumcentre is the
    diagonal's midpoint (2, 0.5), which lies in the diametral circle of a long side, so the
    one step splits that side at its midpoint; the refined operator is then the cotan
    Laplacian of the Delaunay triangulation of the five points. (A triangle whose small
    angle sits at a corner of angle sum below 60° is left alone: no insertion mends it.)"""
    from scipy.spatial import Delaunay

    X = np.array([[0.0, 0], [4, 0], [4, 1], [0, 1]])
    m = polyfem.Mesh(X, [[0, 1, 2], [0, 2, 3]])
    el = polyfem.get_element("idt", m, refine=True)
    lay = el.layout(m)
    assert _angles(el.refinement(m).length).min() > 26  # one split is enough: atan(1/2) = 26.6°
    new = lay.positions[4]
    assert lay.n_dofs == 5 and lay.entity_dim[4] == 1
    assert np.allclose(new, [2, 0]) or np.allclose(new, [2, 1])
    assert sorted(m.edges[lay.entity[4]].tolist()) == ([0, 1] if new[1] == 0 else [2, 3])
    P = lay.positions
    dt = polyfem.Mesh(P, Delaunay(P).simplices)
    assert abs(polyfem.stiffness(m, el) - polyfem.stiffness(dt, "p1")).max() < 1e-14
    for lumped in (False, True):
        assert abs(polyfem.mass(m, el, lumped=lumped) - polyfem.mass(dt, "p1", lumped=lumped)).max() < 1e-15
    tri = polyfem.Mesh(np.array([[-1.0, 0], [1, 0], [0, 0.3]]), [[0, 1, 2]])
    assert polyfem.get_element("idt", tri, refine=True).layout(tri).n_dofs == 3  # 17° corners: left alone

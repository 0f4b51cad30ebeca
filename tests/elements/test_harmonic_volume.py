"""Harmonic basis functions on polyhedra. On boxes the harmonic basis is exactly the
trilinear one (trilinear functions are harmonic, bilinear face data are harmonic on the
faces), so scikit-fem's Q1 hexahedron is an oracle; on general polyhedra the course's
properties hold and Poisson converges."""

import numpy as np
import pytest
import skfem
from scipy.spatial import cKDTree
from skfem.helpers import dot, grad

import polyfem
from polyfem.mesh.mesh import CellLoops
from polyfem.elements.quadrature import TET_GAUSS14_BARY as TET_BARY
from polyfem.elements.quadrature import TET_GAUSS14_W as TET_W
from polyfem.mesh.generate import generate, hex_cube, perturb, pyramid_cube, truncated_cube, voronoi_cube
from polyfem.problems import Poisson


def _q1(n, scale=(1.0, 1.0, 1.0)):
    sm = skfem.MeshHex1.init_tensor(*(np.linspace(0, s, n + 1) for s in scale))
    basis = skfem.Basis(sm, skfem.ElementHex1(), intorder=6)
    K = skfem.asm(skfem.BilinearForm(lambda u, v, w: dot(grad(u), grad(v))), basis)
    M = skfem.asm(skfem.BilinearForm(lambda u, v, w: u * v), basis)
    return sm, K.toarray(), M.toarray()


def test_tet_rule_is_degree_5():
    assert TET_W.sum() == pytest.approx(1.0, abs=1e-14) and np.all(TET_W > 0)
    # ∫ λ1^a λ2^b λ3^c λ4^d over the unit-volume simplex = 6 a! b! c! d! / (a+b+c+d+3)!
    from math import factorial

    for e in [(5, 0, 0, 0), (2, 3, 0, 0), (1, 1, 1, 2), (0, 2, 2, 1), (3, 1, 0, 1)]:
        exact = 6 * np.prod([factorial(x) for x in e]) / factorial(sum(e) + 3)
        assert (TET_W * np.prod(TET_BARY ** np.array(e), axis=1)).sum() == pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("scale", [(1.0, 1.0, 1.0), (2.0, 1.0, 0.5)])
def test_equals_trilinear_on_boxes(scale):
    h = hex_cube(2)
    loops, owner = h.cell_face_loops
    m = polyfem.Mesh(h.points * np.array(scale), cells=CellLoops(loops, owner))
    sm, Kq, Mq = _q1(2, scale)
    _, perm = cKDTree(sm.p.T).query(m.points)
    Kq, Mq = Kq[np.ix_(perm, perm)], Mq[np.ix_(perm, perm)]
    K = polyfem.stiffness(m, "harmonic").toarray()
    M = polyfem.mass(m, "harmonic").toarray()
    assert abs(K - Kq).max() < 5e-3 * abs(Kq).max()
    assert abs(M - Mq).max() < 2e-3 * abs(Mq).max()


def _meshes():
    return {
        "hexes": hex_cube(2, jitter=0.2, seed=1),
        "pyramids": pyramid_cube(2),
        "truncated": truncated_cube(2),
        "voronoi": voronoi_cube(12, seed=3),
        "perturbed voronoi": perturb(voronoi_cube(12, seed=3), 0.1, seed=4),
    }


@pytest.mark.parametrize("name", list(_meshes()))
def test_properties(name):
    m = _meshes()[name]
    el = polyfem.get_element("harmonic", m)
    K = polyfem.stiffness(m, el).toarray()
    M = polyfem.mass(m, el).toarray()
    assert abs(K - K.T).max() < 1e-12 * abs(K).max(), name
    ev = np.linalg.eigvalsh(K)
    assert ev[0] > -1e-10 * ev[-1] and np.sum(ev < 1e-9 * ev[-1]) == 1, name  # kernel: the constants
    assert np.linalg.eigvalsh(M)[0] > 0, name
    assert M.sum() == pytest.approx(m.cell_volumes.sum(), rel=1e-3), name
    u = m.points @ np.array([0.3, -0.7, 0.4]) + 0.2
    inner = ~m.is_boundary_vertex
    # linear precision up to the fit residual: neighbouring cells match the shared face
    # basis only in the least-squares sense (the method is slightly nonconforming)
    assert abs((K @ u)[inner]).max() < 5e-3 * abs(K).max(), name
    # the basis reproduces constants and linear functions at the quadrature points
    for b in el.value_batches(m):
        # (to the round-off of the normal equations of the fit)
        on = b.weights != 0
        assert np.allclose(b.values.sum(axis=2)[on], 1.0, atol=1e-6), name
        lin = np.einsum("mqk,mkd->mqd", b.values, m.points[b.dofs])
        assert np.allclose(lin[on], b.points[on], atol=1e-6), name
        g = np.einsum("mqdk,mk->mqd", b.grad, u[b.dofs])
        # the gradients of the fit carry its residual: up to about 1.3e-5 on these Voronoi cells
        assert np.allclose(g[on], [0.3, -0.7, 0.4], atol=5e-5), name


def test_poisson_equals_q1_on_hexes():
    """Same linear system as Q1 up to the basis approximation (consistent mass x nodal f)."""
    import scipy.sparse.linalg as spla

    exact = "sin(2*x)*exp(y)*cos(z)"
    m = hex_cube(4)
    ours = Poisson(exact=exact, rhs_mode="mass").solve(m, "harmonic")
    sm, Kq, Mq = _q1(4)
    _, perm = cKDTree(sm.p.T).query(m.points)
    Kq, Mq = Kq[np.ix_(perm, perm)], Mq[np.ix_(perm, perm)]
    x, y, z = m.points.T
    ue = np.sin(2 * x) * np.exp(y) * np.cos(z)
    f = 4 * ue  # −Δ of the exact solution
    bd = m.boundary_vertices
    inn = np.setdiff1d(np.arange(m.n_vertices), bd)
    uq = ue.copy()
    uq[inn] = spla.spsolve(Kq[np.ix_(inn, inn)], (Mq @ f)[inn] - Kq[np.ix_(inn, bd)] @ ue[bd])
    eq = np.sqrt(np.mean((uq - ue) ** 2))
    assert ours.errors["rmse"] == pytest.approx(eq, rel=0.01)


def test_poisson_converges_on_hexes():
    p = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z", rhs_mode="consistent")
    ms = [generate("hexes", lv) for lv in (1, 2)]
    e = [p.solve(m, "harmonic").errors for m in ms]
    rate = np.log2(e[0]["rmse"] / e[1]["rmse"])
    h1 = np.log2(e[0]["h1"] / e[1]["h1"])
    assert rate > 1.8 and h1 == pytest.approx(1.0, abs=0.1), (rate, h1)


@pytest.mark.slow
@pytest.mark.parametrize("family,opts", [("truncated", {})])
def test_poisson_rates_on_polyhedra(family, opts):
    """Pre-asymptotic on the coarse levels (as vr is); levels 2-3 show rate > 1.5."""
    p = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z", rhs_mode="consistent")
    ms = [generate(family, lv, seed=2, **opts) for lv in (2, 3)]
    e = [p.solve(m, "harmonic").errors for m in ms]
    h = [m.mean_edge_length for m in ms]
    rate = np.log(e[0]["rmse"] / e[1]["rmse"]) / np.log(h[0] / h[1])
    h1 = np.log(e[0]["h1"] / e[1]["h1"]) / np.log(h[0] / h[1])
    assert rate > 1.5 and h1 > 0.9, (family, rate, h1)


def test_poisson_error_decreases_on_voronoi_cells():
    p = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z", rhs_mode="consistent")
    e = [p.solve(voronoi_cube(c, seed=2), "harmonic").errors for c in (30, 240)]
    assert e[1]["rmse"] < 0.5 * e[0]["rmse"] and e[1]["h1"] < 0.7 * e[0]["h1"]


def test_course_harmonic_rows_use_an_exact_basis(polylaplace):
    """franke3d_harm.csv: on cube_hexahedron_2 the reference's harmonic error (4.03e-2) is
    twice that of the exact trilinear basis; polyfem's harmonic matches the exact one."""
    from polyfem.benchmarks.course import FRANKE_3D

    m = polyfem.read_mesh(polylaplace / "volume_meshes" / "cubes" / "cube_hexahedron_2.ovm")
    ours = Poisson(exact=FRANKE_3D, rhs_mode="mass").solve(m, "harmonic").errors["rmse"]
    assert ours == pytest.approx(1.9799e-2, rel=2e-3)  # scikit-fem Q1, consistent mass x nodal f


def _patch(m, **params):
    import scipy.sparse.linalg as spla

    el = polyfem.get_element("harmonic", m, **params)
    K = polyfem.stiffness(m, el).tocsr()
    lay = el.layout(m)
    b = lay.boundary_dofs(m)
    inner = np.setdiff1d(np.arange(lay.n_dofs), b)
    u = lay.positions @ np.array([0.3, -0.8, 0.5]) + 0.1
    ui = spla.spsolve(K[inner][:, inner].tocsc(), -K[inner][:, b] @ u[b])
    return abs(ui - u[inner]).max() / abs(u).max()


@pytest.mark.parametrize("mesh", ["hex_0.1", "hex_0.25", "voronoi", "truncated"])
def test_linear_patch_test_holds_to_round_off(mesh):
    """Jittered hexahedra (non-planar faces), Voronoi polyhedra and truncated cubes: the
    exact linear reproduction and the gradient correction (with the face-moment fix on
    non-planar faces) give the patch test to round-off; the plain fit misses it by 1e-4."""
    m = {"hex_0.1": lambda: perturb(hex_cube(3), 0.1, seed=1), "hex_0.25": lambda: perturb(hex_cube(3), 0.25, seed=1),
         "voronoi": lambda: voronoi_cube(30, seed=2), "truncated": lambda: truncated_cube(2)}[mesh]()
    assert _patch(m) < 1e-10
    if mesh == "hex_0.25":
        assert _patch(m, consistent=False) > 1e-5

"""Quadratic virtual refinement of polyhedra (vr, order 2 on volume meshes): P2 on
tetrahedra, properties and quadratic precision on cells with planar faces, conformity,
Neumann traces and third-order convergence."""

import numpy as np
import pytest

import polyfem
from polyfem.benchmarks.course import FRANKE_3D
from polyfem.expressions import parse
from polyfem.mesh.generate import generate, tet_cube
from polyfem.problems import BoundaryPart, Poisson

VR2 = polyfem.get_element("vr", order=2)
QUADRATIC = "x^2 - 2*x*y + 0.5*y^2 + x - 3 + z^2 - y*z"
PLANAR = {  # families whose cells have planar faces
    "hexes": {"n": 2}, "pyramids": {"n": 2}, "prisms": {"n": 2}, "truncated": {"n": 1}, "voronoi_cube": {"cells": 27},
    "mixed": {}, "truncated_octahedra": {"n": 1},
}


def test_equals_p2_on_tetrahedra():
    m = tet_cube(2, jitter=0.1, seed=1)
    for op in (polyfem.stiffness, polyfem.mass):
        A, B = op(m, VR2), op(m, "p2")
        assert abs(A - B).max() <= 1e-12 * abs(B).max()


@pytest.mark.parametrize("family", list(PLANAR))
def test_properties(family):
    m = generate(family, 0, seed=1, **PLANAR[family])
    K, M = polyfem.stiffness(m, VR2), polyfem.mass(m, VR2)
    n = m.n_vertices + m.n_edges
    assert K.shape == (n, n) and abs(K - K.T).max() <= 1e-12 * abs(K).max()
    ev = np.linalg.eigvalsh(K.toarray())
    assert ev[0] > -1e-10 * ev[-1] and (ev < 1e-9 * ev[-1]).sum() == 1  # the constants
    assert np.linalg.eigvalsh(M.toarray())[0] > 0
    assert M.sum() == pytest.approx(1.0, rel=1e-10)  # partition of unity over the unit cube
    d = polyfem.mass(m, VR2, lumped=True).diagonal()
    assert d.min() > 0 and d.sum() == pytest.approx(1.0, rel=1e-10)


@pytest.mark.parametrize("family", list(PLANAR))
def test_quadratic_precision_with_planar_faces(family):
    # Dirichlet data on one side, the exact flux through the others (the faces' 2D bases are
    # the trace, so the Neumann load is consistent), the consistent right-hand side
    m = generate(family, 0, seed=1, **PLANAR[family])
    left = BoundaryPart(parse("x < 1e-9", "where"), None, "left")
    sol = Poisson(exact=QUADRATIC, rhs_mode="consistent", dirichlet=[left]).solve(m, VR2)
    assert sol.errors["max"] < 1e-10 and sol.errors["h1"] < 1e-9


def test_conforming_across_faces():
    # a function of the coarse DoFs has one trace on a shared face: its jump energy is zero
    # exactly when the two cells' face rows agree, which the linear patch test detects
    m = generate("voronoi_cube", 0, cells=27, seed=3)
    u = polyfem.dof_positions(m, VR2) @ np.array([0.3, -0.7, 0.4])
    K = polyfem.stiffness(m, VR2)
    inner = np.setdiff1d(np.arange(K.shape[0]), polyfem.get_element("vr", m, order=2).layout(m).boundary_dofs(m))
    assert abs((K @ u)[inner]).max() < 1e-11 * abs(K).max()


@pytest.mark.slow
@pytest.mark.parametrize("family, opts, levels", [("hexes", {"n": 2}, 4), ("voronoi_cube", {"cells": 64}, 2)])
def test_third_order_convergence(family, opts, levels):
    meshes = [generate(family, lv, seed=1, **opts) for lv in range(levels)]
    e = [Poisson(exact=FRANKE_3D).solve(m, VR2).errors["rmse"] for m in meshes]
    h = [m.mean_edge_length for m in meshes]
    assert np.log(e[-2] / e[-1]) / np.log(h[-2] / h[-1]) > 2.7


@pytest.mark.slow
@pytest.mark.parametrize("family", ["hexahedron", "voronoi", "pyramids", "truncated", "tetrahedron"])
def test_third_order_on_the_course_cubes(polylaplace, family):
    # the course's .ovm cube families, levels 3 -> 4 (measured: 3.35, 4.61, 4.02, 4.52, 3.10)
    meshes = [polyfem.read_mesh(polylaplace / "volume_meshes" / "cubes" / f"cube_{family}_{lv}.ovm") for lv in (3, 4)]
    e = [Poisson(exact=FRANKE_3D).solve(m, VR2).errors["rmse"] for m in meshes]
    assert np.log(e[0] / e[1]) / np.log(meshes[0].mean_edge_length / meshes[1].mean_edge_length) > 2.7


@pytest.mark.slow
def test_ball_eigenvalues_far_below_the_linear_methods(polylaplace):
    # 34 Dirichlet eigenvalues of the course's hexahedral ball: diamond 0.386, vr 3.77
    from polyfem.problems.eigen import Eigen

    mesh = polyfem.read_mesh(polylaplace / "volume_meshes" / "unit_balls" / "Hexahedral_sphere.ovm")
    e = Eigen(n_eigen=34, analytic="ball", dirichlet=True).solve(mesh, VR2).errors["eig_rmse"]
    assert e == pytest.approx(0.061409, rel=0.01)


def test_field_gradients_and_mass_norms_equal_the_assembled_forms():
    # the H1 error evaluates fine-node values instead of per-DoF gradient batches, the L2
    # error sums cell blocks instead of assembling M: both must equal the assembled forms
    m = generate("voronoi_cube", 0, cells=20, seed=2)
    el = polyfem.get_element("vr", m, order=2)
    U = np.random.default_rng(0).normal(size=(el.layout(m).n_dofs, 2))
    K = polyfem.stiffness(m, el)
    energy = sum(np.einsum("mq,mqdc,mqdc->c", w, g, g) for w, _, g in el.field_gradients(m, U))
    assert np.allclose(energy, [U[:, i] @ K @ U[:, i] for i in range(2)], rtol=1e-11)
    generic = [np.einsum("mqdk,mkc->mqdc", b.grad, U[b.dofs]) for b in el.gradient_batches(m)]
    assert all(np.allclose(g, h, rtol=0, atol=1e-11 * abs(h).max())
               for (_, _, g), h in zip(el.field_gradients(m, U), generic))
    M = polyfem.mass(m, el)
    assert np.allclose(polyfem.assembly.mass_norms(m, el, U), [U[:, i] @ M @ U[:, i] for i in range(2)], rtol=1e-12)

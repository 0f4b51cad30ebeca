"""Virtual refinement on polyhedra: equals p1 on tetrahedra; symmetry, PSD, null property
and linear precision on hexahedra, pyramids/prisms and general polyhedra."""

import numpy as np
import pytest

import polyfem
import polyfem.elements.polyhedron as ph
import polyfem.elements.vr_polyhedron as vrp
from polyfem import Mesh
from polyfem.elements import get_element
from polyfem.elements.forms import elasticity_form, mass_form, stiffness_form
from polyfem.mesh.cache import clear_cache
from polyfem.mesh.generate import hex_cube, perturb, tet_cube, voronoi_cube
from polyfem.sparse import scatter


def test_equals_p1_on_tets():
    m = tet_cube(3, jitter=0.25, seed=4)
    K1, K = polyfem.stiffness(m, "p1"), polyfem.stiffness(m, "vr")
    assert abs(K - K1).max() < 1e-13 * abs(K1).max()
    assert abs(polyfem.mass(m, "vr") - polyfem.mass(m, "p1")).max() < 1e-15


def _mixed_mesh():
    """A 2x1x1 block: one hexahedron and its neighbour split into two prisms."""
    pts = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1, 2)], dtype=float)
    pts += np.random.default_rng(3).uniform(-0.05, 0.05, pts.shape) * np.array([0, 0, 1])
    v = lambda x, y, z: x + 3 * y + 6 * z  # noqa: E731
    hexa = [v(0, 0, 0), v(1, 0, 0), v(1, 1, 0), v(0, 1, 0), v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1)]
    w1 = [v(1, 0, 0), v(2, 1, 0), v(2, 0, 0), v(1, 0, 1), v(2, 1, 1), v(2, 0, 1)]
    w2 = [v(1, 0, 0), v(1, 1, 0), v(2, 1, 0), v(1, 0, 1), v(1, 1, 1), v(2, 1, 1)]
    return Mesh(pts, cells=[("hexahedron", np.array([hexa])), ("wedge", np.array([w1, w2]))])


@pytest.mark.parametrize("make", [lambda: hex_cube(3, jitter=0.2, seed=2), _mixed_mesh], ids=["hexes", "hex+prisms"])
def test_properties(make):
    m = make()
    K = polyfem.stiffness(m, "vr").toarray()
    n = m.n_vertices
    assert abs(K - K.T).max() < 1e-13 * abs(K).max()
    ev = np.linalg.eigvalsh(K)
    assert ev[0] > -1e-10 * ev[-1] and np.sum(ev < 1e-10 * ev[-1]) == 1
    assert abs(K @ np.ones(n)).max() < 1e-12 * abs(K).max()
    u = m.points @ np.array([0.3, -0.2, 0.5])
    inner = ~m.is_boundary_vertex
    assert np.all(abs((K @ u)[inner]) < 1e-10 * abs(K).max())
    # the refined tetrahedra span the cells through the face points: equal volume up to the
    # non-planarity of the faces
    assert polyfem.mass(m, "vr", lumped=True).sum() == pytest.approx(m.cell_volumes.sum(), rel=1e-4)


def test_benchmark_polyhedra(polylaplace):
    for name in ("cube_voronoi_1.ovm", "cube_truncated_1.ovm", "cube_pyramids_1.ovm"):
        m = polyfem.read_mesh(polylaplace / "volume_meshes" / "cubes" / name)
        K = polyfem.stiffness(m, "vr")
        u = m.points @ np.array([1.0, 2.0, -1.0])
        assert np.all(abs((K @ u)[~m.is_boundary_vertex]) < 1e-9 * abs(K).max()), name
        assert abs(K @ np.ones(m.n_vertices)).max() < 1e-10 * abs(K).max(), name


def test_poisson_converges_on_hexes():
    from polyfem.problems import Poisson

    p = Poisson(exact="sin(2*x)*exp(y)*cos(z)")
    e = [p.solve(hex_cube(n), "vr").errors["rmse"] for n in (4, 8, 16)]
    assert e[1] / e[2] > 3.4  # rate ~2 in the nodal error
    h1 = [p.solve(hex_cube(n, jitter=0.15, seed=n), "vr").errors["h1"] for n in (4, 8, 16)]
    assert h1[1] / h1[2] == pytest.approx(2.0, abs=0.15)  # rate 1 in H1 on non-planar faces


@pytest.mark.parametrize("chunk", [None, 97])
def test_sparse_product_operators_equal_the_batches(chunk, monkeypatch):
    """Stiffness, mass and gradient of polyhedral vr come from Pᵀ (P1 of the refined tets) P,
    condensed cell by cell in chunks of refined tets (here also many small chunks that split
    the mesh anywhere); they must equal the quadrature batches."""
    if chunk:
        monkeypatch.setattr(ph, "CHUNK", chunk)
        monkeypatch.setattr(vrp, "CHUNK", chunk)
    clear_cache()
    m = perturb(voronoi_cube(60, seed=2), 0.1, seed=1)
    assert len(list(ph.cell_chunks(m, m.cell_face_loops[0]))) > (10 if chunk else 0)
    el = get_element("vr", m)
    gs, vs = el.gradient_batches(m), el.value_batches(m)
    n = m.n_vertices
    Kb = scatter([b.dofs for b in gs], [stiffness_form(b.weights, b.grad) for b in gs], n)
    Mb = scatter([b.dofs for b in vs], [mass_form(b.weights, b.values) for b in vs], n)
    K, M = polyfem.stiffness(m, el), polyfem.mass(m, el)
    assert abs(K - Kb).max() < 1e-10 * abs(Kb).max()  # round-off of tiny refined tets
    assert abs(M - Mb).max() < 1e-10 * abs(Mb).max()
    assert np.allclose(polyfem.mass(m, el, lumped=True).diagonal(), np.asarray(Mb.sum(axis=1)).ravel())
    U = np.random.default_rng(1).standard_normal((n, 2))
    assert np.allclose(el.mass_norms(m, U), np.einsum("ic,ic->c", U, Mb @ U))  # without M
    op = polyfem.gradient(m, el)
    u = m.points @ np.array([0.5, -1.0, 2.0])
    assert np.allclose(op.apply(u), [0.5, -1.0, 2.0])  # matrix-free
    v = np.random.default_rng(0).standard_normal(n)
    gv = op.apply(v)
    G, W = op  # the matrix on request
    assert np.allclose((G @ v).reshape(-1, 3), gv)
    assert abs(G.T @ W @ G - Kb).max() < 1e-10 * abs(Kb).max()
    assert np.isclose(op.weights @ (gv**2).sum(axis=1), v @ (Kb @ v))
    # the error norms read the same rule chunk by chunk: (weights, points, cells, gradients)
    blocks = list(op.blocks(np.stack([v, u], axis=1)))
    assert len(blocks) == len(list(ph.cell_chunks(m, m.cell_face_loops[0])))
    w, p, cells, g = (np.concatenate(x) for x in zip(*blocks))
    assert np.array_equal(w, op.weights) and np.array_equal(p, op.points) and np.array_equal(cells, op.cells)
    assert np.allclose(g[:, :, 0], gv) and np.allclose(g[:, :, 1], [0.5, -1.0, 2.0])
    # elasticity condensed with 3x3 blocks = elasticity from the batches' gradients
    E = polyfem.elasticity(m, el, lmbda=1.3, mu=0.7)
    Eb = scatter([(b.dofs[:, :, None] * 3 + np.arange(3)).reshape(b.m, -1) for b in gs],
                 [elasticity_form(b.weights, b.grad, 1.3, 0.7) for b in gs], 3 * n)
    assert abs(E - Eb).max() < 1e-10 * abs(Eb).max()

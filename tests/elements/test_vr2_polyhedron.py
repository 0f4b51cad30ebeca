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


def _quadratic_errors(family, opts):
    # Dirichlet data on one side, the exact flux through the others (the faces' 2D bases are
    # the trace, so the Neumann load is consistent), the consistent right-hand side
    m = generate(family, 0, seed=1, **opts)
    left = BoundaryPart(parse("x < 1e-9", "where"), None, "left")
    sol = Poisson(exact=QUADRATIC, rhs_mode="consistent", dirichlet=[left]).solve(m, VR2)
    return sol.errors["max"], sol.errors["h1"]


@pytest.mark.parametrize("family", list(PLANAR))
def test_quadratic_precision_with_planar_faces(family):
    top, h1 = _quadratic_errors(family, PLANAR[family])
    assert top < 1e-10 and h1 < 1e-9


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
    assert e == pytest.approx(0.066403, rel=0.01)
    # the mesh's faces are bent (cube-sphere hexahedra): without the face DoFs 0.061409; the
    # error is the polyhedral ball's (the domain is not the ball), which the DoFs do not change
    never = polyfem.get_element("vr", order=2, face_dofs="never")
    e = Eigen(n_eigen=34, analytic="ball", dirichlet=True).solve(mesh, never).errors["eig_rmse"]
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


# families with non-planar faces: jittered grids and a perturbed Voronoi cube (the jittered
# truncated family keeps planar faces: its cuts are planes)
WARPED = {
    "hexes": {"n": 2, "jitter": 0.2}, "prisms": {"n": 2, "jitter": 0.2}, "pyramids": {"n": 2, "jitter": 0.2},
    "voronoi_cube": {"cells": 27, "perturb": 0.2}, "mixed": {"perturb": 0.2},
}


def _bent_faces(m):
    from polyfem.elements.quadratic_refinement import non_planar

    return sum(int(non_planar(m.points[block]).sum()) for _, block in m.faces.groups().values())


@pytest.mark.parametrize("family", list(WARPED))
def test_properties_on_warped_faces(family):
    m = generate(family, 0, seed=1, **WARPED[family])
    el = polyfem.get_element("vr", m, order=2)
    lay = el.layout(m)
    nw = _bent_faces(m)
    assert nw > 0 and lay.n_dofs == m.n_vertices + m.n_edges + nw  # one DoF per non-planar face
    assert (lay.entity_dim == 2).sum() == nw
    K, M = polyfem.stiffness(m, el), polyfem.mass(m, el)
    assert abs(K - K.T).max() <= 1e-12 * abs(K).max()
    assert abs(K @ np.ones(lay.n_dofs)).max() <= 1e-10 * abs(K).max()  # K·1 = 0
    ev = np.linalg.eigvalsh(K.toarray())
    assert ev[0] > -1e-10 * ev[-1] and (ev < 1e-9 * ev[-1]).sum() == 1  # semi-definite, only the constants
    assert np.linalg.eigvalsh(M.toarray())[0] > 0 and M.sum() == pytest.approx(1.0, rel=1e-10)
    d = polyfem.mass(m, el, lumped=True).diagonal()
    assert d.min() > 0
    # linear precision: K x vanishes at the interior DoFs, for each coordinate
    inner = np.setdiff1d(np.arange(lay.n_dofs), lay.boundary_dofs(m))
    assert abs((K @ lay.positions)[inner]).max() < 1e-10 * abs(K).max()


@pytest.mark.parametrize("family", list(WARPED))
def test_quadratic_precision_with_warped_faces(family):
    # as with planar faces: the face DoFs give the spokes every quadratic of 3D space
    top, h1 = _quadratic_errors(family, WARPED[family])
    assert top < 1e-9 and h1 < 1e-8


def test_without_face_dofs_quadratics_are_lost_on_warped_faces():
    # the limit of vertex and edge values alone (Arnold, Boffi & Falk 2002): 2k values on
    # a non-planar face cannot fix the quadratics of 3D space on its fan
    m = generate("hexes", 0, n=2, jitter=0.2, seed=1)
    el = polyfem.get_element("vr", m, order=2, face_dofs="never")
    assert el.layout(m).n_dofs == m.n_vertices + m.n_edges
    for lp in ("never", "always"):
        sol = Poisson(exact=QUADRATIC, dirichlet="all").solve(m, polyfem.get_element("vr", order=2, face_dofs="never",
                                                                                     linear_precision=lp))
        assert sol.errors["max"] > 1e-4


@pytest.mark.parametrize("family", ["hexes", "voronoi_cube", "truncated"])
def test_planar_faces_keep_the_authors_space(family):
    # face_dofs auto adds nothing where every face is planar: the course's numbers stay
    m = generate(family, 0, seed=1, **PLANAR[family])
    a = polyfem.stiffness(m, VR2)
    b = polyfem.stiffness(m, polyfem.get_element("vr", order=2, face_dofs="never"))
    assert a.shape == b.shape and abs(a - b).max() == 0


def test_a_warped_quadrilateral_is_p2_on_two_triangles():
    # hand-checkable: with its point at the midpoint of the diagonal (0, 2), the fan of a
    # bent quadrilateral is the two triangles (0, 1, 2), (2, 3, 0) cut along their medians,
    # and the spokes take the P2 values of those triangles
    from polyfem.elements.quadratic_refinement import quadratic_prolongation

    x = np.array([[0.0, 0, 0], [1, 0, 0.3], [1, 1, 0], [0, 1, 0.2]])
    P = quadratic_prolongation(x[None], np.array([[0.5, 0, 0.5, 0]]), face_point=True).P[0]
    assert P.shape == (13, 9)
    # coarse: corners 0-3, edges 4-7 ((0,1), (1,2), (2,3), (3,0)), point 8; spoke t joins corner t and the point
    along = np.zeros(9)
    along[[0, 2, 8]] = [3 / 8, -1 / 8, 3 / 4]  # on the diagonal: the 1D quadratic through 0, 8, 2
    median = np.zeros(9)
    median[[0, 2, 4, 5, 8]] = [-1 / 8, -1 / 8, 1 / 2, 1 / 2, 1 / 4]  # P2 of (0, 1, 2) at (1/4, 1/2, 1/4)
    assert np.allclose(P[9], along, atol=1e-12) and np.allclose(P[10], median, atol=1e-12)


@pytest.mark.parametrize("k", [5, 6, 7])
def test_a_warped_polygon_with_a_face_point_reproduces_quadratics(k):
    from polyfem.elements.quadratic_refinement import quadratic_monomials, quadratic_prolongation
    from polyfem.elements.virtual_vertex import virtual_vertex_weights

    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    x = np.stack([np.cos(t), np.sin(t), 0.3 * np.random.default_rng(k).standard_normal(k)], 1)
    w = virtual_vertex_weights(x[None], "area")
    c = w[0] @ x
    nodes = np.concatenate([x, 0.5 * (x + np.roll(x, -1, 0)), [c], 0.5 * (x + c)])
    H = quadratic_monomials(nodes)
    for face_point, exact in ((True, True), (False, False)):
        P = quadratic_prolongation(x[None], w, face_point=face_point).P[0]
        err = abs(P @ H[:P.shape[1]] - H).max()
        assert (err < 1e-12) if exact else (err > 1e-3)


def test_folded_diagonals_move_the_cell_point():
    # flat pyramids on a strongly jittered grid: for some bases both diagonals would fold a
    # tetrahedron inside out from the cell's first point; the point moves, none folds
    from polyfem.elements.vr2_polyhedron import cell_points, face_prolongations, least_tet_volumes

    m = generate("pyramids", 1, n=3, jitter=0.2, seed=2)
    fp = face_prolongations(m, "area")
    assert (least_tet_volumes(m, fp.points, fp.cell_points) > 0).all()
    assert (least_tet_volumes(m, fp.points, cell_points(m)) <= 0).any()


def test_warped_convergence_third_order_fast():
    meshes = [generate("hexes", lv, n=3, jitter=0.2, seed=1) for lv in range(3)]
    sols = [Poisson(exact="exp(x)*sin(y+z)").solve(m, VR2) for m in meshes]
    h = [m.mean_edge_length for m in meshes]
    rate = lambda key: np.log(sols[-2].errors[key] / sols[-1].errors[key]) / np.log(h[-2] / h[-1])
    assert rate("rmse") > 2.5 and rate("h1") > 1.85


@pytest.mark.slow
@pytest.mark.parametrize("family, opts, levels", [
    ("hexes", {"n": 3, "jitter": 0.2}, 4), ("prisms", {"n": 3, "jitter": 0.2}, 4),
    ("pyramids", {"n": 3, "jitter": 0.2}, 4), ("truncated", {"n": 2, "jitter": 0.2}, 4),
    ("voronoi_cube", {"n": 3, "perturb": 0.2}, 3)])
def test_third_order_on_warped_faces(family, opts, levels):
    # measured (seed 2, last two levels): rmse 2.89, 2.89, 2.90, 2.82, 2.66; H1 1.98, 2.00, 1.95, 1.99, 1.90
    # (scripts/bench_warped.py); without the face DoFs 0.80, 0.87, 0.85, —, 0.71 and no H1 convergence
    meshes = [generate(family, lv, seed=2, **opts) for lv in range(levels)]
    sols = [Poisson(exact="exp(x)*sin(y+z)").solve(m, VR2) for m in meshes]
    h = [m.mean_edge_length for m in meshes]
    rate = lambda key: np.log(sols[-2].errors[key] / sols[-1].errors[key]) / np.log(h[-2] / h[-1])
    assert rate("rmse") > 2.6 and rate("h1") > 1.85


def test_bent_boundary_faces_carry_dirichlet_and_neumann_data():
    # cube-sphere hexahedra: the boundary faces are bent, their DoFs are boundary DoFs (fixed
    # by Dirichlet data) and their 2D bases carry the Neumann load
    m = generate("ball_hexes", 1)
    lay = polyfem.get_element("vr", m, order=2).layout(m)
    face = lay.entity_dim == 2
    onb = np.zeros(m.n_faces, dtype=bool)
    onb[m.boundary_faces] = True
    assert onb[lay.entity[face]].any()
    assert set(np.flatnonzero(face & onb[np.where(face, lay.entity, 0)])) <= set(lay.boundary_dofs(m))
    sol = Poisson(exact=QUADRATIC, dirichlet="all").solve(m, VR2)
    assert sol.errors["max"] < 1e-9
    lower = BoundaryPart(parse("z < 0", "where"), None, "lower")
    sol = Poisson(exact=QUADRATIC, rhs_mode="consistent", dirichlet=[lower]).solve(m, VR2)
    assert sol.errors["max"] < 1e-9 and sol.errors["h1"] < 1e-8


def test_large_meshes_stream_their_blocks(monkeypatch):
    """Above KEEP_BLOCKS_BYTES the cell chunks keep no stiffness or mass blocks: they are
    computed again chunk by chunk into the assembled matrix (a BlockStream). The matrices
    (stiffness, consistent and HRZ-lumped mass, the load) equal those of kept blocks."""
    import polyfem
    import polyfem.elements.vr2_polyhedron as V
    from polyfem.assembly import resolve
    from polyfem.elements.batches import BlockStream
    from polyfem.mesh.cache import clear_cache
    from polyfem.mesh.generate import generate

    mesh = generate("voronoi_cube", 0, cells=120, seed=2)
    el = resolve(mesh, polyfem.get_element("vr", order=2))
    kept = [polyfem.stiffness(mesh, el), polyfem.mass(mesh, el), polyfem.mass(mesh, el, lumped=True)]
    assert not isinstance(el.stiffness_batches(mesh), BlockStream)
    clear_cache(mesh)
    monkeypatch.setattr(V, "KEEP_BLOCKS_BYTES", 0)
    assert isinstance(el.stiffness_batches(mesh), BlockStream)
    assert all(c.K is None and c.M is None for c in el._compact(mesh))
    streamed = [polyfem.stiffness(mesh, el), polyfem.mass(mesh, el), polyfem.mass(mesh, el, lumped=True)]
    for a, b in zip(kept, streamed):
        assert abs(a - b).max() <= 1e-14 * abs(a).max()
    v = np.sin(el.layout(mesh).positions[:, 0])
    assert np.allclose(polyfem.assembly.mass_product(mesh, el, v), kept[1] @ v, rtol=0, atol=1e-13 * abs(kept[1] @ v).max())


@pytest.mark.parametrize("room", [True, False, "off"])
def test_large_meshes_keep_their_cell_chunks_in_a_file(monkeypatch, room):
    """Above SPILL_CHUNKS_BYTES the cell chunks' arrays go to a temporary file as they are
    built (polyfem.spill) and are read back chunk by chunk: the matrices, a solve and its
    errors equal those of chunks in memory. Without room for the file, or with
    POLYFEM_SPILL=off, they stay in memory."""
    import errno

    import polyfem
    import polyfem.elements.vr2_polyhedron as V
    from polyfem.assembly import resolve
    from polyfem.mesh.generate import generate
    from polyfem.problems import Poisson
    from polyfem.spill import SpilledArray

    def build():
        mesh = generate("voronoi_cube", 0, cells=150, seed=4)
        el = resolve(mesh, polyfem.get_element("vr", order=2))
        sol = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z").solve(mesh, el)
        return mesh, el, [polyfem.stiffness(mesh, el), polyfem.mass(mesh, el)], sol

    monkeypatch.setattr(V, "KEEP_BLOCKS_BYTES", 0)
    _, _, ref, ref_sol = build()
    monkeypatch.setattr(V, "SPILL_CHUNKS_BYTES", 0)
    if room is False:
        def full(*args, **kwargs):
            raise OSError(errno.ENOSPC, "No space left on device")
        monkeypatch.setattr(V, "SpillFile", full)
    elif room == "off":
        monkeypatch.setenv("POLYFEM_SPILL", "off")
        room = False
    mesh, el, got, sol = build()
    chunks = el._compact(mesh)
    assert len(chunks) > 1
    assert all(isinstance(getattr(c, f), SpilledArray) == room for c in chunks for f in V.SPILLED_FIELDS)
    assert all(isinstance(c.dofs, np.ndarray) and isinstance(c.cells, np.ndarray) for c in chunks)
    for a, b in zip(ref, got):
        assert abs(a - b).max() <= 1e-14 * abs(a).max()
    assert np.allclose(sol.u, ref_sol.u, rtol=0, atol=1e-12) and sol.errors == pytest.approx(ref_sol.errors, rel=1e-10)


def test_a_block_stream_is_a_sequence_of_its_batches():
    from polyfem.elements.batches import BlockBatch, BlockStream

    dofs = [np.array([[0, 1], [1, 2]]), np.array([[2, 3]])]
    made = []

    def batches():
        for d in dofs:
            made.append(len(d))
            yield BlockBatch(d, np.arange(len(d)), np.ones((len(d), 2, 2)))

    s = BlockStream(dofs, batches)
    assert len(s) == 2 and [b.dofs.shape for b in s] == [(2, 2), (1, 2)]
    assert s[-1].dofs is dofs[1] and s[0].dofs is dofs[0]
    with pytest.raises(IndexError):
        s[2]
    bad = BlockStream([dofs[1], dofs[0]], batches)
    with pytest.raises(ValueError, match="differ from the announced"):
        list(bad)

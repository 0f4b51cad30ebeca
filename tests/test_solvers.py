import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from polyfem import SolverError
from polyfem.solvers import (SOLVERS, PardisoFactor, choose, cholmod_available, factorized, pardiso_available,
                             register_solver, solve)

needs_pardiso = pytest.mark.skipif(not pardiso_available(), reason="pypardiso (MKL) is not installed")


def laplace_1d(n):
    return sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1], format="csr")


@pytest.mark.parametrize("method", ["superlu", "amg", "cholmod", "pardiso", "auto"])
def test_methods_agree(method):
    if method == "cholmod" and not cholmod_available():
        pytest.skip("scikit-sparse is not installed")
    if method == "pardiso" and not pardiso_available():
        pytest.skip("pypardiso is not installed")
    A = laplace_1d(400)
    x0 = np.sin(np.linspace(0, 3, 400))
    x, info = solve(A, A @ x0, method=method, tol=1e-12)
    assert np.allclose(x, x0, atol=1e-7)
    assert info.residual < 1e-8


def test_auto_prefers_amg_for_large_3d():
    assert choose(10**6, 3) == "amg"
    assert choose(100_000, 3) == "amg" and choose(100_000, 3, degree=2) == "amg"
    # vector quadratic problems (elasticity) stay direct ten times longer
    assert choose(100_000, 3, degree=2, scalar=False) in ("cholmod", "pardiso", "amg")
    assert choose(20_000, 3, degree=2) != "amg"
    assert choose(1000, 2) in ("cholmod", "pardiso", "superlu")


def test_auto_never_gives_large_3d_systems_to_superlu(monkeypatch):
    import polyfem.solvers as S

    monkeypatch.setattr(S, "cholmod_available", lambda: False)
    monkeypatch.setattr(S, "pardiso_available", lambda: False)
    assert choose(13_000, 3) == "amg" and choose(13_000, 3, degree=2) == "amg"
    assert choose(2_000, 3) == "superlu" and choose(13_000, 2) == "superlu"


def test_auto_prefers_cholmod_then_pardiso(monkeypatch):
    import polyfem.solvers as S

    monkeypatch.setattr(S, "cholmod_available", lambda: True)
    assert choose(13_000, 3) == "cholmod" and S.choose_saddle(50_000, 3, n_u=40_000) == "cholmod"
    monkeypatch.setattr(S, "cholmod_available", lambda: False)
    monkeypatch.setattr(S, "pardiso_available", lambda: True)
    assert choose(13_000, 3) == "pardiso" and choose(13_000, 2) == "pardiso"
    assert choose(2_000, 3) == "superlu" and choose(4_000, 2) == "superlu"  # small: SuperLU is as fast
    assert S.choose_saddle(50_000, 3, n_u=40_000) == "pardiso"
    assert choose(10**6, 3) == "amg"


@needs_pardiso
def test_a_pardiso_factor_solves_many_right_hand_sides():
    A = laplace_1d(300) + sp.identity(300) * 1e-3
    X0 = np.random.default_rng(0).standard_normal((300, 4))
    f = PardisoFactor(A)
    assert np.allclose(f(A @ X0), X0, rtol=0, atol=1e-9)
    assert f(A @ X0[:, 0]).shape == (300,)
    assert np.allclose(f.solve(A @ X0[:, 1]), X0[:, 1], atol=1e-9)


@needs_pardiso
def test_pardiso_refuses_an_indefinite_matrix_and_factorized_falls_back_to_lu():
    A = sp.csr_matrix(np.array([[1.0, 2, 0], [2, 1, 0], [0, 0, 1]]))
    with pytest.raises(SolverError, match="not positive definite"):
        solve(A, np.ones(3), method="pardiso")
    assert np.allclose(factorized(A)(np.ones(3)), np.linalg.solve(A.toarray(), np.ones(3)))


def test_unknown_method():
    with pytest.raises(SolverError, match="unknown solver 'cholmd'; did you mean 'cholmod'"):
        solve(laplace_1d(3), np.ones(3), method="cholmd")


def test_singular_matrix_is_reported():
    A = laplace_1d(5).tolil()
    A[0, 0] = 1
    A[4, 4] = 1  # pure Neumann: constants in the kernel
    A = A.tocsr()
    for m in ["superlu"] + (["cholmod"] if cholmod_available() else []) + (["pardiso"] if pardiso_available() else []):
        with pytest.raises(SolverError, match="singular|positive definite"):
            solve(A, np.arange(5.0), method=m)


def test_empty_row_is_named():
    A = sp.diags([1.0, 0.0, 1.0], format="csr")
    with pytest.raises(SolverError, match="unknown 1 has a zero diagonal"):
        solve(A, np.ones(3))


def test_pluggable_backend():
    register_solver("jacobi_test", lambda A, b, tol, **kw: (b / A.diagonal(), {}))
    try:
        x, info = solve(sp.diags([2.0, 4.0], format="csr"), np.array([2.0, 4.0]), method="jacobi_test")
        assert np.allclose(x, 1) and info.method == "jacobi_test"
    finally:
        del SOLVERS["jacobi_test"]


@pytest.mark.parametrize("element, problem", [("vr2", "poisson"), ("vr2", "elasticity"), ("p2", "poisson"), ("p2", "elasticity")])
def test_p_multigrid_for_quadratic_elements(element, problem):
    # AMG-CG on quadratic systems goes through the vertex space (p-multigrid): it converges
    # in tens of iterations and gives the direct solver's solution
    import polyfem
    from polyfem.mesh.generate import generate, tet_cube
    from polyfem.problems import Elasticity, Poisson

    if element == "vr2":
        mesh, el = generate("voronoi_cube", 0, cells=300, seed=1), polyfem.get_element("vr", order=2)
    else:
        mesh, el = tet_cube(6, jitter=0.1, seed=1), polyfem.get_element("p2")
    if problem == "poisson":
        prob = Poisson(exact="exp(x) * sin(2*y) + z^2")
    else:
        prob = Elasticity(exact=["0.1*x*y", "0.05*z^2 - 0.1*x", "0.02*x*y*z"], E=1.0, nu=0.3)
    direct = prob.solve(mesh, el, solver="cholmod" if cholmod_available() else "superlu")
    it = prob.solve(mesh, el, solver="amg", tol=1e-11)
    assert it.info["iterations"] < 50  # 10-32 on these meshes
    assert np.allclose(it.u, direct.u, rtol=0, atol=1e-6 * abs(direct.u).max())  # residual 1e-11 x cond


def test_factorized_solves_non_symmetric_systems_by_lu():
    """CHOLMOD reads one triangle of A: a non-symmetric operator (mean value weights) must
    go to LU, or the solution is silently wrong."""
    rng = np.random.default_rng(0)
    A = sp.random(60, 60, density=0.1, random_state=1) + 10 * sp.identity(60)
    b = rng.normal(size=60)
    assert np.allclose(A @ factorized(A)(b), b, atol=1e-12)
    S = (A + A.T).tocsr()
    assert np.allclose(S @ factorized(S)(b), b, atol=1e-12)
    assert np.allclose(S @ factorized(S)(np.c_[b, 2 * b]), np.c_[b, 2 * b], atol=1e-12)


def _small_saddle():
    n, m = 200, 20
    A = laplace_1d(n) + 0.01 * sp.identity(n)
    B = sp.random(m, n, density=0.2, random_state=1, format="csr")
    C = 1e-3 * sp.identity(m, format="csr")
    rng = np.random.default_rng(0)
    f, g = rng.standard_normal(n), rng.standard_normal(m)
    schur = (B @ spla.spsolve(A.tocsc(), B.T.tocsc())).diagonal() + 1e-3
    return A, B, C, f, g, schur


def test_a_failed_saddle_iteration_falls_back_to_superlu_or_says_what_was_tried(monkeypatch):
    import polyfem.solvers as S

    A, B, C, f, g, schur = _small_saddle()
    K = sp.bmat([[A, B.T], [B, -C]], format="csc")
    exact = spla.spsolve(K, np.concatenate([f, g]))
    monkeypatch.setattr(S, "SADDLE_DIRECT_MAX", {2: 10, 3: 10})  # auto iterates on this small system
    (u, p), info = S.solve_saddle(A, B, C, f, g, schur, method="auto", dim=3, maxiter=2)
    # auto iterates with CHOLMOD's factor where it is installed, else PARDISO's, else with AMG
    first = "cholmod" if cholmod_available() else "pardiso" if pardiso_available() else "amg"
    assert info.method == f"superlu (after {first})"
    assert "FGMRES" in info.extra["fallback_from"]
    assert np.allclose(np.concatenate([u, p]), exact, atol=1e-10 * np.abs(exact).max())
    with pytest.raises(SolverError, match=r"FGMRES with AMG .* after 2 iterations .*try solver.tol: 1e-08.*superlu"):
        S.solve_saddle(A, B, C, f, g, schur, method="amg", dim=3, maxiter=2)
    monkeypatch.setattr(S, "SUPERLU_FALLBACK_BYTES", 0)
    with pytest.raises(SolverError, match="SuperLU would need about .* GiB"):
        S.solve_saddle(A, B, C, f, g, schur, method="auto", dim=3, maxiter=2)
    (u, p), info = S.solve_saddle(A, B, C, f, g, schur, method="amg", dim=3)  # enough iterations
    assert info.extra["stopped_by"] in ("tolerance", "rounding") and info.extra["krylov"] == "fgmres"
    assert np.allclose(np.concatenate([u, p]), exact, atol=1e-7 * np.abs(exact).max())


def test_galerkin_hierarchy_takes_the_template_interpolations_and_is_symmetric():
    """The hierarchy of A on another operator's interpolations: every coarse operator is
    Pᵀ A P of the level above, and the cycle is a symmetric positive definite operator
    (a CG preconditioner)."""
    import pyamg

    from polyfem.solvers import galerkin_hierarchy

    B = pyamg.gallery.poisson((30, 30), format="csr")  # the template's operator
    rng = np.random.default_rng(3)
    # A: the same unknowns, another SPD operator (positive off-diagonal entries as well)
    A = (B + sp.diags(rng.uniform(0.1, 1.0, B.shape[0])) + 0.05 * sp.eye(B.shape[0], k=3) +
         0.05 * sp.eye(B.shape[0], k=-3)).tocsr()
    template = pyamg.ruge_stuben_solver(B, max_coarse=50)
    ml = galerkin_hierarchy(A, template)
    assert len(ml.levels) == len(template.levels) > 2
    for lev, t, nxt in zip(ml.levels[:-1], template.levels[:-1], ml.levels[1:]):
        assert (lev.P != t.P).nnz == 0
        assert abs(nxt.A - (lev.P.T @ lev.A @ lev.P)).max() < 1e-12
    assert ml.levels[0].A is A
    M = ml.aspreconditioner()
    x, y = rng.normal(size=(2, A.shape[0]))
    assert np.isclose(x @ M.matvec(y), y @ M.matvec(x), rtol=1e-10)
    assert x @ M.matvec(x) > 0


def test_p_multigrid_coarsens_the_vertex_space_as_the_linear_element():
    """Scalar quadratic problems hand the linear element's operator to the solver
    (VertexSpace.linear: vr order 1 for vr order 2, P1 for P2), in vertex order at the free
    vertices; vector problems do not."""
    import polyfem
    from polyfem.assembly import stiffness
    from polyfem.mesh.generate import generate, tet_cube
    from polyfem.problems import Poisson
    from polyfem.problems.base import vertex_space

    for mesh, el, lin in [(generate("voronoi_cube", 0, cells=60, seed=1), polyfem.get_element("vr", order=2),
                           polyfem.get_element("vr", order=1)),
                          (tet_cube(3, jitter=0.1, seed=1), polyfem.get_element("p2"), polyfem.get_element("p1"))]:
        prob = Poisson(exact="exp(x) * sin(2*y) + z^2")
        el = polyfem.assembly.resolve(mesh, el)
        K, b, u, fixed, shift, free = prob.system(mesh, el)
        layout = el.layout(mesh)
        before = set(polyfem.mesh.cache.mesh_cache(mesh))
        vs = vertex_space(mesh, layout, 1, free, prob.linear_operator(mesh, el))
        L = vs.linear()
        assert set(polyfem.mesh.cache.mesh_cache(mesh)) == before  # nothing of the linear element kept
        vertices = np.flatnonzero(~fixed[layout.vertex_dofs])
        K1 = stiffness(mesh, lin)
        assert abs(L - K1[vertices][:, vertices]).max() < 1e-12 * abs(K1).max()
        assert np.array_equal(vs.rows, np.searchsorted(free, layout.vertex_dofs[vertices]))
        assert vertex_space(mesh, layout, 3, np.arange(3 * layout.n_dofs), prob.linear_operator(mesh, el)).linear is None


@pytest.mark.slow
def test_p_multigrid_iterations_do_not_grow_with_the_mesh():
    """vr order 2 on Voronoi cubes of 3·10³ and 10⁴ cells: CG with the p-multigrid cycle
    takes 43 and 48 iterations (the exact coarse solve: 42, 43); smoothed aggregation on
    the vertex space itself took 52 and 64 (and 99 at 3·10⁴ cells)."""
    import polyfem
    from polyfem.mesh.generate import voronoi_cube
    from polyfem.problems import Poisson

    its = []
    for n in (3000, 10000):
        mesh = voronoi_cube(n, seed=1, lloyd=2)
        sol = Poisson(exact="sin(2*x)*exp(y)*cos(z) + x*y*z").solve(mesh, polyfem.get_element("vr", order=2), solver="amg")
        assert sol.errors["l2"] < 2e-5
        its.append(sol.info["iterations"])
    assert max(its) <= 52 and max(its) <= 1.15 * min(its), its


def test_vcycle_is_pyamgs_cycle_without_its_residual_norms():
    """VCycle in double precision gives pyamg's one-cycle preconditioner (the same smoothers,
    interpolations and coarse solver) to rounding, and is symmetric positive definite."""
    import pyamg

    from polyfem.halves import SymmetricHalves
    from polyfem.solvers import VCycle

    A = pyamg.gallery.poisson((40, 40), format="csr")
    smooth = dict(presmoother=("gauss_seidel", {"sweep": "forward"}),
                  postsmoother=("gauss_seidel", {"sweep": "backward"}))
    ml = pyamg.ruge_stuben_solver(A, max_coarse=50, **smooth)
    assert len(ml.levels) > 2
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(2, A.shape[0]))
    V = VCycle(ml)
    assert np.allclose(V(y), ml.aspreconditioner().matvec(y), rtol=1e-12, atol=1e-12)
    assert np.isclose(x @ V(y), y @ V(x), rtol=1e-10) and x @ V(x) > 0
    # single precision: the same cycle to float32 rounding
    V32 = VCycle(ml, dtype=np.float32)
    assert V32(y).dtype == np.float64
    assert np.linalg.norm(V32(y) - V(y)) < 1e-5 * np.linalg.norm(V(y))
    assert V32.levels[0][0].dtype == np.float32
    # the finest matrix's halves given (as amg builds them in A's arrays): the same cycle,
    # its float32 copy sharing their index arrays
    H = SymmetricHalves.from_csr(A)
    Vf = VCycle(ml, dtype=np.float32, finest=H)
    assert np.array_equal(Vf(y), V32(y)) and np.shares_memory(Vf.levels[0][0].lower.indices, H.lower.indices)
    # release: the hierarchy's own coarse matrices are dropped once cast, the cycle is unchanged
    ml2 = pyamg.ruge_stuben_solver(A, max_coarse=50, **smooth)
    V32r = VCycle(ml2, dtype=np.float32, release=True)
    assert ml2.levels[1].A is None and ml2.levels[0].A is A
    assert np.array_equal(V32r(y), V32(y))
    one = VCycle(pyamg.ruge_stuben_solver(A, max_coarse=5000))  # one level: the coarse solver alone
    assert not one.levels and np.allclose(A @ one(y), y)


def test_single_precision_cycle_needs_the_iterations_of_double(monkeypatch):
    """AMG-CG with the single-precision hierarchy (large scalar systems) converges in the
    iterations of the double-precision one to the same tolerance, on a 3D vr system."""
    import polyfem.solvers as solvers
    from polyfem.mesh.generate import voronoi_cube
    from polyfem.problems import Poisson
    from polyfem.elements import get_element
    from polyfem.sparse import principal_submatrix

    m = voronoi_cube(400, lloyd=2)
    K, b, u, fixed, _, free = Poisson(exact="sin(2*x)*exp(y)*cos(z)").system(m, get_element("vr", m))
    A = principal_submatrix(K, free)
    rhs = b[free] - (K @ np.where(fixed, u, 0.0))[free]
    x64, i64 = solvers._amg(A, rhs, 1e-10)
    monkeypatch.setattr(solvers, "SINGLE_PRECISION_MIN", 0)
    x32, i32 = solvers._amg(A, rhs, 1e-10)
    assert abs(i32["iterations"] - i64["iterations"]) <= 2
    assert i32["scaled_residual"] < 1e-10
    assert np.linalg.norm(x32 - x64) < 1e-8 * np.linalg.norm(x64)
    # entries beyond float32's range (a mesh in extreme units): the cycle stays in double
    big, ib = solvers._amg(A * 1e39, rhs * 1e39, 1e-10)
    assert ib["iterations"] == i64["iterations"] and np.allclose(big, x64, rtol=1e-8, atol=1e-8 * abs(x64).max())

"""Poisson: convergence rates pinned on meshes and functions used nowhere else."""

import numpy as np
import pytest

from polyfem import CaseError, ExpressionError, SolverError
from polyfem import expressions as ex
from polyfem.mesh.generate import irregular_triangle_square, tet_cube, triangle_sphere, triangle_square
from polyfem.problems import BoundaryPart, Poisson


def rates(errs, hs):
    return [np.log(errs[i] / errs[i + 1]) / np.log(hs[i] / hs[i + 1]) for i in range(len(errs) - 1)]


def study(problem, meshes):
    sols = [problem.solve(m, "p1") for m in meshes]
    hs = [m.mean_edge_length for m in meshes]
    return {k: rates([s.errors[k] for s in sols], hs) for k in ("rmse", "l2", "h1", "max")}, sols


@pytest.mark.parametrize("rhs_mode", ["lumped", "consistent"])
def test_rates_2d_irregular_triangles(rhs_mode):
    p = Poisson(exact="cos(2*x + y) * exp(-x*y) + x**3", rhs_mode=rhs_mode)
    r, _ = study(p, [irregular_triangle_square(n, seed=77) for n in (6, 12, 24, 48)])
    assert r["rmse"][-1] == pytest.approx(2, abs=0.2)
    assert r["l2"][-1] == pytest.approx(2, abs=0.2)
    assert r["h1"][-1] == pytest.approx(1, abs=0.1)


def test_rates_3d_tets_mixed_boundary():
    dirichlet = [BoundaryPart(ex.parse("z < 1e-9", "w")), BoundaryPart(ex.parse("x > 1 - 1e-9", "w"))]
    p = Poisson(exact="sin(x*y + z) + y*y", dirichlet=dirichlet)
    r, sols = study(p, [tet_cube(n, jitter=0.2, seed=n) for n in (3, 6, 12)])
    assert r["rmse"][-1] == pytest.approx(2, abs=0.25)
    assert r["h1"][-1] == pytest.approx(1, abs=0.1)
    assert sols[-1].n_dirichlet < len(tet_cube(12).boundary_vertices)


def test_rates_on_a_surface_cap():
    p = Poisson(exact="x*z + exp(y)", surface="x^2 + y^2 + z^2 - 1")
    r, _ = study(p, [triangle_sphere(lv, cap=0.2) for lv in (2, 3, 4)])
    assert r["rmse"][-1] == pytest.approx(2, abs=0.2)
    assert r["h1"][-1] == pytest.approx(1, abs=0.1)


def test_closed_sphere_with_mean_constraint():
    # spherical harmonic of degree 2: -Δ_Γ u = 6 u
    p = Poisson(exact="x*y", surface="x^2 + y^2 + z^2 - 1", dirichlet="none", constraint="mean")
    e = [p.solve(triangle_sphere(lv), "p1").errors["rmse"] for lv in (2, 3, 4)]
    assert e[0] > e[1] > e[2] and e[1] / e[2] > 3.5


def test_linear_solution_is_reproduced_exactly():
    for m in (irregular_triangle_square(5, seed=2), tet_cube(2, jitter=0.3)):
        s = Poisson(exact="1 + 2*x - 3*y + z").solve(m, "p1")
        assert s.errors["max"] < 1e-10 and s.errors["h1"] < 1e-9


def test_pure_neumann_is_detected_and_explained():
    with pytest.raises(SolverError, match="no Dirichlet condition.*constraint: mean"):
        Poisson(exact="x*y", dirichlet="none").solve(triangle_square(3), "p1")


def test_pure_neumann_with_constraint_gets_the_exact_mean():
    s = Poisson(exact="cos(pi*x)*cos(pi*y) + 3", dirichlet="none", constraint="mean").solve(triangle_square(16), "p1")
    assert s.errors["rmse"] < 0.02


def test_neumann_value_given_explicitly_matches_derived_flux():
    base = dict(exact="x*x + y", dirichlet=[BoundaryPart(ex.parse("y < 1e-9", "w"))])
    m = triangle_square(8)
    auto = Poisson(**base).solve(m, "p1")
    given = Poisson(**base, neumann=[BoundaryPart(None, [ex.parse("2*x*nx + ny", "v", allow_normal=True)])]).solve(m, "p1")
    assert np.allclose(auto.u, given.u)


def test_rhs_without_exact_and_zero_dirichlet():
    s = Poisson(rhs="1").solve(triangle_square(16), "p1")
    # torsion of the unit square: max ≈ 0.07367
    assert s.u.max() == pytest.approx(0.07367, rel=0.02)
    assert s.errors == {}


@pytest.mark.parametrize("expr, match", [("sin(x", "cannot parse"), ("q*x", "unknown symbol 'q'"),
                                         ("foo(x)", "unknown function 'foo'"), ("", "empty")])
def test_bad_expressions(expr, match):
    with pytest.raises(ExpressionError, match=match):
        Poisson(exact=expr)


def test_singular_expression_values_are_reported():
    with pytest.raises(ExpressionError, match="not finite at point"):
        Poisson(exact="1/x").solve(triangle_square(2), "p1")


def test_exact_on_surface_needs_the_surface():
    with pytest.raises(CaseError, match="surface"):
        Poisson(exact="x").solve(triangle_sphere(1, cap=0.0), "p1")


def test_dirichlet_selection_must_select_something():
    with pytest.raises(CaseError, match="selects no boundary DoF"):
        Poisson(exact="x", dirichlet=[BoundaryPart(ex.parse("x < -5", "w"), key="boundary.dirichlet[0]")]).solve(
            triangle_square(2), "p1")


def test_closed_surface_with_dirichlet_all_is_refused():
    with pytest.raises(CaseError, match="no boundary"):
        Poisson(exact="x", surface="x^2+y^2+z^2-1").solve(triangle_sphere(1), "p1")


def test_unused_vertex_is_named():
    from polyfem import Mesh

    m = triangle_square(2)
    m2 = Mesh(np.vstack([m.points, [[0.5, 0.5 + 1e-3]]]), m.faces)
    with pytest.raises(SolverError, match="vertex 9 .* is used by no element"):
        Poisson(exact="x").solve(m2, "p1")


def test_a_large_operator_is_reduced_in_place_only_when_nobody_else_holds_it(monkeypatch):
    """Above RELEASE_NNZ the solve drops K from the mesh's cache and builds the reduced
    system in K's own arrays; a K that the caller holds is left as it was."""
    import polyfem.problems.base as pb
    from polyfem.elements import get_element
    from polyfem.mesh.generate import voronoi_cube

    monkeypatch.setattr(pb, "RELEASE_NNZ", 1000)
    calls = []
    real = pb.principal_submatrix
    monkeypatch.setattr(pb, "principal_submatrix", lambda K, free, overwrite=False: calls.append(overwrite)
                        or real(K, free, overwrite))
    m = voronoi_cube(60, seed=2, lloyd=1)
    prob = Poisson(exact="sin(x)*exp(y)*z + x")
    el = get_element("vr", m)
    first = prob.solve(m, el)
    K = el.global_stiffness(m)  # rebuilt: the first solve dropped it from the cache
    before = K.copy()
    second = prob.solve(m, el)
    assert calls == [True, False]
    assert K.nnz == before.nnz and abs(K - before).max() == 0
    assert np.array_equal(first.u, second.u)


def test_an_operator_that_no_cache_holds_is_reduced_in_place(monkeypatch):
    """vr order 2 does not cache its assembled stiffness: the solve owns K alone and builds
    the reduced system in its arrays as well, with the same solution."""
    import polyfem.problems.base as pb
    from polyfem.elements import get_element
    from polyfem.mesh.generate import voronoi_cube

    m = voronoi_cube(40, seed=2, lloyd=1)
    prob = Poisson(exact="sin(x)*exp(y)*z + x")
    el = get_element("vr", order=2)
    copied = prob.solve(m, el)
    monkeypatch.setattr(pb, "RELEASE_NNZ", 1000)
    calls = []
    real = pb.principal_submatrix
    monkeypatch.setattr(pb, "principal_submatrix", lambda K, free, overwrite=False: calls.append(overwrite)
                        or real(K, free, overwrite))
    in_place = prob.solve(m, el)
    assert calls == [True]
    assert np.allclose(in_place.u, copied.u, rtol=0, atol=1e-12)


def test_boundary_parts_of_the_wrong_type_are_named():
    """A condition string where a BoundaryPart list belongs gets a CaseError that says what
    to pass, not an AttributeError from inside the parser."""
    from polyfem.errors import CaseError
    from polyfem.problems import BoundaryPart

    with pytest.raises(CaseError, match="dirichlet: 'all', 'none' or a list of BoundaryPart"):
        Poisson(exact="x", dirichlet="x < 1e-9")
    for bad in ("x > 0", [{"where": "x > 0"}], BoundaryPart(where="x > 0")):
        with pytest.raises(CaseError, match="neumann: expected a list of polyfem.problems.BoundaryPart"):
            Poisson(exact="x", neumann=bad)
    assert Poisson(exact="x", dirichlet=[BoundaryPart(where="x < 1e-9")], neumann=[BoundaryPart(where="x > 1e-9")])

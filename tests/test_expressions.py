import numpy as np
import pytest
import sympy

from polyfem import ExpressionError
from polyfem import expressions as ex


def test_parse_and_evaluate_with_power_caret():
    e = ex.parse("x^2 + 2*y - z", "k")
    v = ex.evaluate(e, np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]]))
    assert v.tolist() == [2.0, 0.0]


def test_constants_broadcast_and_2d_points():
    assert ex.evaluate(ex.parse(3, "k"), np.zeros((4, 2))).tolist() == [3.0] * 4


def test_conditions():
    v = ex.evaluate(ex.parse("(x < 0.5) | (y > 0.9)", "where"), np.array([[0.1, 0.0], [0.7, 0.95], [0.7, 0.2]]))
    assert v.tolist() == [True, True, False]


def test_laplace_beltrami_of_spherical_harmonics():
    phi = ex.parse("x^2 + y^2 + z^2 - 1", "s")
    for u, lam in (("z", 2), ("x*y", 6), ("x^3 - 3*x*y^2", 12)):
        e = ex.parse(u, "u")
        lb = ex.laplace_beltrami(e, phi)
        pts = np.random.default_rng(0).normal(size=(5, 3))
        pts /= np.linalg.norm(pts, axis=1, keepdims=True)
        assert np.allclose(ex.evaluate(lb, pts), -lam * ex.evaluate(e, pts))


def test_body_force_of_a_quadratic_field():
    f = ex.body_force([ex.X**2, sympy.Integer(0)], lmbda=1.0, mu=1.0)
    # σ_xx = λ 2x + 2μ 2x = 6x, div σ = (6, 0) -> f = (-6, 0)
    assert [float(c) for c in f] == [-6.0, 0.0]


def test_normals_only_where_allowed():
    with pytest.raises(ExpressionError, match="unknown symbol 'nx'"):
        ex.parse("nx*x", "exact")
    assert ex.parse("nx*x", "neumann", allow_normal=True) is not None


def test_non_string_input():
    with pytest.raises(ExpressionError, match="expected an expression"):
        ex.parse([1, 2], "k")


@pytest.mark.parametrize("name", ["E", "I", "S", "N", "O", "Q", "gamma", "beta", "zeta", "L"])
def test_sympy_builtin_names_are_plain_symbols_not_constants(name):
    # in sympy's namespace E is Euler's number and I the imaginary unit: a cantilever using
    # them for Young's modulus and the second moment would be silently wrong
    with pytest.raises(ExpressionError, match=f"unknown symbol {name!r}.*constants:"):
        ex.parse(f"{name}*x + 1", "exact")


def test_constants_are_substituted_and_may_use_each_other():
    c = ex.constants({"E": 3e7, "D": 12, "I": "D^3/12", "P": 1000})
    assert c["I"] == 144 and float(c["E"]) == 3e7
    e = ex.parse("P*x^2/(6*E*I)", "exact", constants=c)
    assert e.free_symbols == {ex.X}
    assert np.isclose(ex.evaluate(e, np.array([[2.0, 0.0]]))[0], 1000 * 4 / (6 * 3e7 * 144))


@pytest.mark.parametrize("values, match", [
    ({"a": "b + 1", "b": "2*a"}, r"constants\.a: .*cycle \(a -> b -> a\)"),
    ({"a": "c + 1"}, r"constants\.a: unknown symbol 'c'"),
    ({"x": 1}, r"constants\.x: 'x' is a variable or function"),
    ({"sin": 1}, r"constants\.sin: 'sin' is a variable or function"),
    ({"a": "sqrt(-1)"}, r"constants\.a: 'sqrt\(-1\)' is not a real number"),
    ({"a": [1, 2]}, r"constants\.a: expected a number"),
    ({"a": "2*"}, r"constants\.a: cannot parse"),
])
def test_bad_constants_are_named(values, match):
    with pytest.raises(ExpressionError, match=match):
        ex.constants(values)


def test_functions_and_conditions_still_parse():
    e = ex.parse("Abs(sin(pi*x)) + exp(y) * sqrt(2) + atan2(y, x) + Max(x, 0) + log(2) + e", "k")
    assert e.free_symbols == {ex.X, ex.Y}
    assert ex.parse("(x < 1) & (y >= 0)", "where").free_symbols == {ex.X, ex.Y}
    with pytest.raises(ExpressionError, match="unknown function 'foo'"):
        ex.parse("foo(x)", "k")
    with pytest.raises(ExpressionError, match="not real-valued"):
        ex.parse("sqrt(-1)*x", "k")

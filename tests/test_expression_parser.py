"""The expression language of case files (polyfem/expression_parser.py): what it builds,
hand-checkable, and what it refuses."""

import pytest
import sympy

from polyfem import ExpressionError
from polyfem.expression_parser import MAX_CHARS, translate

x, y = sympy.symbols("x y")
NAMES = {"x": x, "y": y}


@pytest.mark.parametrize("text, expected", [
    ("x^2 + 2*y", x**2 + 2 * y),  # ^ is power, with power's precedence
    ("x**2 - -y", x**2 + y),
    ("1/2", sympy.Rational(1, 2)),  # exact, as sympy's own parser gives
    ("0.1", sympy.Float("0.1")),
    ("2^-1", sympy.Rational(1, 2)),
    ("-x^2", -(x**2)),
    ("sin(pi*x) + ln(e)", sympy.sin(sympy.pi * x) + 1),
    ("atan2(y, x)", sympy.atan2(y, x)),
    ("abs(x) + min(x, y)", sympy.Abs(x) + sympy.Min(x, y)),
    ("(x < 1) & (y >= 0)", sympy.And(x < 1, y >= 0)),
    ("(x < 1) | ~(y > 0)", sympy.Or(x < 1, y <= 0)),
    ("0 < x < 1", sympy.And(sympy.Lt(0, x), sympy.Lt(x, 1))),
    ("Piecewise((1, x < 0), (0, True))", sympy.Piecewise((1, x < 0), (0, True))),
    ("x == 1", sympy.Eq(x, 1)),
])
def test_the_grammar_builds_the_expression(text, expected):
    assert translate(text, "k", NAMES) == expected


def test_unknown_names_are_plain_symbols_for_the_caller_to_name():
    assert translate("E*x", "k", NAMES) == sympy.Symbol("E") * x  # not Euler's number


@pytest.mark.parametrize("text, needle", [
    ("x.real", "attribute access"),
    ("x[0]", "a subscript"),
    ("[t for t in (1, 2)]", "a comprehension"),
    ("(lambda: 1)()", "only the documented functions"),
    ("'x'", "a string"),
    ("[x]", "a list"),
    ("(x, y)", "a tuple"),
    ("{x: 1}", "a mapping"),
    ("x if y else 1", "conditional expression"),
    ("x and y", "'and'/'or'"),
    ("(z := 1)", "an assignment"),
    ("sin(x=1)", "keyword arguments"),
    ("exec('1')", "unknown function 'exec'"),
    ("x(1)", "'x' is not a function"),
    ("sin", "needs arguments"),
    ("x & y", "combine conditions"),
    ("(x < 1) + 1", "a condition used as a number"),
    ("x % 2", "the operator Mod"),
    ("x is y", "the comparison Is"),
    ("Piecewise(1, 2)", "(value, condition) pairs"),
    ("9^9^9", "a power of more than"),
    ("x^2000", "an exponent larger than"),
    ("x^x^x", "a tower of symbolic powers"),
    ("1e999", "out of range"),
    ("x" + "+x" * MAX_CHARS, f"more than {MAX_CHARS}"),
    ("sin(" * 70 + "x" + ")" * 70, "nested deeper"),
    ("", "empty expression"),
    ("x +", "cannot parse"),
])
def test_everything_else_is_refused_naming_the_piece(text, needle):
    with pytest.raises(ExpressionError, match="^k: ") as e:
        translate(text, "k", NAMES)
    assert needle in str(e.value) and len(str(e.value)) < 600

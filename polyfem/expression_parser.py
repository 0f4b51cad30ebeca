"""The expression language of case files: a whitelist over Python's syntax tree.

A case file is data that people share, so an expression in it must never run code. Text
is parsed by :func:`ast.parse` (which only builds a tree, it evaluates nothing) and the tree
is translated node by node into sympy objects; sympy's ``parse_expr`` and ``eval`` are never
called. The grammar:

- numbers (``2``, ``0.5``, ``1e-9``), ``True``/``False``;
- the names given by the caller (variables such as x, y, z and the case's constants) and
  the named constants ``pi`` and ``e``;
- ``+ - * /``, ``^`` and ``**`` (power), unary ``-`` and ``+``;
- comparisons ``< <= > >= == !=`` (chains such as ``0 < x < 1`` are their conjunction),
  ``&`` (and), ``|`` (or), ``~`` (not) — the conditions of ``where``;
- calls of the functions in :data:`FUNCTIONS` with positional arguments; ``Piecewise``
  takes ``(value, condition)`` pairs.

Anything else — attribute access, subscripts, comprehensions, lambdas, strings, lists,
keywords, calls of other names — raises :class:`~polyfem.errors.ExpressionError` naming
the key, the expression and the offending piece. Size is bounded: the text
(:data:`MAX_CHARS`), the tree (:data:`MAX_NODES`, :data:`MAX_DEPTH`) and the magnitude of a
power of numbers (:data:`MAX_DIGITS`, so that ``9^9^9^9`` is refused instead of computed).
"""

from __future__ import annotations

import ast
import math

import sympy

from polyfem.errors import ExpressionError
from polyfem.text import clip

#: the longest expression text accepted (characters)
MAX_CHARS = 4000
#: the most syntax-tree nodes of one expression
MAX_NODES = 2000
#: the deepest nesting of operations
MAX_DEPTH = 60
#: a power of two numbers may have at most this many decimal digits (before or after the point)
MAX_DIGITS = 1000
#: a symbolic base may be raised to at most this (absolute) numeric exponent
MAX_EXPONENT = 1000

_ONE_ARG = ("sin", "cos", "tan", "cot", "sec", "csc", "asin", "acos", "atan", "sinh", "cosh", "tanh", "asinh",
            "acosh", "atanh", "exp", "log", "sqrt", "cbrt", "Abs", "sign", "floor", "ceiling", "Heaviside", "erf",
            "erfc", "Not")
#: the callable names, and the sympy function of each
FUNCTIONS = {**{name: getattr(sympy, name) for name in _ONE_ARG},
             "atan2": sympy.atan2, "root": sympy.root, "Min": sympy.Min, "Max": sympy.Max, "And": sympy.And,
             "Or": sympy.Or, "Eq": sympy.Eq, "Ne": sympy.Ne, "Piecewise": sympy.Piecewise,
             "abs": sympy.Abs, "min": sympy.Min, "max": sympy.Max, "ln": sympy.log}
#: the named constants
CONSTANTS = {"pi": sympy.pi, "e": sympy.E, "True": sympy.true, "False": sympy.false}

_BINARY = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b}
_COMPARE = {ast.Lt: sympy.Lt, ast.LtE: sympy.Le, ast.Gt: sympy.Gt, ast.GtE: sympy.Ge, ast.Eq: sympy.Eq,
            ast.NotEq: sympy.Ne}
_WHAT = {ast.Attribute: "attribute access", ast.Subscript: "a subscript", ast.ListComp: "a comprehension",
         ast.SetComp: "a comprehension", ast.DictComp: "a comprehension", ast.GeneratorExp: "a comprehension",
         ast.Lambda: "a lambda", ast.List: "a list", ast.Tuple: "a tuple", ast.Dict: "a mapping", ast.Set: "a set",
         ast.IfExp: "a conditional expression (use Piecewise)", ast.BoolOp: "'and'/'or' (use & and |)",
         ast.NamedExpr: "an assignment", ast.Starred: "a starred argument", ast.JoinedStr: "a string",
         ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield", ast.Slice: "a slice"}


class _Translator:
    def __init__(self, text: str, original: str, key: str, names: dict):
        self.text, self.original, self.key, self.names = text, original, key, names

    def fail(self, node, why: str):
        piece = ast.get_source_segment(self.text, node) if node is not None else None
        at = f" at {clip(piece)!r}" if piece else ""
        raise ExpressionError(f"{self.key}: {why}{at} in {clip(self.original, 120)!r}")

    def __call__(self, node, depth=0):
        if depth > MAX_DEPTH:
            self.fail(node, f"nested deeper than {MAX_DEPTH} operations")
        t = type(node)
        if t is ast.Constant:
            v = node.value
            if isinstance(v, bool):
                return sympy.true if v else sympy.false
            if isinstance(v, int):
                return sympy.Integer(v)
            if isinstance(v, float):
                if not math.isfinite(v):
                    self.fail(node, "a number out of range")
                # the decimal as written (0.1 stays 0.1 to 15 digits), as sympy's own parser does
                return sympy.Float(repr(v))
            what = "a string" if isinstance(v, str) else f"a {type(v).__name__} literal"
            self.fail(node, f"{what} is not allowed")
        if t is ast.Name:
            if node.id in self.names:
                return self.names[node.id]
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            if node.id in FUNCTIONS:
                self.fail(node, f"the function {node.id!r} needs arguments, e.g. {node.id}(x)")
            # an unknown name is a plain symbol: the caller names it in its message
            return sympy.Symbol(node.id)
        if t is ast.BinOp:
            a, b = self(node.left, depth + 1), self(node.right, depth + 1)
            op = type(node.op)
            if op is ast.Pow:
                return self.power(node, a, b)
            if op in _BINARY:
                self.numbers(node, a, b)
                return _BINARY[op](a, b)
            if op in (ast.BitAnd, ast.BitOr):
                self.conditions(node, a, b)
                return sympy.And(a, b) if op is ast.BitAnd else sympy.Or(a, b)
            self.fail(node, f"the operator {type(node.op).__name__} is not allowed (use + - * / ^ & |)")
        if t is ast.UnaryOp:
            a = self(node.operand, depth + 1)
            if isinstance(node.op, ast.USub):
                self.numbers(node, a)
                return -a
            if isinstance(node.op, ast.UAdd):
                self.numbers(node, a)
                return a
            if isinstance(node.op, (ast.Invert, ast.Not)):
                self.conditions(node, a)
                return sympy.Not(a)
        if t is ast.Compare:
            terms = [self(node.left, depth + 1)] + [self(c, depth + 1) for c in node.comparators]
            self.numbers(node, *terms)
            parts = []
            for op, a, b in zip(node.ops, terms[:-1], terms[1:]):
                if type(op) not in _COMPARE:
                    self.fail(node, f"the comparison {type(op).__name__} is not allowed (use < <= > >= == !=)")
                parts.append(_COMPARE[type(op)](a, b))
            return parts[0] if len(parts) == 1 else sympy.And(*parts)
        if t is ast.Call:
            return self.call(node, depth)
        self.fail(node, f"{_WHAT.get(t, type(node).__name__)} is not allowed")

    def call(self, node, depth):
        if not isinstance(node.func, ast.Name):
            self.fail(node.func, "only the documented functions may be called")
        name = node.func.id
        if name not in FUNCTIONS:
            if name in self.names or name in CONSTANTS:
                self.fail(node, f"{name!r} is not a function")
            raise ExpressionError(f"{self.key}: unknown function {name!r} in {clip(self.original, 120)!r} (functions: "
                                  f"{', '.join(FUNCTIONS)})")
        if node.keywords:
            self.fail(node, f"{name}: keyword arguments are not allowed")
        if name == "Piecewise":
            pairs = []
            for arg in node.args:
                if not isinstance(arg, ast.Tuple) or len(arg.elts) != 2:
                    self.fail(arg, "Piecewise takes (value, condition) pairs")
                pairs.append((self(arg.elts[0], depth + 1), self(arg.elts[1], depth + 1)))
            args = pairs
        else:
            args = [self(a, depth + 1) for a in node.args]
        try:
            return FUNCTIONS[name](*args)
        except (TypeError, ValueError) as exc:
            self.fail(node, f"{name} cannot take these arguments ({clip(str(exc), 100)})")

    def numbers(self, node, *values):
        """Arithmetic and comparisons take numbers, not conditions."""
        for v in values:
            if isinstance(v, sympy.logic.boolalg.Boolean) and not isinstance(v, sympy.Expr):
                self.fail(node, "a condition used as a number (put comparisons in parentheses: (x < 1) & (y > 0))")

    def conditions(self, node, *values):
        for v in values:
            if not isinstance(v, sympy.logic.boolalg.Boolean) or isinstance(v, sympy.Expr):
                self.fail(node, "& | ~ combine conditions in parentheses, e.g. (x < 1) | (y > 0); for a power write ^")

    def power(self, node, base, exponent):
        self.numbers(node, base, exponent)
        if exponent.is_number and exponent.is_finite:
            e = abs(complex(sympy.N(exponent, 20)))
            if base.is_number:
                b = abs(complex(sympy.N(base, 20)))
                digits = abs(e * math.log10(b)) if b > 0 else 0.0
                if digits > MAX_DIGITS:
                    self.fail(node, f"a power of more than 10^{MAX_DIGITS}")
            elif e > MAX_EXPONENT:
                self.fail(node, f"an exponent larger than {MAX_EXPONENT}")
        elif exponent.is_number:
            self.fail(node, "an infinite exponent")
        elif not base.is_number and any(isinstance(a, sympy.Pow) and not a.exp.is_number
                                        for a in sympy.preorder_traversal(exponent)):
            self.fail(node, "a tower of symbolic powers")
        return base**exponent


def translate(text: str, key: str, names: dict) -> sympy.Basic:
    """The sympy expression of ``text`` in the grammar above; ``names`` maps the names it
    may use (variables, constants) to sympy objects. Other names become plain symbols, for
    the caller to report. Raises ExpressionError naming ``key``."""
    if not isinstance(text, str):
        raise ExpressionError(f"{key}: expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_CHARS:
        raise ExpressionError(f"{key}: the expression has {len(text)} characters, more than {MAX_CHARS} "
                              f"({clip(text)!r})")
    if not text.strip():
        raise ExpressionError(f"{key}: empty expression")
    # ^ is power, with power's precedence (Python's ^ binds looser than +); a ^ anywhere
    # else (in a string) is refused with the string
    source = text.strip().replace("^", "**")
    try:
        tree = ast.parse(source, mode="eval")
    except (SyntaxError, ValueError, MemoryError, RecursionError) as exc:
        why = exc.msg if isinstance(exc, SyntaxError) else type(exc).__name__
        raise ExpressionError(f"{key}: cannot parse {clip(text, 120)!r} ({why})") from None
    count = sum(1 for _ in ast.walk(tree))
    if count > MAX_NODES:
        raise ExpressionError(f"{key}: the expression has {count} terms, more than {MAX_NODES} ({clip(text)!r})")
    tr = _Translator(source, text.strip(), key, names)
    try:
        return tr(tree.body)
    except ExpressionError:
        raise
    except (TypeError, ValueError, ZeroDivisionError, OverflowError, RecursionError, AttributeError) as exc:
        raise ExpressionError(f"{key}: cannot evaluate {clip(text, 120)!r} ({type(exc).__name__}: "
                              f"{clip(str(exc), 100)})") from None

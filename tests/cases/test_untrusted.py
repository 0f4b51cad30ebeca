"""Case files are untrusted data: no route from a case file, an override or the command line
reaches Python evaluation (polyfem.expression_parser), and a hostile value is a one-line error
with exit code 2."""

import pytest

from polyfem.cli import main

PAYLOADS = [
    "[x for x in ().__class__.__base__.__subclasses__() if x.__name__ == '_wrap_close'][0]"
    ".__init__.__globals__['system']('touch {marker}')",
    "__import__('os').system('touch {marker}')",
    "(lambda: __import__('os').system('touch {marker}'))()",
    "open('{marker}', 'w')",
    "exp(x).__class__.__init__.__globals__['__builtins__']['exec']('open(\"{marker}\", \"w\")')",
    "Function('system')('touch {marker}')",
    "Symbol('x').subs({{}})",
]

# (route, case text with {p} for the payload, extra command-line arguments)
ROUTES = [
    ("exact", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nexact: \"{p}\"\n", []),
    ("rhs", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nrhs: \"{p}\"\n", []),
    ("where", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nexact: x\n"
              "boundary: {{dirichlet: [{{where: \"{p}\"}}]}}\n", []),
    ("neumann value", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nexact: x\n"
                      "boundary: {{dirichlet: [{{where: 'x < 1e-9'}}], neumann: [{{value: \"{p}\"}}]}}\n", []),
    ("constants", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nconstants: {{a: \"{p}\"}}\nexact: a*x\n", []),
    ("material.E", "problem: elasticity\nmesh: {{generate: quads, n: 2}}\nelement: vr\n"
                   "material: {{E: \"{p}\", nu: 0.3}}\nexact: [x, 0]\n", []),
    ("probe reference", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nexact: x\n"
                        "probes: [{{name: a, at: [0.5, 0.5], reference: \"{p}\"}}]\n", []),
    ("geometry.sources", "problem: geodesics\nmesh: {{generate: sphere, n: 2}}\ngeometry: {{sources: \"{p}\"}}\n", []),
    ("swept exact", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nsweep: {{exact: [x, \"{p}\"]}}\n", []),
    ("--set exact", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nexact: x\n", ["--set", "exact={p}"]),
    ("--set constants", "problem: poisson\nmesh: {{generate: triangles, n: 2}}\nexact: x\n",
     ["--set", "constants.q={p}"]),
]


def _case(tmp_path, text, payload):
    marker = tmp_path / "pwned"
    p = payload.format(marker=marker)
    case = tmp_path / "case.yaml"
    # the payload inside a YAML double-quoted string: escape what YAML would read
    case.write_text(text.format(p=p.replace("\\", "\\\\").replace('"', '\\"')))
    return case, marker, p


@pytest.mark.parametrize("route", ROUTES, ids=[r[0] for r in ROUTES])
@pytest.mark.parametrize("command", ["validate", "run", "info"])
def test_no_route_runs_code(tmp_path, capsys, route, command):
    name, text, extra = route
    if command == "info" and extra:
        pytest.skip("info takes no --set")
    for payload in PAYLOADS:
        case, marker, p = _case(tmp_path, text, payload)
        args = [a.format(p=p) for a in extra]
        argv = [command, str(case)] + (["-o", str(tmp_path / "out")] if command == "run" else []) + args
        code = main(["-q"] + argv)
        err = capsys.readouterr().err
        assert not marker.exists(), f"{name}: {payload} ran code"
        assert code == 2, (name, payload, err)
        lines = [ln for ln in err.splitlines() if ln.startswith("polyfem: error")]
        assert lines and "Traceback" not in err, err
        assert all(len(ln) < 600 for ln in lines), err


@pytest.mark.parametrize("expr, needle", [
    ("[x, y]", "a list is not allowed"),
    ("x.real", "attribute access is not allowed"),
    ("exp(x)[0]", "a subscript is not allowed"),
    ("'x'", "a string is not allowed"),
    ("x if y > 0 else 1", "conditional expression"),
    ("sin(x=1)", "keyword arguments"),
    ("9^9^9^9", "a power of more than"),
    ("x^x^x", "a tower of symbolic powers"),
    ("x^100000", "an exponent larger than"),
    ("(10^999)^2", "a power of more than"),
    ("x" + "+x" * 2500, "more than 4000"),
    ("x < 1", "is a condition where a value is expected"),
    ("getattr(x, 'y')", "unknown function 'getattr'"),
    ("x; y", "cannot parse"),
    ("x\x00", "cannot parse"),
    ("1e400", "out of range"),
])
def test_expression_language_refuses(tmp_path, capsys, expr, needle):
    case = tmp_path / "case.yaml"
    case.write_text("problem: poisson\nmesh: {generate: triangles, n: 2}\nexact: " + repr(expr).replace("\\x00", "\\0")
                    .replace("'", '"', 1)[:-1] + '"\n' if "'" not in expr else
                    "problem: poisson\nmesh: {generate: triangles, n: 2}\nexact: \"" + expr + "\"\n")
    assert main(["validate", str(case)]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "exact" in err, err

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


B = "problem: poisson\nmesh: {generate: triangles, n: 2}\nexact: x*y\n"
EL = "problem: elasticity\nmesh: {generate: quads, n: 2}\nelement: vr\nexact: [x, 0]\n"

# (name, case text, needle): each refused by validate and by run with one line and exit 2
HOSTILE = [
    ("inf box", "problem: poisson\nmesh: {generate: quads, n: 2, domain: {box: [[0, 0], [.inf, 1]]}}\nelement: vr\n"
                "exact: x\n", "must be a finite number"),
    ("nan box", "problem: poisson\nmesh: {generate: quads, n: 2, domain: {box: [[0, 0], [.nan, 1]]}}\nelement: vr\n"
                "exact: x\n", "must be a finite number"),
    ("list exact", "problem: poisson\nmesh: {generate: triangles, n: 2}\nexact: '[x, y]'\n", "a list is not allowed"),
    ("condition as exact", "problem: poisson\nmesh: {generate: triangles, n: 2}\nexact: 'x < 1'\n",
     "is a condition where a value is expected"),
    ("value as where", B + "boundary: {dirichlet: [{where: 'x + 1'}]}\n", "is not a condition"),
    ("numeric sweep key", B + "sweep: {3: [1, 2]}\n", "is not a case key"),
    ("negative seed", "problem: poisson\nmesh: {generate: voronoi, n: 2, seed: -5}\nelement: vr\nexact: x\n", "seed"),
    ("huge seed", "problem: poisson\nmesh: {generate: voronoi, n: 2, seed: 100000000000000000000000}\nelement: vr\n"
                  "exact: x\n", "seed"),
    ("probe reference 0", B + "probes: [{name: a, at: [0.5, 0.5], reference: 0}]\n", "must not be 0"),
    ("probe reference expr 0", B + "constants: {r: 0}\nprobes: [{name: a, at: [0.5, 0.5], reference: 'r*2'}]\n",
     "must not be 0"),
    ("vector reference on a scalar", B + "probes: [{name: a, at: [0.5, 0.5], reference: [1, 2, 3]}]\n",
     "scalar field"),
    ("3 components on 2D", EL + "material: {E: 1, nu: 0.3}\nprobes: [{name: a, at: [0.5, 0.5], reference: [1, 2, 3]}]\n",
     "has 2 components"),
    ("name with folder", B + "name: ../../escaped\n", "not a plain file name"),
    ("absolute name", B + "name: /tmp/escaped\n", "not a plain file name"),
    ("dot name", B + "name: ..\n", "not a plain file name"),
    ("n 1e8", "problem: poisson\nmesh: {generate: triangles, n: 100000000}\nexact: x\n", "mesh.n"),
    ("n 1e26", "problem: poisson\nmesh: {generate: triangles, n: 100000000000000000000000000}\nexact: x\n", "mesh.n"),
    ("start level 40", "problem: poisson\nmesh: {generate: triangles, n: 2, start_level: 40}\nexact: x\n", "start_level"),
    ("a long box", "problem: poisson\nmesh: {generate: quads, n: 2, domain: {box: [[0, 0], [1e8, 1]]}}\nelement: vr\n"
                   "exact: x\n", "would have about 4e+08 cells"),
    ("levels 12", "problem: poisson\nmesh: {generate: triangles, n: 8, levels: 12}\nexact: x\n", "level triangles_"),
    ("a billion Voronoi cells", "problem: poisson\nmesh: {generate: voronoi, cells: 1000000000}\nelement: vr\nexact: x\n",
     "more than the"),
    ("fine tetrahedralize", "problem: poisson\nmesh: {generate: sphere_triangles, n: 2, tetrahedralize: "
                            "{edge_length: 1e-6}}\nexact: x\n", "larger tetrahedralize.edge_length"),
    ("lloyd 1e9", "problem: poisson\nmesh: {generate: voronoi, n: 2, lloyd: 1000000000}\nelement: vr\nexact: x\n",
     "lloyd"),
    ("smoothing steps 1e9", "problem: smoothing\nmesh: {generate: sphere_triangles, n: 2}\n"
                            "geometry: {t: 0.001, steps: 1000000000}\n", "geometry.steps"),
    ("max insertions", "problem: geodesics\nmesh: {generate: sphere_triangles, n: 2}\n"
                       "element: {name: idt, refine: true, max_insertions: 1000000000000}\ngeometry: {sources: 'z > 0.9'}\n",
     "max_insertions"),
    ("sweep of 1e12", B + "sweep: {" + ", ".join(f"constants.c{i}: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]" for i in range(12))
     + "}\n", "combinations, more than"),
    ("tower", "problem: poisson\nmesh: {generate: triangles, n: 2}\nexact: '9^9^9^9'\n", "a power of more than"),
    ("lambda nan", EL + "material: {lambda: .nan, mu: 1}\n", "lambda: must be a finite number"),
    ("lambda -5", EL + "material: {lambda: -5, mu: 1}\n", "positive bulk modulus"),
    ("E inf", EL + "material: {E: .inf, nu: 0.3}\n", "E: must be a finite number"),
    ("E of a huge power", EL + "material: {E: '10^999*10^999', nu: 0.3}\n", "not a finite real number"),
    ("tol nan", B + "solver: {tol: .nan}\n", "solver.tol"),
    ("NaN view", B + "output: {view: [.nan, 0, 1]}\n", "must be a finite number"),
    ("NaN move", "problem: editing\nmesh: {generate: sphere_triangles, n: 2}\n"
                 "geometry: {anchors: 'z < -0.5', handles: 'z > 0.9', move: [.nan, 0, 0]}\n", "must be a finite number"),
    ("misspelt element in a sweep", B + "sweep: {element: [p1, vrr]}\n", "sweep combination element=vrr"),
    ("output in /proc", B + "output: {dir: /proc/polyfem}\n", "holds no user files"),
    ("output is /dev/null", B + "output: {dir: /dev/null}\n", "holds no user files"),
    ("output is the case", B + "output: {dir: case.yaml}\n", "is the case file itself"),
    ("mesh file in /proc", "problem: poisson\nmesh: {file: /proc/self/environ.obj}\nexact: x\n", "holds no mesh files"),
    ("alias bomb", "x0: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"x{i}: &{c} [" + ", ".join([f"*{p}"] * 9) + "]\n" for i, (p, c) in enumerate(zip("abcdefgh", "bcdefghi"), 1))
     + B, "once its aliases (*name) are expanded"),
    ("repeated key", B + "problem: eigen\n", "the key 'problem' is given twice (first on line 1)"),
    ("deep nesting", B + "description: " + "[" * 20000 + "]" * 20000 + "\n", "nested too deeply"),
    ("boolean exact", "problem: poisson\nmesh: {generate: triangles, n: 2}\nexact: true\n", "exact: expected"),
    ("a thousand constants", B + "constants: {" + ", ".join(f"c{i}: 1" for i in range(1001)) + "}\n",
     "more than 1000"),
]


@pytest.mark.parametrize("name, text, needle", HOSTILE, ids=[h[0] for h in HOSTILE])
def test_hostile_values_are_refused_alike_by_validate_and_run(tmp_path, capsys, name, text, needle):
    case = tmp_path / "case.yaml"
    case.write_text(text)
    for command in ("validate", "run"):
        argv = ["-q", command, str(case)] + (["-o", str(tmp_path / "out")] if command == "run" and "output" not in text
                                              else [])
        assert main(argv) == 2, (command, capsys.readouterr().err)
        err = capsys.readouterr().err
        assert needle in err, (command, err)
        assert err.count("\n") == 1 and len(err) < 600 and "Traceback" not in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_an_undecodable_case_file(tmp_path, capsys):
    case = tmp_path / "case.yaml"
    case.write_bytes(b"problem: poisson\nname: \xff\xfe\n")
    for command in ("validate", "run", "info"):
        assert main(["-q", command, str(case)]) == 2
        err = capsys.readouterr().err
        assert "cannot read the case file (UnicodeDecodeError" in err and err.count("\n") == 1


@pytest.mark.parametrize("argv, needle", [
    (["-j", "99999999999999999999"], "jobs: at most"),
    (["-j", "0"], "jobs: a positive number"),
    (["--max-memory", "lots"], "is not a memory size"),
    (["--max-memory", "1M"], "more than the 0.000977 GB allowed"),
    (["--set", "name=../x"], "not a plain file name"),
    (["--set", "mesh.n=1e26"], "mesh.n"),
    (["--set", "exact=__import__('os')"], "unknown function '__import__'"),
])
def test_hostile_command_lines(tmp_path, capsys, argv, needle):
    case = tmp_path / "case.yaml"
    case.write_text(B + ("sweep: {element: [p1, vr]}\n" if "-j" in argv else ""))
    assert main(["-q", "run", str(case), "-o", str(tmp_path / "out")] + argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1, err


def test_a_vector_probe_still_takes_one_number_as_its_reference():
    from polyfem.cases.schema import parse_case

    c = parse_case({"problem": "elasticity", "mesh": {"generate": "quads"}, "element": "vr",
                    "material": {"E": 1, "nu": 0.3}, "exact": ["x", "0"],
                    "probes": [{"name": "t", "at": [0.5, 0.5], "reference": 2}]})
    assert c.probes[0].reference == 2.0

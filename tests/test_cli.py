import json
import subprocess
import sys

import pytest

import polyfem
from polyfem.cli import main
from polyfem.mesh.generate import hex_cube
from polyfem.mesh.io import write_mesh

CASE = """problem: poisson
name: tiny
mesh: {generate: triangles, n: 2, levels: 3}
exact: "sin(x) + y*y"
"""


def test_run_prints_a_convergence_table(tmp_path, capsys):
    c = tmp_path / "tiny.yaml"
    c.write_text(CASE)
    assert main(["run", str(c), "-o", str(tmp_path / "o"), "-q"]) == 0
    out = capsys.readouterr().out
    assert "rmse" in out and "rate" in out and "triangles_2" in out
    data = json.loads((tmp_path / "o" / "results.json").read_text())
    assert len(data["levels"]) == 3 and len(data["rates"]["rmse"]) == 3
    assert (tmp_path / "o" / "tiny_solution.png").stat().st_size > 1000


def test_validate_and_info(tmp_path, capsys):
    c = tmp_path / "tiny.yaml"
    c.write_text(CASE)
    assert main(["validate", str(c)]) == 0
    write_mesh(tmp_path / "h.vtu", hex_cube(2))
    assert main(["info", str(tmp_path / "h.vtu")]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "hexahedron" in out
    assert main(["info", "--json", str(tmp_path / "h.vtu")]) == 0
    assert json.loads(capsys.readouterr().out)["cells"] == 8


@pytest.mark.parametrize(
    "text, needle",
    [("problem: poisson\nmesh: {generate: triangles}\nelemnt: p1\n", "did you mean 'element'"),
     ("problem: poisson\nmesh: {file: missing.obj}\n", "missing.obj"),
     # sympy would read E as Euler's number and I as the imaginary unit
     ("problem: poisson\nmesh: {generate: quads}\nexact: 'E*x + I'\n", "exact: unknown symbol 'E'"),
     ("problem: poisson\nmesh: {generate: quads}\nconstants: {a: 'b'}\nexact: 'a*x'\n", "constants.a: unknown symbol 'b'"),
     ("problem: elasticity\nmesh: {generate: hexes}\nmaterial: {E: 1, nu: 0.3, plane: stress}\n",
      "material.plane: stress applies to 2D meshes")],
)
def test_bad_input_exits_nonzero_without_traceback(tmp_path, text, needle):
    c = tmp_path / "bad.yaml"
    c.write_text(text)
    p = subprocess.run([sys.executable, "-m", "polyfem", "run", str(c), "-q", "-o", str(tmp_path)],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert needle in p.stderr and "Traceback" not in p.stderr
    if "missing.obj" not in text:  # validate rejects what run rejects
        v = subprocess.run([sys.executable, "-m", "polyfem", "validate", str(c)], capture_output=True, text=True)
        assert v.returncode == 2 and needle in v.stderr


def test_broken_mesh_info(tmp_path):
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
    p = subprocess.run([sys.executable, "-m", "polyfem", "info", str(bad)], capture_output=True, text=True)
    assert p.returncode == 2 and "bad.obj" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([sys.executable, "-m", "polyfem", "--debug", "info", str(bad)], capture_output=True, text=True)
    assert "Traceback" in p.stderr


def test_validate_locates_probes_in_file_meshes(tmp_path):
    from polyfem.mesh.generate import quad_square

    write_mesh(tmp_path / "q.obj", quad_square(3))
    c = tmp_path / "p.yaml"
    c.write_text("problem: poisson\nmesh: {file: q.obj}\nelement: vr\nexact: x\n"
                 "probes: [{name: inside, at: [0.5, 0.5]}, {name: outside, at: [1.5, 0.5]}]\n")
    for cmd in ("validate", "run"):
        p = subprocess.run([sys.executable, "-m", "polyfem", cmd, str(c), *(["-q", "-o", str(tmp_path)] if cmd == "run" else [])],
                           capture_output=True, text=True)
        assert p.returncode == 2 and "probes[1] (outside)" in p.stderr and "outside the mesh" in p.stderr, p.stderr


def _broken_corpus(tmp_path):
    """(name, case text) of the broken inputs that `validate` once called valid, with the
    files they need (issue: validate must reject whatever run rejects)."""
    from polyfem.mesh.generate import generate

    write_mesh(tmp_path / "sphere.obj", generate("sphere_triangles", 0))
    write_mesh(tmp_path / "cube.vtu", hex_cube(2))
    (tmp_path / "truncated.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4")
    (tmp_path / "range.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n")
    (tmp_path / "empty.obj").write_text("")
    return [
        ("truncated OBJ", "problem: poisson\nmesh: {file: truncated.obj}\nexact: x\n", "truncated.obj:6"),
        ("OBJ index out of range", "problem: poisson\nmesh: {file: range.obj}\nexact: x\n", "range.obj:4: vertex index 7"),
        ("empty OBJ", "problem: poisson\nmesh: {file: empty.obj}\nexact: x\n", "the file has no faces"),
        ("elasticity on a surface", "problem: elasticity\nmesh: {file: sphere.obj}\nmaterial: {E: 1, nu: 0.3}\n"
         "boundary: {dirichlet: none, constraint: mean}\nbody_force: [x, 0, 0]\n", "not a surface"),
        ("elasticity with aw11", "problem: elasticity\nmesh: {generate: quads}\nelement: aw11\n"
         "material: {E: 1, nu: 0.3}\nexact: [x, 0]\n", "aw11"),
        ("aw11 on a volume", "problem: poisson\nmesh: {file: cube.vtu}\nelement: aw11\nexact: x\n", "aw11"),
        ("diamond trace on a volume", "problem: poisson\nmesh: {file: cube.vtu}\n"
         "element: {name: diamond, virtual_vertex: trace}\nexact: x\n", "trace"),
        ("exact on a sphere without surface", "problem: poisson\nmesh: {file: sphere.obj}\nexact: x*y\n"
         "boundary: {dirichlet: none, constraint: mean}\n", "surface"),
    ]


def test_validate_agrees_with_run_on_broken_inputs(tmp_path):
    for name, text, needle in _broken_corpus(tmp_path):
        c = tmp_path / "case.yaml"
        c.write_text(text)
        r = subprocess.run([sys.executable, "-m", "polyfem", "run", str(c), "-q", "-o", str(tmp_path / "o")],
                           capture_output=True, text=True)
        v = subprocess.run([sys.executable, "-m", "polyfem", "validate", str(c)], capture_output=True, text=True)
        assert r.returncode == 2 and v.returncode == 2, (name, r.stderr, v.stderr)
        assert "Traceback" not in r.stderr + v.stderr, name
        assert needle in r.stderr and needle in v.stderr, (name, r.stderr, v.stderr)
        last = lambda s: s.strip().splitlines()[-1]  # noqa: E731 the error line (warnings come before)
        assert last(r.stderr) == last(v.stderr), name


def test_version_and_debug_anywhere(tmp_path, capsys):
    assert main(["--version"]) == 0 and capsys.readouterr().out.startswith("polyfem 0.")
    with pytest.raises(SystemExit) as e:  # after a global option too, through argparse
        main(["-q", "--version"])
    assert e.value.code == 0 and capsys.readouterr().out.startswith("polyfem 0.")
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
    p = subprocess.run([sys.executable, "-m", "polyfem", "info", str(bad), "--debug"], capture_output=True, text=True)
    assert "Traceback" in p.stderr and "bad.obj:3: vertex index 3 is out of range" in p.stderr


def test_version_loads_neither_numpy_nor_the_commands():
    """Start-up: ``polyfem --version`` answers from the package's ``__init__`` and
    ``polyfem.cli``; ``import polyfem`` loads the element and solver modules only when one
    of its names is used."""
    code = ("import sys; from polyfem.cli import main; main(['--version']); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('numpy', 'scipy', 'meshio', 'pydantic', 'sympy') "
            "or m in ('polyfem.commands', 'polyfem.elements', 'polyfem.mesh')))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert p.stdout.splitlines() == [f"polyfem {polyfem.__version__}", "[]"]
    code = "import sys, polyfem; polyfem.Mesh; print('polyfem.elements' in sys.modules, 'polyfem.mesh' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert p.stdout.split() == ["False", "True"]


def test_validate_loads_only_what_the_case_uses(tmp_path):
    """Start-up: ``polyfem validate`` of a P1 Poisson case on generated tetrahedra loads
    the P1 element, the Poisson problem and the generator, not the other element families,
    problem types, file formats, report writers, geometry processing or the solvers
    (``scripts/bench_startup.py`` times it)."""
    case = tmp_path / "p1.yaml"
    case.write_text("problem: poisson\nmesh: {generate: tets, n: 2}\nelement: p1\nexact: x*y + z\n"
                    "boundary: {dirichlet: all}\n")
    code = ("import sys, io, contextlib; from polyfem.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    assert main(['validate', {str(case)!r}]) == 0\n"
            "print(' '.join(sorted(m for m in sys.modules if m.startswith(('polyfem', 'scipy.spatial', 'meshio', "
            "'matplotlib', 'pyvista', 'h5py', 'pyamg', 'multiprocessing', 'urllib.request')))))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-800:]
    loaded = set(p.stdout.split())
    assert {"polyfem.elements.p1", "polyfem.problems.poisson", "polyfem.mesh.generate.cube"} <= loaded
    unwanted = {"polyfem.elements.vr_polyhedron", "polyfem.elements.vr2_polyhedron", "polyfem.elements.diamond_polygon",
                "polyfem.elements.harmonic_polyhedron", "polyfem.elements.tufted", "polyfem.problems.elasticity",
                "polyfem.problems.eigen", "polyfem.problems.distributed", "polyfem.mixed", "polyfem.mesh.io",
                "polyfem.mesh.xdmf", "polyfem.report", "polyfem.results", "polyfem.cases.runner",
                "polyfem.geometry.curvature", "polyfem.geometry.point_cloud", "polyfem.solvers", "scipy.spatial",
                "meshio", "matplotlib", "pyvista", "h5py", "pyamg", "multiprocessing", "urllib.request"}
    assert not loaded & unwanted, sorted(loaded & unwanted)


def test_a_case_without_expressions_does_not_load_sympy(tmp_path):
    case = tmp_path / "eigen.yaml"
    case.write_text("problem: eigen\nmesh: {generate: triangles}\nelement: p1\nn_eigen: 4\n")
    code = ("import sys, io, contextlib; from polyfem.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    assert main(['validate', {str(case)!r}]) == 0\n"
            "print('sympy' in sys.modules, 'polyfem.expressions' in sys.modules)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-800:]
    assert p.stdout.split() == ["False", "False"]


def test_all_zero_data_warns_in_run_validate_and_results(tmp_path):
    c = tmp_path / "zero.yaml"
    c.write_text("problem: poisson\nmesh: {generate: triangles, levels: 2}\n")
    for cmd in ("validate", "run"):
        p = subprocess.run([sys.executable, "-m", "polyfem", cmd, str(c), *(["-q", "-o", str(tmp_path / "o")] if cmd == "run" else [])],
                           capture_output=True, text=True)
        assert p.returncode == 0 and p.stderr.count("data are all zero") == 1, (cmd, p.stderr)
    data = json.loads((tmp_path / "o" / "results.json").read_text())
    assert len(data["warnings"]) == 1 and "the solution is u = 0" in data["warnings"][0]


def test_info_on_a_case_and_the_generator_name_hint(tmp_path, capsys):
    c = tmp_path / "tiny.yaml"
    c.write_text(CASE)
    assert main(["info", str(c)]) == 0
    out = capsys.readouterr().out
    assert "3 level(s)" in out and out.count("triangles_") == 3 and "face degrees {3:" in out
    assert main(["info", "--json", str(c)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 3 and all(r["level"].startswith("triangles_") and r["vertices"] > 0 for r in rows)
    assert rows[0]["vertices"] < rows[1]["vertices"] < rows[2]["vertices"]
    c.write_text("problem: poisson\nmesh: {generate: voronoi_square}\nexact: x\n")
    assert main(["validate", str(c)]) == 2
    assert "voronoi_square is the Python generator of family 'voronoi'" in capsys.readouterr().err


def test_several_cases_in_one_call(tmp_path, capsys):
    a, b, bad = tmp_path / "a.yaml", tmp_path / "b.yaml", tmp_path / "bad.yaml"
    a.write_text(CASE)
    b.write_text(CASE.replace("name: tiny", "name: other").replace("levels: 3", "levels: 2"))
    bad.write_text("problem: poisson\nmesh: {generate: triangles}\nelemnt: p1\n")
    assert main(["validate", str(a), str(b)]) == 0
    assert main(["run", str(a), str(b), "-q", "-o", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "tiny" / "results.json").is_file() and (tmp_path / "o" / "other" / "results.json").is_file()
    capsys.readouterr()
    assert main(["validate", str(a), str(bad), str(b)]) == 2  # the bad one reported, the others checked
    cap = capsys.readouterr()
    assert "did you mean 'element'" in cap.err and cap.out.count("valid") == 2
    # a problem found after the schema (here: a level's mesh) names its case too
    nope = tmp_path / "nope.yaml"
    nope.write_text("problem: poisson\nmesh: {generate: voronoi}\nelement: p1\n")  # p1 needs triangles
    assert main(["validate", str(a), str(nope)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"polyfem: error: {nope}: voronoi_0: element 'p1' needs a triangle")


def test_quiet_and_verbose_anywhere(tmp_path, capsys):
    c = tmp_path / "zero.yaml"
    c.write_text("problem: poisson\nmesh: {generate: triangles, levels: 1}\n")  # warns: all data zero
    assert main(["-q", "run", str(c), "-o", str(tmp_path / "o")]) == 0  # -q before the subcommand too
    assert "data are all zero" in capsys.readouterr().err
    assert json.loads((tmp_path / "o" / "results.json").read_text())["warnings"]
    assert main(["run", str(c), "-o", str(tmp_path / "o"), "--verbose"]) == 2  # the folder holds that run
    assert "holds the files of an earlier run" in capsys.readouterr().err
    assert main(["run", str(c), "-o", str(tmp_path / "o"), "--verbose", "--overwrite"]) == 0
    cap = capsys.readouterr()
    assert "triangles_0: solver" in cap.out and "UserWarning" in cap.err
    with pytest.raises(SystemExit):
        main(["-q", "-v", "run", str(c)])


def test_run_a_sweep_on_two_processes(tmp_path, capsys):
    c = tmp_path / "sweep.yaml"
    c.write_text(CASE + "sweep: {mesh.generate: [triangles, quads, irregular_triangles]}\n")
    assert main(["run", str(c), "-o", str(tmp_path / "o"), "-q", "--jobs", "2"]) == 1  # one combination fails
    captured = capsys.readouterr()
    assert "3 combination(s), 2 solved" in captured.out
    assert "sweep combination mesh.generate=quads" in captured.err and "triangle mesh" in captured.err
    assert (tmp_path / "o" / "sweep.csv").read_text().count("\n") >= 2 * 3
    p = subprocess.run([sys.executable, "-m", "polyfem", "run", str(c), "-q", "--executor", "dask:x"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "is not dask:HOST:PORT" in p.stderr and "Traceback" not in p.stderr

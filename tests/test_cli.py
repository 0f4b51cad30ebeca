import json
import subprocess
import sys

import pytest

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

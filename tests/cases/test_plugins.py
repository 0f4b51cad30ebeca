"""Problem types and element families from outside polyfem: the plug-in package of
tests/plugin/ (the worked example of docs/extending.md) installed with pip into a folder,
found through its entry points in a fresh process; and the registry itself."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydantic import Field

import polyfem
from polyfem.cases import parse_case
from polyfem.cases.problem_types import ProblemType, problem_types, register_problem, unregister_problem
from polyfem.errors import CaseError
from polyfem.results import LevelResult

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "tests" / "plugin"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The plug-in package installed (pip, no dependencies) into a folder of its own."""
    target = tmp_path_factory.mktemp("site")
    pip = [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(PLUGIN)]
    proc = subprocess.run(pip, capture_output=True, text=True)
    if proc.returncode:  # no package index: build with the setuptools of this environment
        proc = subprocess.run(pip + ["--no-build-isolation"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert list(target.glob("polyfem_reaction-*.dist-info/entry_points.txt"))
    return target


def polyfem_cli(site, *args, cwd):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), str(ROOT)]))
    return subprocess.run([sys.executable, "-m", "polyfem", *args], capture_output=True, text=True, cwd=cwd, env=env)


def test_installed_plugin_runs_its_case(installed, tmp_path):
    out = tmp_path / "out"
    proc = polyfem_cli(installed, "-q", "run", str(PLUGIN / "reaction.yaml"), "-o", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "results.json").read_text())
    assert data["problem"] == "reaction" and data["element"] == "p1_copy" and data["status"] == "complete"
    rmse = [lv["errors"]["rmse"] for lv in data["levels"]]
    rates = np.log2(np.array(rmse[:-1]) / rmse[1:])
    assert len(rmse) == 3 and rates[-1] == pytest.approx(2.0, abs=0.25)  # P1 nodal error, O(h²)
    vtus = sorted(out.glob("*.vtu"))
    assert len(vtus) == 3
    import meshio

    m = meshio.read(vtus[-1])
    assert {"solution", "exact", "error", "reaction"} <= set(m.point_data)
    assert np.allclose(m.point_data["reaction"], 10 * m.point_data["solution"])
    assert np.abs(m.point_data["error"]).max() < 1e-3


def test_installed_plugin_is_listed_and_validated(installed, tmp_path):
    proc = polyfem_cli(installed, "list", "problems", cwd=tmp_path)
    assert proc.returncode == 0 and "`reaction`" in proc.stdout and "`c`" in proc.stdout
    proc = polyfem_cli(installed, "list", "elements", cwd=tmp_path)
    assert "`p1_copy`" in proc.stdout
    assert "reaction" in polyfem_cli(installed, "--help", cwd=tmp_path).stdout
    case = (PLUGIN / "reaction.yaml").read_text()
    # the type's own check, in validate as in run: one line naming the key
    (tmp_path / "big.yaml").write_text(case.replace("c: 10", "c: 1.0e7"))
    for cmd in ("validate", "run"):
        proc = polyfem_cli(installed, "-q", cmd, "big.yaml", cwd=tmp_path)
        assert proc.returncode == 2
        assert re.fullmatch(r"polyfem: error: big\.yaml: c: 10000000.0 makes the mass dominate; give c <= 1e6\n",
                            proc.stderr), proc.stderr
    # a misspelt key names the plug-in's keys
    (tmp_path / "typo.yaml").write_text(case.replace("c: 10", "cc: 10"))
    proc = polyfem_cli(installed, "validate", "typo.yaml", cwd=tmp_path)
    assert proc.returncode == 2 and "cc: unknown key; did you mean 'c'?" in proc.stderr
    # a key of another problem type is refused naming both
    (tmp_path / "foreign.yaml").write_text(case + "material: {E: 1, nu: 0.3}\n")
    proc = polyfem_cli(installed, "validate", "foreign.yaml", cwd=tmp_path)
    assert "material does not apply to problem reaction (a key of elasticity; reaction takes exact, c)" in proc.stderr


def test_plugin_element_is_p1(installed, tmp_path):
    code = ("import polyfem, numpy as np\nfrom polyfem.mesh.generate import voronoi_square\n"
            "from polyfem.mesh.generate import generate\nm = generate('irregular_triangles', 1)\n"
            "print(abs(polyfem.stiffness(m, 'p1_copy') - polyfem.stiffness(m, 'p1')).max())")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(installed), str(ROOT)]))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout) == 0.0


def test_a_broken_plugin_is_a_warning(tmp_path):
    """An entry point that does not import: said once, every built-in still works."""
    dist = tmp_path / "broken_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[polyfem.problems]\nbroken = no_such_module:Thing\n"
                                           "[polyfem.elements]\nbroken_el = no_such_module:El\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(ROOT)]))
    proc = subprocess.run([sys.executable, "-m", "polyfem", "list", "problems"], capture_output=True, text=True,
                          env=env, cwd=tmp_path)
    assert proc.returncode == 0 and "`poisson`" in proc.stdout
    assert "problem plug-in 'broken' (no_such_module:Thing) failed to load: ModuleNotFoundError" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "polyfem", "list", "elements"], capture_output=True, text=True,
                          env=env, cwd=tmp_path)
    assert proc.returncode == 0 and "element plug-in 'broken_el'" in proc.stderr


class Scaled(ProblemType):
    """A toy problem type: u = s · (x + y) at the vertices, no solve; tests the registry and
    the runner without a package."""

    name = "toy_scaled"
    summary = "u = s (x + y) at the vertices"
    keys = {"s": (float, Field(1.0, gt=0))}

    def check(self, case):
        if case.s == 13:
            raise ValueError("s: 13 is unlucky")

    def solve(self, case, problem, element, level):
        mesh = level.mesh
        u = case.s * mesh.points[:, :2].sum(axis=1)
        return LevelResult(label=level.label, mesh=mesh, n_dofs=mesh.n_vertices, h=mesh.mean_edge_length, u=u,
                           dof_positions=mesh.points, errors={"max": float(np.abs(u).max())},
                           timings={"mesh": level.t_mesh}, vertex_dofs=np.arange(mesh.n_vertices))


@pytest.fixture
def toy():
    register_problem(Scaled)
    yield
    unregister_problem("toy_scaled")


def test_registered_problem_runs_through_the_runner(toy):
    r = polyfem.run({"problem": "toy_scaled", "s": 2.0, "mesh": {"generate": "quads", "n": 2, "levels": 2}},
                    write=False)
    assert [lv.errors["max"] for lv in r.levels] == [4.0, 4.0]
    assert r.levels[1].point_fields()["solution"].max() == 4.0
    with pytest.raises(CaseError, match=r"^s: 13 is unlucky$"):
        parse_case({"problem": "toy_scaled", "s": 13, "mesh": {"generate": "quads"}})
    with pytest.raises(CaseError, match=r"rhs does not apply to problem toy_scaled \(a key of poisson; toy_scaled "
                                        r"takes s\)"):
        parse_case({"problem": "toy_scaled", "rhs": "1", "mesh": {"generate": "quads"}})
    with pytest.raises(CaseError, match="solver.method: petsc solves poisson, elasticity, eigen, not problem "
                                        "toy_scaled"):
        parse_case({"problem": "toy_scaled", "solver": {"method": "petsc"}, "mesh": {"generate": "quads"}})


def test_registry_refuses_what_would_break_the_schema():
    class Clash(ProblemType):
        name = "poisson"

    with pytest.raises(CaseError, match="problem 'poisson' is registered already"):
        register_problem(Clash)

    for keys, message in [({"mesh": (int, 1)}, "key 'mesh' is one of the shared keys"),
                          ({"raw": "not a field definition"}, "its keys are not a valid schema fragment")]:
        bad = type("Bad", (ProblemType,), {"name": "toy_bad", "keys": keys})
        register_problem(bad)
        try:
            with pytest.raises(CaseError, match=f"problem type 'toy_bad': .*{message}"):
                parse_case({"problem": "toy_bad", "mesh": {"generate": "quads"}})
        finally:
            unregister_problem("toy_bad")
    with pytest.raises(CaseError, match="is not a polyfem ProblemType"):
        register_problem(object)
    assert list(problem_types())[:3] == ["poisson", "elasticity", "eigen"]


def test_unknown_problem_names_the_registered_ones():
    with pytest.raises(CaseError, match=r"problem: must be 'poisson', .* or 'log_map', got 'poison'; "
                                        r"did you mean 'poisson'\?"):
        parse_case({"problem": "poison", "mesh": {"generate": "quads"}})


def test_docs_example_is_the_plugin_package():
    """docs/extending.md shows the files of tests/plugin/ verbatim."""
    text = (ROOT / "docs" / "extending.md").read_text()
    blocks = re.findall(r"```\w+\n# (\S+)\n(.*?)```", text, flags=re.S)
    shown = {path: body for path, body in blocks}
    assert set(shown) == {"polyfem_reaction/problem.py", "polyfem_reaction/element.py", "pyproject.toml",
                          "reaction.yaml"}
    for path, body in shown.items():
        assert body == (PLUGIN / path).read_text(), path

"""scripts/bench_scaling.py, bench_direct.py and bench_startup.py: their measurements on small sizes."""

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import scipy.sparse as sp

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def load(name):
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_scaling_child_reports_every_phase_and_its_peak():
    out = subprocess.run([sys.executable, str(SCRIPTS / "bench_scaling.py"), "--child", "vr", "300"],  # solver: auto
                         capture_output=True, text=True, check=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    assert r["mesh_cells"] == 300 and r["dofs"] == r["vertices"]
    assert all(r[k] >= 0 for k in ("generate", "assembly", "solve", "write", "run")) and 0.05 < r["peak_gb"] < 4
    assert r["l2"] < 1e-2


def test_a_scaling_child_runs_the_solver_asked_for():
    out = subprocess.run([sys.executable, str(SCRIPTS / "bench_scaling.py"), "--child", "vr2", "200", "amg"],
                         capture_output=True, text=True, check=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    assert r["solver"] == "amg" and r["iterations"] > 0 and r["l2"] < 1e-3


def test_a_scaling_child_keeps_its_cache_in_memory_when_asked():
    out = subprocess.run([sys.executable, str(SCRIPTS / "bench_scaling.py"), "--child", "vr2+memory", "200", "amg"],
                         capture_output=True, text=True, check=True).stdout
    r = json.loads(out.strip().splitlines()[-1])
    assert r["kind"] == "vr2+memory" and r["solver"] == "amg" and r["l2"] < 1e-3


def test_every_installed_direct_solver_solves_the_same_system():
    bench = load("bench_direct")
    n = 200
    A = sp.diags([-np.ones(n - 1), 2.01 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1], format="csr")
    x0 = np.linspace(0, 1, n) ** 2
    for name, factor in bench.SOLVERS.items():
        if bench.available(name):
            assert np.allclose(factor(A)(A @ x0), x0, atol=1e-10), name


def test_the_startup_benchmark_times_each_command_against_the_floor():
    bench = load("bench_startup")
    imports, wall, modules = bench.one(["-m", "polyfem.cli", "--version"])
    assert 0 < imports < wall and modules >= 1
    p = subprocess.run([sys.executable, str(SCRIPTS / "bench_startup.py"), "--repeat", "1", "cases/poisson_tets.yaml"],
                       capture_output=True, text=True, check=True, cwd=SCRIPTS.parent)
    rows = [line for line in p.stdout.splitlines()[1:] if line.strip()]
    assert [r.split()[0] for r in rows] == ["third-party", "polyfem", "import", "validate"]
    assert rows[0].split()[-2] == "1.00x"


def test_the_large_geometry_benchmark_compares_the_same_results():
    """scripts/bench_geometry_large.py on a small sphere: every row has a peer time, and
    the k-harmonic deformation equals libigl's (k = 1) to round-off."""
    import pytest

    pytest.importorskip("igl")
    pytest.importorskip("potpourri3d")
    p = subprocess.run([sys.executable, str(SCRIPTS / "bench_geometry_large.py"), "--level", "3"],
                       capture_output=True, text=True, check=True)
    rows = {line[:44].strip(): line[44:].split() for line in p.stdout.splitlines()[2:] if line.strip()}
    assert len(rows) == 7 and all(float(r[1]) >= 0 and r[2].endswith("x") for r in rows.values())
    k1 = rows["k-harmonic deformation, k = 1"]
    assert float(k1[k1.index("igl|") + 1]) < 1e-10


def test_the_sweeps_benchmark_prints_every_row(capsys):
    """bench_sweeps.py on small systems: every row, and the solve's check that polyfem's AMG-CG
    and CG with pyamg's preconditioner agree (an assertion in the script)."""
    assert load("bench_sweeps").main(["--cells", "300", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    for what in ("product", "forward sweep + residual", "backward sweep", "build in A arrays"):
        assert out.count(what) == 2, what
    for what in ("AMG setup", "CG (iterations)", "AMG-CG solve"):  # order 1 only
        assert out.count(what) == 1, what

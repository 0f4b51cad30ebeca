"""scripts/bench_quadratic_runs.py: the timed child run and the reference's output parser."""

import importlib.util
import stat
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_quadratic_runs.py"


def _script():
    spec = importlib.util.spec_from_file_location("bench_quadratic_runs", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_child_run_reports_the_protocol_figures(polylaplace):
    r = _script().polyfem_run(polylaplace / "volume_meshes" / "cubes" / "cube_hexahedron_2.ovm")
    assert r["n"] == 425 and r["rmse"] == pytest.approx(1.45e-2, rel=0.01)  # docs/reproduction.md
    assert 0 < r["assembly"] < r["run"] < r["process"]


def test_reference_output_is_parsed(tmp_path):
    fake = tmp_path / "FrankeTest3D"
    fake.write_text("#!/bin/sh\necho 'Read mesh'\necho 'RMS: 6.300e-05'\n")
    fake.chmod(fake.stat().st_mode | stat.S_IEXEC)
    r = _script().reference_run(fake, tmp_path / "mesh.ovm")
    assert r["rmse"] == 6.3e-05 and r["process"] > 0

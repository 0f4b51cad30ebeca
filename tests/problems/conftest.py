"""Running a case under mpirun for the distributed tests (test_distributed*.py)."""

import os
import shutil
import subprocess
import sys

import pytest

#: Open MPI refuses root without these; oversubscription: more ranks than cores
MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1", "OMPI_MCA_rmaps_base_oversubscribe": "1"}


@pytest.fixture
def mpirun(tmp_path):
    """``run(case, out="out", ranks=2)``: write the case (a dict) to a YAML file and run it
    with ``polyfem run -q -o tmp_path/out`` on ``ranks`` ranks; returns (the completed
    process, the output folder). Skips the test without mpirun."""
    import yaml

    if shutil.which("mpirun") is None:
        pytest.skip("no mpirun")

    def run(case, out="out", ranks=2, timeout=600):
        path = tmp_path / f"{out}.yaml"
        path.write_text(yaml.safe_dump(case))
        p = subprocess.run(["mpirun", "-n", str(ranks), sys.executable, "-m", "polyfem", "run", str(path), "-q", "-o",
                            str(tmp_path / out)], capture_output=True, text=True, env={**os.environ, **MPI_ENV},
                           timeout=timeout)
        return p, tmp_path / out

    return run

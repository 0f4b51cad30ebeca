"""Sweeps on several workers (polyfem/cases/executors.py): local processes give the same
table as the serial run, a failing combination is reported with its keys while the rest
completes, a worker that dies takes only its own task down, and a Dask cluster runs the
same tasks."""

import os
import socket
import sys

import pytest

import polyfem
from polyfem.cases.executors import ExecutorSpec, parse_executor, run_tasks

SWEEP = {"name": "small_sweep", "problem": "poisson", "mesh": {"generate": "triangles", "levels": 2},
         "exact": "sin(x)*y", "sweep": {"element": ["p1", "vr", "diamond", {"name": "vr", "order": 2}]}}


def _errors(result):
    return {str(r.values): [lv.errors["rmse"] for lv in r.result.levels] for r in result.runs if r.result}


def test_local_processes_give_the_serial_table():
    serial = polyfem.run(SWEEP, write=False)
    par = polyfem.run(SWEEP, write=False, jobs=2)
    assert len(par.runs) == 4 and not par.failed
    assert _errors(par) == _errors(serial)
    assert par.table() .splitlines()[2:] and [r.values for r in par.runs] == [r.values for r in serial.runs]


def test_a_failing_combination_is_reported_and_the_rest_completes():
    # p1 on quadrilaterals fails on the mesh (a case-level mistake is refused before any solve)
    case = {**SWEEP, "sweep": {"mesh.generate": ["triangles", "quads", "irregular_triangles"]}}
    for jobs in (1, 2):
        r = polyfem.run(case, write=False, jobs=jobs)
        assert [x.result is not None for x in r.runs] == [True, False, True]
        assert "needs a triangle mesh" in r.runs[1].error


def test_a_case_level_mistake_in_one_combination_is_refused_before_any_solve():
    case = {**SWEEP, "sweep": {"element": ["p1", {"name": "vr", "virtual_vertex": "nowhere"}, "diamond"]}}
    with pytest.raises(polyfem.CaseError, match=r"sweep combination element=vr\(virtual_vertex=nowhere\).*virtual_vertex"):
        polyfem.run(case, write=False, jobs=2)


def _die_on_two(x):
    if x == 2:
        os._exit(3)  # the worker process dies, as in a crash
    return x * x


def test_a_dead_worker_takes_only_its_own_task_down():
    out = run_tasks(_die_on_two, [(i,) for i in range(4)], ExecutorSpec("processes", 2))
    assert [v for v, _ in out] == [0, 1, None, 9]
    assert "worker process died" in out[2][1]


@pytest.mark.parametrize("executor, jobs, needle", [
    ("dask:nohost", None, "is not dask:HOST:PORT"),
    ("slurm", None, "is not one of local, dask:HOST:PORT"),
    ("local", 0, "a positive number of worker processes"),
    ("dask:127.0.0.1:8786", 2, "give --jobs only with the local executor"),
])
def test_executor_specs_are_checked(executor, jobs, needle):
    with pytest.raises(polyfem.CaseError, match=needle):
        parse_executor(executor, jobs)


def test_jobs_are_refused_without_a_sweep():
    case = {k: v for k, v in SWEEP.items() if k != "sweep"}
    with pytest.raises(polyfem.CaseError, match="the case has no sweep"):
        polyfem.run(case, write=False, jobs=2)


def test_dask_missing_or_unreachable(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(polyfem.CaseError, match=r'pip install -e "\.\[dask\]"'):
        polyfem.run(SWEEP, write=False, executor="dask:127.0.0.1:1")


@pytest.mark.slow
def test_a_dask_cluster_runs_the_sweep():
    distributed = pytest.importorskip("distributed")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, scheduler_port=port, dashboard_address=None,
                                  processes=True):
        r = polyfem.run(SWEEP, write=False, executor=f"dask:127.0.0.1:{port}")
    assert not r.failed and _errors(r) == _errors(polyfem.run(SWEEP, write=False))
    with pytest.raises(polyfem.CaseError, match="no Dask scheduler at tcp://127.0.0.1:1"):
        polyfem.run(SWEEP, write=False, executor="dask:127.0.0.1:1")

"""Where independent tasks run (the combinations of a sweep): in this process, in local
worker processes (``jobs``), or on a Dask cluster (``executor="dask:HOST:PORT"``).

Every engine is used through the ``concurrent.futures`` interface: the standard library's
``ProcessPoolExecutor`` and ``distributed.Client.get_executor()``. A task that raises is
reported with its message and the others complete; a worker process that dies (a crash, the
memory killer) breaks a local pool, so the tasks it took down are run again one by one, each
in a pool of its own, and only the one that kills its worker is reported.
"""

from __future__ import annotations

from dataclasses import dataclass
import os

from polyfem.errors import CaseError, PolyfemError
from polyfem.lazy import lazy_module
from polyfem.text import clip

# the process pool loads with the first sweep run on workers (start-up time of the command)
multiprocessing = lazy_module("multiprocessing")
process = lazy_module("concurrent.futures.process")

#: the most local worker processes (each holds a whole case)
MAX_JOBS = max(64, 4 * (os.cpu_count() or 1))


@dataclass(frozen=True)
class ExecutorSpec:
    """``kind``: "serial", "processes" or "dask"; ``jobs``: local workers; ``address``: the
    scheduler's (tcp://HOST:PORT)."""

    kind: str
    jobs: int = 1
    address: str | None = None

    def describe(self) -> str:
        return {"serial": "in this process", "processes": f"{self.jobs} local processes",
                "dask": f"the Dask scheduler at {self.address}"}[self.kind]


def parse_executor(executor: str | None = None, jobs: int | None = None) -> ExecutorSpec:
    """The engine of ``--executor`` (``local``, default, or ``dask:HOST:PORT``) and ``--jobs``."""
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise CaseError(f"jobs: a positive number of worker processes, got {clip(jobs)}")
    if jobs is not None and jobs > MAX_JOBS:
        raise CaseError(f"jobs: at most {MAX_JOBS} worker processes (this machine has {os.cpu_count()} cores), got "
                        f"{clip(jobs)}")
    if executor in (None, "", "local"):
        n = jobs or 1
        return ExecutorSpec("serial") if n == 1 else ExecutorSpec("processes", n)
    if executor.startswith("dask:"):
        rest = executor[len("dask:"):]
        rest = rest.removeprefix("tcp://")
        host, _, port = rest.rpartition(":")
        if not host or not port.isdigit():
            raise CaseError(f"executor: {executor!r} is not dask:HOST:PORT (e.g. dask:127.0.0.1:8786)")
        if jobs is not None and jobs > 1:
            raise CaseError("jobs: the Dask cluster has its own workers; give --jobs only with the local executor")
        return ExecutorSpec("dask", address=f"tcp://{host}:{port}")
    raise CaseError(f"executor: {executor!r} is not one of local, dask:HOST:PORT")


def _message(exc: BaseException) -> str:
    return str(exc) if isinstance(exc, PolyfemError) else f"{type(exc).__name__}: {exc}"


def run_tasks(fn, tasks: list[tuple], spec: ExecutorSpec, done=None, rerun: list | None = None
              ) -> list[tuple[object, str | None]]:
    """``fn(*task)`` for every task, on the engine ``spec``: one (value, None) or (None,
    error message) per task, in order. ``done(i)`` is called as task i finishes; ``rerun``
    (a list) receives the indices of the tasks a dead worker took down and that ran again."""
    out: list[tuple[object, str | None]] = [(None, None)] * len(tasks)
    if spec.kind == "serial":
        for i, t in enumerate(tasks):
            try:
                out[i] = (fn(*t), None)
            except PolyfemError as exc:
                out[i] = (None, _message(exc))
            if done:
                done(i)
        return out
    if spec.kind == "dask":
        try:
            from distributed import Client
        except ImportError:
            raise CaseError("executor: dask needs the distributed package: pip install -e \".[dask]\"") from None
        try:
            client = Client(spec.address, timeout=10)
        except (OSError, TimeoutError) as exc:
            raise CaseError(f"executor: no Dask scheduler at {spec.address} ({type(exc).__name__}: {exc})") from None
        with client:
            _collect(client.get_executor(), fn, tasks, out, done)
        return out
    ctx = multiprocessing.get_context("spawn")  # fresh interpreters: no state forked from the parent's threads
    with process.ProcessPoolExecutor(max_workers=spec.jobs, mp_context=ctx) as pool:
        broken = _collect(pool, fn, tasks, out, done)
    if rerun is not None:
        rerun.extend(broken)
    for i in broken:  # a dead worker took these down: each once more, alone
        with process.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
            _collect(pool, fn, [tasks[i]], out, done, index=[i])
    return out


def _collect(pool, fn, tasks, out, done, index=None) -> list[int]:
    """Submit every task, fill ``out``; the indices of the tasks lost to a dead worker."""
    index = index if index is not None else list(range(len(tasks)))
    futures = [(i, pool.submit(fn, *t)) for i, t in zip(index, tasks)]
    broken = []
    for i, f in futures:
        try:
            out[i] = (f.result(), None)
        except process.BrokenProcessPool:
            if len(futures) == 1:
                out[i] = (None, "the worker process died running it (a crash or the memory limit)")
            else:
                broken.append(i)
                continue
        except Exception as exc:  # the task's own error, re-raised from the worker
            out[i] = (None, _message(exc))
        if done:
            done(i)
    return broken

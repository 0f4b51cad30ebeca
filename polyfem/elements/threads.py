"""Chunks of cells on all cores. The batched matrix products, eigensolves and solves of a
chunk release the GIL, so threads suffice; each runs with one BLAS thread, since the
per-cell matrices are small (BLAS threads on top would oversubscribe the cores)."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

from threadpoolctl import threadpool_limits


def map_chunks(fn, jobs) -> list:
    """[fn(job) for job in jobs], on up to os.cpu_count() threads when there are several jobs."""
    jobs = list(jobs)
    workers = min(len(jobs), os.cpu_count() or 1)
    if workers <= 1:
        return [fn(job) for job in jobs]
    with threadpool_limits(1, user_api="blas"), ThreadPoolExecutor(workers) as pool:
        return list(pool.map(fn, jobs))


def imap_chunks(fn, jobs):
    """fn(job) for job in jobs, yielded in order as they finish, on up to os.cpu_count()
    threads with at most two results per thread computed ahead of the consumer (the
    results of all jobs are never held at once)."""
    jobs = list(jobs)
    workers = min(len(jobs), os.cpu_count() or 1)
    if workers <= 1:
        yield from (fn(job) for job in jobs)
        return
    with threadpool_limits(1, user_api="blas"), ThreadPoolExecutor(workers) as pool:
        pending = []
        for job in jobs:
            pending.append(pool.submit(fn, job))
            if len(pending) > 2 * workers:
                yield pending.pop(0).result()
        while pending:
            yield pending.pop(0).result()

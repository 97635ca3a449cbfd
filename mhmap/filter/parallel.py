"""The particles' fits in parallel (section 8.14.1: steps 2–3, the ICP of every particle on every
local splice and its evaluation, are the costly part of the update).

The fits of one update run in one numba kernel that releases the GIL
(:func:`mhmap.filter.fit_kernel.fit_batch`); :func:`run_strided` splits its starts into
``n_jobs`` interleaved shares, this thread taking share 0 and a persistent pool of
``n_jobs − 1`` threads the others. Each start writes only its own output rows, so the result is
identical for any ``n_jobs``.

Why threads and not joblib's processes: measured on this project's 2-core machine
(experiments/results/speed.md), a ``joblib.Parallel`` call costs about 10 ms (loky or
threading, reused or not) against 0.06 ms for a submit to a running thread pool, and a whole
40-particle update now takes 12–15 ms; a process also needs the splices pickled to it and its
fits pickled back. joblib runs the experiment sweeps (:mod:`experiments.runner`), where a task
is a whole run.
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Callable


def effective_jobs(n_jobs: int) -> int:
    """``n_jobs`` as a worker count (joblib's convention: −1 = every core, −2 = all but one)."""
    if n_jobs is None or n_jobs == 0:
        raise ValueError(f"n_jobs must be a non-zero integer (joblib convention), got {n_jobs!r}")
    if n_jobs < 0:
        return max(1, (os.cpu_count() or 1) + 1 + n_jobs)
    return int(n_jobs)


_THREADS: dict[int, ThreadPoolExecutor] = {}


def run_strided(fn: Callable[[int, int], None], n_jobs: int) -> None:
    """``fn(first, step)`` for first = 0 … k − 1 with step = k = ``n_jobs``: the k interleaved
    shares of a batch (``fn`` a GIL-free kernel writing its own rows). This thread runs share 0
    while a persistent pool of k − 1 threads runs the others; the first error raised by a share
    is raised here after every share has finished."""
    k = effective_jobs(n_jobs)
    if k == 1:
        fn(0, 1)
        return
    ex = _THREADS.get(k)
    if ex is None:
        ex = _THREADS[k] = ThreadPoolExecutor(max_workers=k - 1, thread_name_prefix="mhmap-fit")
    futures = [ex.submit(fn, t, k) for t in range(1, k)]
    try:
        fn(0, k)
    finally:
        errors = [f.exception() for f in futures]
    for e in errors:
        if e is not None:
            raise e

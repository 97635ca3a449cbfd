"""Evaluation of particles in parallel through joblib (section 8.14.1, steps 2–4 are the costly
part of the update: ICP of every particle on every local splice and its evaluation).

Determinism: the work is a function of each item alone (the particle filter draws its random
numbers before the work is split, :func:`mhmap.filter.particles.pose_update`), and results come
back in input order, so the result is identical for any ``n_jobs`` and backend.

Items are cut into ``n_jobs`` contiguous chunks of about equal size, one task per chunk. With a
process backend (``loky``, the default) the calling process works on the first chunk itself while
the other chunks run in a persistent pool of ``n_jobs − 1`` loky worker processes (this module's
own executor, started once): two workers are this process and one helper, the (shared) context —
the splices, the sensed curve — is pickled once per helper chunk per call, and this process does
not sit idle waiting. A ``joblib.Parallel`` call costs about 10 ms per call on this machine (its
backend and memmapping set-up), as much as the work of a 40-particle update; a submit to the
running pool about 1 ms.
Other joblib backends (``threading``, ``multiprocessing``) go through ``joblib.Parallel``.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
from joblib import Parallel, delayed


def _chunks(n: int, k: int) -> list[range]:
    k = max(1, min(k, n))
    bounds = np.linspace(0, n, k + 1).round().astype(int)
    return [range(bounds[i], bounds[i + 1]) for i in range(k) if bounds[i + 1] > bounds[i]]


def effective_jobs(n_jobs: int) -> int:
    if n_jobs is None or n_jobs == 0:
        raise ValueError(f"n_jobs must be a non-zero integer (joblib convention), got {n_jobs!r}")
    if n_jobs < 0:
        import os
        return max(1, (os.cpu_count() or 1) + 1 + n_jobs)
    return int(n_jobs)


def map_chunks(fn: Callable[[Any, list], list], context: Any, items: Sequence, n_jobs: int = 1,
               backend: str = "loky") -> list:
    """``fn(context, items)`` computed as ``fn(context, chunk)`` over ``n_jobs`` contiguous chunks
    of about equal size, concatenated in order. ``fn`` must return one result per item that does
    not depend on the rest of its chunk (then the result is the same for any ``n_jobs``), and be
    a module-level (picklable) function for process backends."""
    items = list(items)
    if not items:
        return []
    jobs = effective_jobs(n_jobs)
    chunks = _chunks(len(items), jobs)
    if len(chunks) == 1:
        return list(fn(context, items))
    parts = [[items[i] for i in ch] for ch in chunks]
    if backend == "loky":
        ex = pool(len(parts) - 1)
        futures = [ex.submit(fn, context, part) for part in parts[1:]]
        first = list(fn(context, parts[0]))          # this process works on the first chunk meanwhile
        return first + [r for f in futures for r in f.result()]
    out = Parallel(n_jobs=jobs, backend=backend)(delayed(fn)(context, part) for part in parts)
    return [r for part in out for r in part]


_POOL: dict = {}


def pool(n_workers: int):
    """This module's persistent loky process pool of ``n_workers`` (started on first use; its
    own executor, not loky's process-wide reusable one that joblib's loky backend manages)."""
    from joblib.externals.loky.process_executor import ProcessPoolExecutor
    ex = _POOL.get(n_workers)
    if ex is None or getattr(ex, "_broken", False) or getattr(ex, "_shutdown_thread", False):
        for old in _POOL.values():
            old.shutdown(wait=False)
        _POOL.clear()
        ex = _POOL[n_workers] = ProcessPoolExecutor(max_workers=n_workers)
    return ex

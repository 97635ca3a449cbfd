"""Evaluation of particles in parallel through joblib (section 8.14.1, steps 2–4 are the costly
part of the update: ICP of every particle on every local splice and its evaluation).

Determinism: every item gets its own ``numpy.random.Generator`` built from the filter's root
``SeedSequence`` entropy and a spawn key (node, item index) — never from worker state, process
ids or the order work happens to finish. joblib returns results in input order. So the result
is identical for any ``n_jobs`` and backend.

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


def item_rng(entropy: int, node: int, index: int) -> np.random.Generator:
    """The Generator of item ``index`` at node ``node`` under root ``entropy``."""
    ss = np.random.SeedSequence(entropy=entropy, spawn_key=(int(node), int(index)))
    return np.random.default_rng(ss)


def _chunks(n: int, k: int) -> list[range]:
    k = max(1, min(k, n))
    bounds = np.linspace(0, n, k + 1).round().astype(int)
    return [range(bounds[i], bounds[i + 1]) for i in range(k) if bounds[i + 1] > bounds[i]]


def _run_chunk(fn, context, items, indices, entropy, node):
    return [fn(context, items[j], item_rng(entropy, node, i)) for j, i in enumerate(indices)]


def effective_jobs(n_jobs: int) -> int:
    if n_jobs is None or n_jobs == 0:
        raise ValueError(f"n_jobs must be a non-zero integer (joblib convention), got {n_jobs!r}")
    if n_jobs < 0:
        import os
        return max(1, (os.cpu_count() or 1) + 1 + n_jobs)
    return int(n_jobs)


def evaluate(fn: Callable[[Any, Any, np.random.Generator], Any], context: Any, items: Sequence,
             entropy: int, node: int, n_jobs: int = 1, backend: str = "loky") -> list:
    """``[fn(context, item_i, rng_i) for i, item_i in enumerate(items)]``, spread over joblib
    workers. ``fn`` must be a module-level (picklable) function for process backends."""
    items = list(items)
    if not items:
        return []
    jobs = effective_jobs(n_jobs)
    if jobs == 1:
        return _run_chunk(fn, context, items, range(len(items)), entropy, node)
    chunks = _chunks(len(items), jobs)
    if backend == "loky" and len(chunks) > 1:
        return _evaluate_here_and_pool(fn, context, items, chunks, entropy, node)
    parts = Parallel(n_jobs=jobs, backend=backend)(
        delayed(_run_chunk)(fn, context, [items[i] for i in ch], ch, entropy, node) for ch in chunks)
    return [r for part in parts for r in part]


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


def _evaluate_here_and_pool(fn, context, items, chunks, entropy, node) -> list:
    """Chunks 1.. go to the persistent pool, chunk 0 runs here meanwhile; results in order."""
    ex = pool(len(chunks) - 1)
    futures = [ex.submit(_run_chunk, fn, context, [items[i] for i in ch], ch, entropy, node) for ch in chunks[1:]]
    first = _run_chunk(fn, context, [items[i] for i in chunks[0]], chunks[0], entropy, node)
    return first + [r for f in futures for r in f.result()]

"""Threads against processes on the filter's fit kernel, in the same rounds (issue 17).

    python -m experiments.parallel_ceiling [--particles 160] [--rounds 40]

One filter update's fit batch (:func:`mhmap.filter.fit_kernel.fit_batch`, the T map and curve of
``mhmap bench filter``) is run, round after round:
* whole on one thread;
* in two interleaved halves on two threads (:func:`mhmap.filter.parallel.run_strided`, what the
  filter does);
* in the same two halves on two processes started together at a barrier (a second process holds
  its own copy of the same inputs, so nothing is shared).

If the two-thread ratio falls short of two because the threads contend (the GIL, allocation,
shared cache lines), the processes beat it in the same rounds. If both give the same ratio, the
limit is the machine's: two busy vCPUs together are slower than one alone.
"""
from __future__ import annotations

import argparse
import multiprocessing as mp
import statistics
import time

import numpy as np


def fit_call(n_particles: int):
    """``call(first, step)``: one share of the fit batch of a ``mhmap bench filter`` update (the
    share :func:`mhmap.filter.batch.fit_rows` hands to ``run_strided``)."""
    import mhmap.filter.batch as batch
    from mhmap.bench.filter import curve_across, one_update, t_map
    shares = []
    split = batch.run_strided
    batch.run_strided = lambda share, n_jobs: (shares.append(share), split(share, n_jobs))
    try:
        one_update(n_particles, t_map(), curve_across(), 1, 5)
    finally:
        batch.run_strided = split
    call = shares[-1]
    call(0, 1)                                     # compiled and warm
    return call


def _partner(n_particles, barrier, stop) -> None:
    call = fit_call(n_particles)
    barrier.wait()
    while True:
        barrier.wait()
        if stop.is_set():
            return
        call(1, 2)
        barrier.wait()


def measure(n_particles: int = 160, rounds: int = 40) -> dict:
    """Per-round seconds of the three ways (see the module docstring)."""
    from mhmap.filter.parallel import run_strided
    call = fit_call(n_particles)
    run_strided(lambda f, s: None, 2)              # the persistent worker thread exists
    barrier, stop = mp.Barrier(2), mp.Event()
    partner = mp.Process(target=_partner, args=(n_particles, barrier, stop))
    partner.start()
    barrier.wait()
    one, threads, procs = [], [], []
    try:
        for _ in range(rounds):
            t = time.perf_counter()
            call(0, 1)
            one.append(time.perf_counter() - t)
            t = time.perf_counter()
            run_strided(call, 2)
            threads.append(time.perf_counter() - t)
            barrier.wait()
            t = time.perf_counter()
            call(0, 2)
            barrier.wait()
            procs.append(time.perf_counter() - t)
    finally:
        stop.set()
        barrier.wait()
        partner.join()
    return dict(one=np.array(one), threads=np.array(threads), processes=np.array(procs))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=160)
    ap.add_argument("--rounds", type=int, default=40)
    a = ap.parse_args(argv)
    if a.particles < 1 or a.rounds < 1:
        ap.error(f"--particles and --rounds must be >= 1, got {a.particles}, {a.rounds}")
    m = measure(a.particles, a.rounds)
    ms = {k: 1e3 * statistics.median(v) for k, v in m.items()}
    print(f"fit batch of one {a.particles} x 11 update, {a.rounds} rounds (medians): one thread {ms['one']:.2f} ms, "
          f"two threads {ms['threads']:.2f} ms, two processes {ms['processes']:.2f} ms")
    print(f"two threads vs one x{statistics.median(m['one'] / m['threads']):.2f}, "
          f"two processes vs one x{statistics.median(m['one'] / m['processes']):.2f} (paired by round)")
    print(f"one thread alone: fastest {1e3 * m['one'].min():.2f} ms, slowest {1e3 * m['one'].max():.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

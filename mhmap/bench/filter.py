"""``mhmap bench filter``: the particle-filter update per pose (section 8.14.1 steps 1–5) at
10, 40 and 160 particles, 1 against 2 worker threads, printed as ratios measured in one run,
and a cProfile summary of where the time goes at 40 particles × 11 branch bins.

The scene is fixed and needs no simulator: a T junction map (three splices through the junction,
8.10.2) and a posture curve that lies across the junction, every particle starting from the
same previous pose; each size is timed over 30 repeated updates (median, and the fastest) with fresh seeds, 1 and 2
workers interleaved.
The worker thread is started before timing, so start-up is not counted.

Beside each update the bench times the machine's own two-thread ceiling: a GIL-free numba
loop of about the update's length (:func:`_spin`) run once on one thread and split over two
(the same :func:`mhmap.filter.parallel.run_strided`). On this project's 2-vCPU virtual machine
that ceiling itself moves between ×1.2 and ×2 from one second to the next (the host shares the
second core; experiments/results/speed.md, session 20), so the update's ratio is printed
beside the ceiling measured in the same repetitions, and their quotient (the update's
parallel efficiency against the machine at that moment).
"""
from __future__ import annotations

import cProfile
import io
import math
import pstats
import statistics
import time

import numpy as np
from numba import njit

from ..config import FilterConfig
from ..filter.branches import make_grid
from ..filter.curves import to_curves
from ..filter.parallel import run_strided
from ..filter.particles import PoseParticle, pose_update
from ..filter.splice_frames import splice_utheta


def t_map():
    """Splices of a T (stem along x, side arm up from (0, 0)), 5 cm spacing."""
    def line(a, b):
        n = int(round(np.hypot(*(np.subtract(b, a))) / 0.05)) + 1
        return np.linspace(a, b, n)
    left, right, arm = line([-3, 0], [0, 0]), line([0, 0], [3, 0]), line([0, 0], [0, 3])
    sp = [np.vstack([left, right[1:]]), np.vstack([left, arm[1:]]), np.vstack([right[::-1], arm[1:]])]
    return to_curves(sp)


def curve_across(n=100):
    """A 3 m posture curve in its own frame, bending by 30° (a body in the junction)."""
    s = np.linspace(-1.5, 1.5, n)
    return np.column_stack([s, 0.1 * np.tanh(2 * s) + 0.02 * np.sin(3 * s)])


@njit(cache=True, nogil=True)
def _spin(n, first, step, out):
    """Arithmetic only, no memory traffic: iterations first, first + step, … < n."""
    s = 0.0
    for i in range(first, n, step):
        s += math.sin(i * 1e-3)
    out[first] = s


def ceiling(n_iter: int, n_jobs: int) -> float:
    """Seconds of :func:`_spin` over ``n_iter`` iterations shared by ``n_jobs`` threads."""
    out = np.zeros(n_jobs)
    t0 = time.perf_counter()
    run_strided(lambda first, step: _spin(n_iter, first, step, out), n_jobs)
    return time.perf_counter() - t0


def one_update(n, splices, curve, n_jobs, seed):
    cfg = FilterConfig(n_particles=n, n_jobs=n_jobs)
    prev = np.array([-0.4, 0.02, 0.03])
    u, th = splice_utheta(splices[0], prev)
    ps = [PoseParticle(0, 0, u, th, prev.copy(), i) for i in range(n)]
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    up = pose_update(ps, [0.3, 0.0, 0.0], curve, {0: splices}, rng, cfg=cfg)
    # the branch-location part of 8.15: grid of n_branch_bins around each particle's branch point
    arcs = np.array([p.arc for p in up.particles])
    g = make_grid(1, 0, arcs, splices[0].length, cfg.branch_bin_width, cfg.n_branch_bins)
    g.evaluate(lambda a: float(np.exp(-0.5 * ((a - 3.0) / 0.3) ** 2)))
    return time.perf_counter() - t0, up.n_icp, len(g.unique), g.bins.size


def main(args) -> int:
    quick = bool(getattr(args, "quick", False))
    reps = 1 if quick else 30
    sizes = (10, 40) if quick else (10, 40, 160)
    splices, curve = t_map(), curve_across()
    one_update(4, splices, curve, 1, 0)                      # warm numba caches
    one_update(4, splices, curve, 2, 0)                      # start the worker thread
    per_iter = ceiling(200_000, 1) / 200_000                 # (compiles _spin, then sizes the ceiling loop)
    print("filter update per pose (move + ICP on local splices + evaluation + weights + branch grid)")
    print(f"{'particles':>9} {'jobs':>4} {'median s':>9} {'ICP starts':>10} {'grid bins':>15} {'s/particle':>10}")
    times, ceil, best = {}, {}, {}
    for n in sizes:
        ts = {1: [], 2: []}
        cs = {1: [], 2: []}
        for r in range(reps):                                # 1 and 2 workers interleaved: load hits both alike
            for nj in (1, 2):
                t, jobs, uniq, total = one_update(n, splices, curve, nj, 100 + r)
                ts[nj].append(t)
                if nj == 1:
                    n_iter = max(1000, int(t / per_iter))
                cs[nj].append(ceiling(n_iter, nj))
        for nj in (1, 2):
            times[(n, nj)] = statistics.median(ts[nj])
            ceil[(n, nj)] = statistics.median(cs[nj])
            best[(n, nj)] = min(ts[nj])
            print(f"{n:>9} {nj:>4} {times[(n, nj)]:>9.3f} {jobs:>10} {f'{uniq} of {total}':>15} {times[(n, nj)] / n:>10.4f}")
    base = times[(10, 1)]
    print("scaling (1 worker, relative to 10 particles): " +
          ", ".join(f"{n}: x{times[(n, 1)] / base:.2f}" for n in sizes))
    speed = {n: times[(n, 1)] / times[(n, 2)] for n in sizes}
    top = {n: ceil[(n, 1)] / ceil[(n, 2)] for n in sizes}
    print("2 workers vs 1 (speed-up): " + ", ".join(f"{n}: x{speed[n]:.2f}" for n in sizes))
    print("the machine's 2-thread ceiling in the same repetitions (a GIL-free loop of the update's length): " +
          ", ".join(f"{n}: x{top[n]:.2f}" for n in sizes))
    print("update speed-up / ceiling: " + ", ".join(f"{n}: {speed[n] / top[n]:.2f}" for n in sizes))
    print("2 workers vs 1, the fastest repetition of each (the machine at its best): " +
          ", ".join(f"{n}: x{best[(n, 1)] / best[(n, 2)]:.2f}" for n in sizes))
    t40 = times[(40, 1)]
    print(f"40 x 11 update: {t40:.3f} s per pose with 1 worker, {times[(40, 2)]:.3f} s with 2 "
          f"({'within' if min(t40, times[(40, 2)]) <= 2.0 else 'OVER'} the 2 s budget)")
    pr = cProfile.Profile()
    pr.enable()
    one_update(40, splices, curve, 1, 7)
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(12)
    print("profile of one 40 x 11 update (1 worker), by own time:")
    print("\n".join(s.getvalue().splitlines()[:32]))
    return 0

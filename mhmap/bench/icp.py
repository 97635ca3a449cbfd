"""``mhmap bench icp``: time per ICP call at 50/100/200 curve points (full (x, y, θ) and (u, θ)).

Source = a part of a wavy host curve, offset by (0.1 m, 0.1 m, 0.1 rad); the host has twice the
source's points. Warm-up first, then the median over repeats in this one run; also prints the
mean iterations and the final position error so a fast-but-wrong ICP is visible.
"""
from __future__ import annotations

import time

import numpy as np

from ..geometry.curves import Curve, resample_polyline
from ..geometry.poses import compose, inverse, transform_points
from ..mapping.icp import icp_full, icp_utheta


def _case(n):
    t = np.linspace(0.0, 6.0, 1200)
    host = Curve(np.column_stack([t, 0.5 * np.sin(1.3 * t)]), spline=False, samples=2 * n)
    part = resample_polyline(host.points[(host.dist >= 1.5) & (host.dist <= 4.5)], n)
    frame = host.point_at(3.0)
    return host, transform_points(inverse(frame), part), frame


def main(args) -> int:
    quick = bool(getattr(args, "quick", False))
    repeats = 3 if quick else 15
    print(f"{'form':<8}{'n':>5}{'median [ms]':>13}{'iters':>7}{'pos err [mm]':>14}")
    for n in (50, 100, 200):
        host, src, frame = _case(n)
        guess = compose(frame, [0.1, 0.1, 0.1])
        for form, call in (("x,y,th", lambda: icp_full(host, src, guess)),
                           ("u,th", lambda: icp_utheta(host, src, guess))):
            call()                                   # warm-up
            times, its, errs = [], [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                r = call()
                times.append(time.perf_counter() - t0)
                its.append(r.iterations)
                errs.append(float(np.hypot(*(r.pose[:2] - frame[:2]))))
            print(f"{form:<8}{n:>5}{np.median(times) * 1e3:>13.2f}{np.mean(its):>7.1f}{np.mean(errs) * 1e3:>14.2f}")
    return 0

"""``mhmap bench icp``: time per ICP call at 50/100/200 curve points (full (x, y, θ) and (u, θ)),
for the three inner minimizations of :mod:`mhmap.mapping.icp` measured in this one run:
``gn`` (Gauss-Newton/LM, numba), ``gn_ref`` (the same in numpy) and ``nm`` (Nelder-Mead).

Source = a part of a wavy host curve, offset by (0.1 m, 0.1 m, 0.1 rad); the host has twice the
source's points. Warm-up first, then the median and the minimum over repeats, methods interleaved so
machine load hits them alike (on a shared machine the minimum is the steadier figure: calls of
a few ms get pre-empted); prints iterations, the final position error, the speed ratios (of the
minima) of NM and the numpy twin to the numba GN, and each method's pose difference from GN. Also times
``icp_utheta_many`` (8 starts in one call) per start. Forms marked * take the source as the
particle filter passes it, a :class:`~mhmap.geometry.curves.ExactCurve` that carries its tangents
(the unmarked forms compute them from the point array on every call).
"""
from __future__ import annotations

import time

import numpy as np

from ..geometry.curves import Curve, resample_polyline
from ..geometry.poses import compose, inverse, transform_points, wrap_angle
from ..geometry.curves import ExactCurve
from ..mapping.icp import icp_full, icp_utheta, icp_utheta_many

METHODS = ("gn", "gn_ref", "nm")


def _case(n):
    t = np.linspace(0.0, 6.0, 1200)
    host = Curve(np.column_stack([t, 0.5 * np.sin(1.3 * t)]), spline=False, samples=2 * n)
    part = resample_polyline(host.points[(host.dist >= 1.5) & (host.dist <= 4.5)], n)
    frame = host.point_at(3.0)
    return host, transform_points(inverse(frame), part), frame


def main(args) -> int:
    quick = bool(getattr(args, "quick", False))
    repeats = 3 if quick else 11
    print(f"{'form':<8}{'n':>5}{'method':>8}{'median [ms]':>13}{'min [ms]':>10}{'iters':>7}{'pos err [mm]':>14}"
          f"{'vs gn':>8}{'vs gn: dpos [um], dth [urad]':>30}")
    for n in (50, 100, 200):
        host, src, frame = _case(n)
        guess = compose(frame, [0.1, 0.1, 0.1])
        node = ExactCurve(src)
        forms = (("x,y,th", lambda m: icp_full(host, src, guess, method=m)),
                 ("x,y,th*", lambda m: icp_full(host, node, guess, method=m)),
                 ("u,th", lambda m: icp_utheta(host, src, guess, method=m)),
                 ("u,th*", lambda m: icp_utheta(host, node, guess, method=m)))
        for form, call in forms:
            times = {m: [] for m in METHODS}
            last = {}
            for m in METHODS:
                call(m)                                  # warm-up (numba compile/cache load)
            for _ in range(repeats):
                for m in METHODS:
                    t0 = time.perf_counter()
                    last[m] = call(m)
                    times[m].append(time.perf_counter() - t0)
            gn_t = np.min(times["gn"])
            b2b = []                                     # back to back, as the filter calls it
            for _ in range(5 * repeats):
                t0 = time.perf_counter()
                call("gn")
                b2b.append(time.perf_counter() - t0)
            for m in METHODS:
                r = last[m]
                err = float(np.hypot(*(r.pose[:2] - frame[:2])))
                med, tmin = np.median(times[m]), np.min(times[m])
                diff = ""
                if m != "gn":
                    g = last["gn"].pose
                    diff = f"{np.hypot(*(g[:2] - r.pose[:2])) * 1e6:.2f}, {abs(wrap_angle(g[2] - r.pose[2])) * 1e6:.2f}"
                print(f"{form:<8}{n:>5}{m:>8}{med * 1e3:>13.3f}{tmin * 1e3:>10.3f}{r.iterations:>7d}{err * 1e3:>14.3f}"
                      f"{tmin / gn_t:>7.1f}x{diff:>30}")
            print(f"{form:<8}{n:>5}{'gn b2b':>8}{np.median(b2b) * 1e3:>13.3f}{np.min(b2b) * 1e3:>10.3f}"
                  f"{last['gn'].iterations:>7d}{'':>14}{np.min(b2b) / gn_t:>7.1f}x{'(gn calls back to back)':>30}")
        # batched starts, one numba call
        starts = np.array([[3.0 + 0.05 * k, 0.02 * (k - 4)] for k in range(8)])
        icp_utheta_many(host, src, starts)
        tb, ts = [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            icp_utheta_many(host, src, starts)
            tb.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            for u, th in starts:
                icp_utheta(host, src, arc0=u, dtheta0=th)
            ts.append(time.perf_counter() - t0)
        print(f"{'u,th x8':<8}{n:>5}{'many':>8}{np.median(tb) / 8 * 1e3:>13.3f}{np.min(tb) / 8 * 1e3:>10.3f}"
              f"  per start (8 single calls: median {np.median(ts) / 8 * 1e3:.3f}, min {np.min(ts) / 8 * 1e3:.3f})")
    return 0

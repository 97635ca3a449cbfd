"""``mhmap bench kernels``: each curve-registration numba kernel against its numpy reference
(matching, the closest points within a gate and to one point, the eq. 6.5 cost, the
Gauss-Newton normal equations / LM minimization of one ICP iteration, the overlap metrics of a
placed curve and the 7.1 divergence kind).

Both are warmed up first (numba compiled or loaded from cache), then timed on the same inputs in
this one run; the table prints the median time per call and the ratio reference / kernel.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..geometry.curves import resample_polyline, tangent_angles
from ..mapping import kernels as K
from ..mapping import kernels_ref as R


def median_time(fn, repeats: int, budget: float) -> float:
    """Median seconds per call of ``fn()`` over ``repeats`` calls (fewer if ``budget`` s runs out)."""
    fn()
    times = []
    t_end = time.perf_counter() + budget
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        if time.perf_counter() > t_end and len(times) >= 5:
            break
    return float(np.median(times))


def _curves(rng, n):
    heading = np.cumsum(rng.normal(0.0, 0.2, n))
    a = resample_polyline(np.cumsum(0.05 * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0), n)
    b = a + rng.normal(0.0, 0.03, a.shape)
    return a, tangent_angles(a), b, tangent_angles(b)


def main(args) -> int:
    quick = bool(getattr(args, "quick", False))
    seconds = float(getattr(args, "seconds", 5.0) or 5.0)
    sizes = [50, 100] if quick else [50, 100, 200]
    repeats = 20 if quick else 200
    budget = min(0.2 if quick else 1.0, seconds / (4 * len(sizes)))
    rng = np.random.default_rng(0)
    gate, per = math.pi / 4, math.pi
    print(f"{'kernel':<16}{'n':>5}{'numba [us]':>13}{'numpy [us]':>13}{'ratio':>9}")
    rates: dict = {}
    for n in sizes:
        a, aa, b, ab = _curves(rng, n)
        pairs = K.match_pairs(a, aa, b, ab, 0.2, gate, per)
        pose = np.array([0.01, -0.02, 0.03])
        ip = K.interior_pairs(pairs, n, n)
        w = K.gicp_weights(aa, ab, pose[2], ip, 0.05, 0.001)
        eye, none = np.eye(3), np.zeros(0)
        ov_args = (0.2, gate, per, 0.2, 0.05, 0.001)
        child = b[: n // 2] - b[0]          # a branch grid's 11 placements of half a curve on a
        place = np.array([[*a[min(k * n // 40, n - 1)], math.cos(0.03 * k), math.sin(0.03 * k)] for k in range(11)])
        cases = {
            "match_pairs": (lambda: K.match_pairs(a, aa, b, ab, 0.2, gate, per),
                            lambda: R.match_pairs(a, aa, b, ab, 0.2, gate, per)),
            "closest_indices": (lambda: K.closest_indices(a, b), lambda: R.closest_indices(a, b)),
            "closest_within": (lambda: K.closest_within(a, b, 0.2), lambda: R.closest_within(a, b, 0.2)),
            "closest_sample": (lambda: K.closest_sample(a, 0.3, -0.2), lambda: R.closest_sample(a, 0.3, -0.2)),
            "min_distance": (lambda: K.min_distance(a, 0.3, -0.2), lambda: R.min_distance(a, 0.3, -0.2)),
            "gicp_cost": (lambda: K.gicp_cost(a, aa, b, ab, pose, pairs, 0.05, 0.001),
                          lambda: R.gicp_cost(a, aa, b, ab, pose, pairs, 0.05, 0.001)),
            "gn_normal": (lambda: K.gn_normal(a, b, pose, eye, ip, w), lambda: R.gn_normal(a, b, pose, eye, ip, w)),
            "gn_minimize": (lambda: K.gn_minimize(a, b, pose, 0, a, none, none, pose, ip, w, 1e-4),
                            lambda: R.gn_minimize(a, b, pose, 0, a, none, none, pose, ip, w, 1e-4)),
            "overlap_metrics": (lambda: K.overlap_metrics(a, aa, b, ab, pose, *ov_args),
                                lambda: R.overlap_metrics(a, aa, b, ab, pose, *ov_args)),
            "branch_scores": (lambda: K.branch_scores(a, aa, child, place, 0.2, gate, per),
                              lambda: R.branch_scores(a, aa, child, place, 0.2, gate, per)),
            "divergence_code": (lambda: K.divergence_code(a, aa, b, ab, pose, 0.3, math.pi / 6, per, -1.0),
                                lambda: R.divergence_code(a, aa, b, ab, pose, 0.3, math.pi / 6, per, -1.0)),
        }
        for name, (fast, ref) in cases.items():
            tk = median_time(fast, repeats, budget)
            tr = median_time(ref, repeats, budget)
            print(f"{name:<16}{n:>5}{tk * 1e6:>13.1f}{tr * 1e6:>13.1f}{tr / tk:>8.1f}x")
            rates.setdefault(name, []).append((n, tk))
    # the work rate of the kernels whose ratio stays below 10x: what limits them
    print("roofline: closest_indices (brute force, n x n point pairs, 6 flops each, no SIMD through "
          "the running argmin; the numpy twin is the same brute force in vectorized C): " +
          ", ".join(f"n={n} {n * n / t / 1e9:.2f} G pairs/s" for n, t in rates["closest_indices"]))
    floor = call_floor(budget)
    print(f"call floor: a numba kernel call that does no work costs {floor['call'] * 1e6:.2f} us; "
          f"allocating and filling the output arrays of closest_within on 2 points {floor['within'] * 1e6:.2f} us")
    print("roofline: min_distance (n libm hypot calls, numpy twin one vectorized hypot): " +
          ", ".join(f"n={n} {t * 1e6:.2f} us = {(t - floor['call']) / n * 1e9:.1f} ns per point over the call floor"
                    for n, t in rates["min_distance"]))
    for name, grids in (("closest_within", 1), ("match_pairs", 2)):
        print(f"roofline: {name} ({grids} cell grid(s) of n points built and searched per call, 9 cells a point; "
              "the numpy twin is an n x n vectorized brute force): " +
              ", ".join(f"n={n} {grids * 2 * n / t / 1e6:.0f} M points/s ({(t - grids * floor['within']) / (grids * 2 * n) * 1e9:.0f} ns "
                        "per point over the allocations)" for n, t in rates[name]))
    return 0


def call_floor(budget: float) -> dict:
    """Seconds per call of the smallest kernel calls: one that returns at once (dispatch and
    argument unboxing) and :func:`closest_within` on 2 points (its allocations)."""
    one = np.zeros((1, 2))
    two = np.array([[0.0, 0.0], [0.05, 0.0]])
    return {"call": median_time(lambda: K.min_distance(one, 0.0, 0.0), 200, budget),
            "within": median_time(lambda: K.closest_within(two, two, 0.2), 200, budget)}

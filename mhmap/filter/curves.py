"""Curves of the particle filter's inner loop: splices and node curves as :class:`Curve`
objects whose per-call accessors avoid numpy overhead (the same values as ``Curve``'s)."""
from __future__ import annotations

import math
from bisect import bisect_left

import numpy as np

from ..geometry.curves import Curve
from ..mapping import kernels as K


class SpliceCurve(Curve):
    """A splice as a polyline :class:`Curve` (no re-smoothing) whose scalar accessor σ(d)
    (:meth:`point_at`) runs on Python floats with ``bisect`` — the same values as
    ``Curve.point_at`` (linear interpolation between samples, heading of the sample segment) at
    a small fraction of the cost: ICP on a splice calls it once per cost evaluation, and that
    call dominated the filter update's profile."""

    def __init__(self, points):
        super().__init__(points, spline=False, samples=len(np.asarray(points).reshape(-1, 2)))
        self._d = self.dist.tolist()
        self._x = self.points[:, 0].tolist()
        self._y = self.points[:, 1].tolist()
        self._seg = [math.atan2(self._y[i] - self._y[i - 1], self._x[i] - self._x[i - 1]) if i else 0.0
                     for i in range(len(self._d))]

    def closest(self, xy) -> tuple[float, float, np.ndarray]:
        """:meth:`Curve.closest` with the argmin in a numba kernel (the same sample)."""
        xy = np.asarray(xy, float)
        i = int(K.closest_sample(self.points, float(xy[0]), float(xy[1])))
        d = self._d[i]
        L = self.length
        u = min(max(d / L, 0.0), 1.0) if L > 0 else 0.0      # Curve.u_of_d without np.clip
        return u, d, np.array([self._x[i], self._y[i], self.angles[i]])

    def point_at(self, d: float) -> np.ndarray:
        L = self.length
        d = 0.0 if d < 0.0 else (L if d > L else float(d))
        dd = self._d
        i = bisect_left(dd, d)
        i = 1 if i < 1 else (len(dd) - 1 if i > len(dd) - 1 else i)
        span = dd[i] - dd[i - 1]
        t = (d - dd[i - 1]) / span if span > 0 else 0.0
        x = self._x[i - 1] + t * (self._x[i] - self._x[i - 1])
        y = self._y[i - 1] + t * (self._y[i] - self._y[i - 1])
        return np.array([x, y, self._seg[i]])


def to_curves(polylines) -> list[Curve]:
    """Splice polylines → :class:`SpliceCurve` list (polylines of fewer than 2 points skipped)."""
    out = []
    for p in polylines:
        p = np.asarray(p, float).reshape(-1, 2)
        if len(p) >= 2 and np.ptp(p, axis=0).max() > 0:
            out.append(SpliceCurve(p))
    return out

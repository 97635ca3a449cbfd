"""Arc-length curves: the B-spline access functions of section 4.4.1 (eqs. 4.14–4.21).

``Curve`` is built from ordered points by scipy's ``splprep`` (smoothing ``s``), pre-sampled
uniformly in arc length (n samples), and gives σ(d) (eq. 4.16), the closest-point function
c_p (eq. 4.19) and d(u)/u(d) (eqs. 4.20/4.21). The GPAC (section 4.4) and spatial curves
(section 2.4.3) are both ``Curve`` objects.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import splev, splprep
from ..errors import MhmapError


class CurveError(MhmapError, ValueError):
    pass


def _dedupe(pts: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    keep = np.ones(len(pts), bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > eps
    return pts[keep]


def resample_polyline(pts, n: int) -> np.ndarray:
    """``n`` points uniformly spaced in arc length along a polyline."""
    pts = _dedupe(np.asarray(pts, float).reshape(-1, 2))
    if len(pts) < 2:
        raise CurveError("a polyline needs at least 2 distinct points")
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    d = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, d[-1], n)
    return np.column_stack([np.interp(t, d, pts[:, 0]), np.interp(t, d, pts[:, 1])])


def tangent_angles(pts) -> np.ndarray:
    """Tangent angle at each point of an ordered polyline (central differences, one-sided at
    the ends: ``np.gradient``'s arithmetic, written out — a third of its call cost on the
    short curves the filter compares thousands of times)."""
    pts = np.asarray(pts, float)
    if pts.ndim != 2 or len(pts) < 2:
        g = np.gradient(pts, axis=0)          # np.gradient's own error for a bad shape
    else:
        g = np.empty_like(pts)
        g[1:-1] = (pts[2:] - pts[:-2]) / 2.0
        g[0] = pts[1] - pts[0]
        g[-1] = pts[-1] - pts[-2]
    return np.arctan2(g[:, 1], g[:, 0])


def unit_tangents_normals(pts) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents (central differences, ``np.gradient``) and left unit normals of an ordered
    polyline."""
    t = np.gradient(np.asarray(pts, float), axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    return t, np.column_stack([-t[:, 1], t[:, 0]])


class Curve:
    """A smoothed, arc-length-sampled planar curve."""

    def __init__(self, points, smoothing: float = 0.5, samples: int = 100, spline: bool = True):
        pts = _dedupe(np.asarray(points, float).reshape(-1, 2))
        if len(pts) < 2:
            raise CurveError(f"a curve needs at least 2 distinct points, got {len(pts)}")
        if spline and len(pts) >= 4:
            k = min(3, len(pts) - 1)
            tck, _ = splprep([pts[:, 0], pts[:, 1]], s=smoothing, k=k)
            dense = np.column_stack(splev(np.linspace(0.0, 1.0, max(10 * samples, 200)), tck))
        else:
            dense = pts
        self.points = resample_polyline(dense, samples)           # (n, 2), uniform in arc length
        seg = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        self.dist = np.concatenate([[0.0], np.cumsum(seg)])         # d at each sample
        self.length = float(self.dist[-1])
        self.angles = tangent_angles(self.points)

    # σ(d), eq. 4.16
    def point_at(self, d: float) -> np.ndarray:
        """(x, y, θ) at arc length d from the u = 0 end (clamped to the curve)."""
        d = float(np.clip(d, 0.0, self.length))
        x = np.interp(d, self.dist, self.points[:, 0])
        y = np.interp(d, self.dist, self.points[:, 1])
        i = int(np.clip(np.searchsorted(self.dist, d), 1, len(self.dist) - 1))
        dx, dy = self.points[i] - self.points[i - 1]
        return np.array([x, y, np.arctan2(dy, dx)])

    def u_of_d(self, d: float) -> float:
        """u(d), eq. 4.21 (u is normalized arc length of the uniform samples)."""
        return float(np.clip(d / self.length, 0.0, 1.0)) if self.length > 0 else 0.0

    def d_of_u(self, u: float) -> float:
        """d(u), eq. 4.20."""
        return float(np.clip(u, 0.0, 1.0)) * self.length

    def closest(self, xy) -> tuple[float, float, np.ndarray]:
        """c_p(x, y), eq. 4.19: (u, d, (x_p, y_p, θ_p)) of the closest sample."""
        xy = np.asarray(xy, float)[:2]
        i = int(np.argmin(np.sum((self.points - xy) ** 2, axis=1)))
        d = float(self.dist[i])
        return self.u_of_d(d), d, np.array([*self.points[i], self.angles[i]])

    def frame_at_half(self) -> np.ndarray:
        """The local frame at half arc length, eq. 4.22."""
        return self.point_at(self.length / 2.0)


class ExactCurve(Curve):
    """A curve exactly as given (no smoothing, no resampling), with the tangent angles that
    :func:`mhmap.mapping.icp.curve_arrays` gives a point array (``tangent_angles``) computed
    once: a curve that many ICP starts and evaluations read (a node's spatial curve, a splice
    localized on) is prepared once."""

    def __init__(self, points):
        pts = np.ascontiguousarray(np.asarray(points, np.float64).reshape(-1, 2))
        self.points = pts
        self.angles = np.ascontiguousarray(tangent_angles(pts), np.float64)
        self.dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        self.length = float(self.dist[-1])

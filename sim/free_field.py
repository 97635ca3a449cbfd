"""The free space of a world as a distance field, the numba kernel that checks a posture fits
inside it, and the chord marching that cuts a curve into rigid segments (used by the synthetic
source and the kinematic body, ``sim.synthetic``)."""
from __future__ import annotations

import math

import cv2
import numba
import numpy as np
from scipy.ndimage import distance_transform_edt

from mhmap.geometry.poses import wrap_angle

from .worlds import World


class FreeField:
    """Distance to the walls on a raster of the free space (res [m] per pixel)."""

    def __init__(self, world: World, res: float = 0.01):
        minx, miny, maxx, maxy = world.free_space.bounds
        pad = 5 * res
        self.res, self.ox, self.oy = res, minx - pad, miny - pad
        w = int(math.ceil((maxx - minx + 2 * pad) / res)) + 1
        h = int(math.ceil((maxy - miny + 2 * pad) / res)) + 1
        img = np.zeros((h, w), np.uint8)
        px = lambda c: np.round((np.asarray(c)[:, :2] - [self.ox, self.oy]) / res).astype(np.int32)
        cv2.fillPoly(img, [px(world.free_space.exterior.coords)], 1)
        for ring in world.free_space.interiors:
            cv2.fillPoly(img, [px(ring.coords)], 0)
        self.dist = distance_transform_edt(img).astype(np.float32) * res

    def clearance(self, pts) -> np.ndarray:
        pts = np.asarray(pts, float).reshape(-1, 2)
        ix = np.floor((pts[:, 0] - self.ox) / self.res + 0.5).astype(np.int64)
        iy = np.floor((pts[:, 1] - self.oy) / self.res + 0.5).astype(np.int64)
        ok = (ix >= 0) & (iy >= 0) & (ix < self.dist.shape[1]) & (iy < self.dist.shape[0])
        out = np.zeros(len(pts))
        out[ok] = self.dist[iy[ok], ix[ok]]
        return out


@numba.njit(cache=True)
def _clear_at(dist, ox, oy, res, px, py, margin):
    h, w = dist.shape
    ix = int(np.floor((px - ox) / res + 0.5))
    iy = int(np.floor((py - oy) / res + 0.5))
    return 0 <= ix < w and 0 <= iy < h and dist[iy, ix] >= margin


@numba.njit(cache=True)
def _fits_kernel(phi, pose, dist, ox, oy, res, seg_len, root, margin, per_segment):
    """True if every body-axis sample (``per_segment`` + 1 per segment) of the posture (φ, pose
    of segment ``root``; eqs. 4.12/4.13) has wall clearance ≥ ``margin`` on the distance field.
    Numba kernel; ``SyntheticSource.fits_numpy`` is its reference."""
    n = phi.shape[0] + 1
    x, y, th = pose[0], pose[1], pose[2]
    for i in range(root, n):                     # forward: segment i from P_i to P_{i+1}
        ex, ey = x + seg_len * np.cos(th), y + seg_len * np.sin(th)
        for k in range(per_segment + 1):
            t = k / per_segment
            if not _clear_at(dist, ox, oy, res, x + t * (ex - x), y + t * (ey - y), margin):
                return False
        x, y = ex, ey
        if i < n - 1:
            th = th - phi[i]
    x, y, th = pose[0], pose[1], pose[2]
    for i in range(root - 1, -1, -1):            # backward: θ_i = θ_{i+1} + φ_i
        th = th + phi[i]
        sx, sy = x - seg_len * np.cos(th), y - seg_len * np.sin(th)
        for k in range(per_segment + 1):
            t = k / per_segment
            if not _clear_at(dist, ox, oy, res, sx + t * (x - sx), sy + t * (y - sy), margin):
                return False
        x, y = sx, sy
    return True


def _march(curve: np.ndarray, start: int, l: float, n: int, p0=None):
    """``n`` chord points at distance ``l`` from each other along ``curve``, beginning at ``p0``
    (default ``curve[start]``) and searching the curve from index ``start`` on."""
    p = curve[start] if p0 is None else np.asarray(p0, float)
    out = [p]
    i = start
    for _ in range(n):
        j = i + 1
        while j < len(curve) and np.sum((curve[j] - p) ** 2) < l * l:
            j += 1
        if j >= len(curve):
            return None
        a, b = curve[j - 1], curve[j]
        d = b - a
        f = a - p
        qa, qb, qc = d @ d, 2 * f @ d, f @ f - l * l
        t = (-qb + math.sqrt(max(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa) if qa > 0 else 0.0
        p = a + min(max(t, 0.0), 1.0) * d
        out.append(p)
        i = j - 1
    return np.array(out)


def phi_from_points(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (N−1,) and segment headings (N,) of a chain of N+1 points (eq. 4.12)."""
    v = np.diff(pts, axis=0)
    th = np.arctan2(v[:, 1], v[:, 0])
    return wrap_angle(th[:-1] - th[1:]), th

"""Rasterization of convex quadrilaterals into an occupancy grid (section 2.3.1, Algorithm 2).

A cell is *free* when its centre passes the point-in-convex-polygon test of Algorithm 2
(counter-clockwise corners; a point on an edge counts as inside). Polygons are given in
continuous pixel coordinates: integer values are cell centres, x = column, y = row.

``fill_quads_numba`` is the kernel; ``fill_quads_numpy`` is its plain-numpy reference (same
arithmetic, same results); ``fill_quads_opencv`` uses ``cv2.fillConvexPoly`` (sub-pixel, its own
edge rule: close to but not bit-identical with the other two).
"""
from __future__ import annotations

import cv2
import numba
import numpy as np


@numba.njit(cache=True)
def _fill_quads(img, quads):
    h, w = img.shape
    for r in range(quads.shape[0]):
        q = quads[r]
        x0 = q[0, 0]; x1 = q[0, 0]; y0 = q[0, 1]; y1 = q[0, 1]
        for k in range(1, 4):
            x0 = min(x0, q[k, 0]); x1 = max(x1, q[k, 0])
            y0 = min(y0, q[k, 1]); y1 = max(y1, q[k, 1])
        ix0 = max(int(np.ceil(x0)), 0); ix1 = min(int(np.floor(x1)), w - 1)
        iy0 = max(int(np.ceil(y0)), 0); iy1 = min(int(np.floor(y1)), h - 1)
        for iy in range(iy0, iy1 + 1):
            for ix in range(ix0, ix1 + 1):
                inside = True
                for k in range(4):
                    ax = q[k, 0]; ay = q[k, 1]
                    bx = q[(k + 1) % 4, 0]; by = q[(k + 1) % 4, 1]
                    if (bx - ax) * (iy - ay) - (ix - ax) * (by - ay) < 0.0:
                        inside = False
                        break
                if inside:
                    img[iy, ix] = 1


def _check(img, quads):
    quads = np.ascontiguousarray(quads, dtype=np.float64).reshape(-1, 4, 2)
    if img.dtype != np.uint8 or img.ndim != 2:
        raise ValueError(f"raster: image must be a 2-D uint8 array, got {img.dtype} {img.shape}")
    if not np.all(np.isfinite(quads)):
        raise ValueError("raster: polygon corners contain non-finite values")
    return quads


def fill_quads_numba(img: np.ndarray, quads) -> np.ndarray:
    """Mark the cells whose centres lie in any CCW quad (R, 4, 2) of pixel coordinates; in place."""
    quads = _check(img, quads)
    if len(quads):
        _fill_quads(img, quads)
    return img


def fill_quads_numpy(img: np.ndarray, quads) -> np.ndarray:
    """Plain-numpy reference of :func:`fill_quads_numba` (vectorized over quads and cells)."""
    quads = _check(img, quads)
    if not len(quads):
        return img
    h, w = img.shape
    lo = np.ceil(quads.min(axis=1)).astype(np.int64)          # (R, 2)
    hi = np.floor(quads.max(axis=1)).astype(np.int64)
    k = int(max((hi - lo).max() + 1, 1))
    off = np.arange(k)
    cx = lo[:, 0, None, None] + off[None, None, :]            # (R, 1, K) columns
    cy = lo[:, 1, None, None] + off[None, :, None]            # (R, K, 1) rows
    cx, cy = np.broadcast_arrays(cx, cy)
    ok = (cx <= hi[:, 0, None, None]) & (cy <= hi[:, 1, None, None]) & (cx >= 0) & (cy >= 0) & (cx < w) & (cy < h)
    px, py = cx.astype(np.float64), cy.astype(np.float64)
    for e in range(4):
        a = quads[:, e][:, :, None, None]
        b = quads[:, (e + 1) % 4][:, :, None, None]
        ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
        ok &= (bx - ax) * (py - ay) - (px - ax) * (by - ay) >= 0.0
    img[cy[ok], cx[ok]] = 1
    return img


def fill_quads_opencv(img: np.ndarray, quads, shift: int = 8) -> np.ndarray:
    """OpenCV ``fillConvexPoly`` per quad (sub-pixel corners with ``shift`` fractional bits)."""
    quads = _check(img, quads)
    scale = float(1 << shift)
    fixed = np.round(quads * scale).astype(np.int32)
    for q in fixed:
        cv2.fillConvexPoly(img, q, 1, lineType=cv2.LINE_8, shift=shift)
    return img


FILLERS = {"numba": fill_quads_numba, "numpy": fill_quads_numpy, "opencv": fill_quads_opencv}

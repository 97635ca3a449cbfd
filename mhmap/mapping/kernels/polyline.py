"""The skeleton's polyline smoothing in one call (section 7.2.2, Algorithm 9 step 4):
:func:`mhmap.mapping.skeleton.smooth_polyline` — resample every ``spacing`` metres, then a
Gaussian filter — bit for bit the numpy/scipy code it replaces
(:func:`mhmap.mapping.kernels_ref.smooth_polyline`), each step written as its library computes
it:

* the length: ``np.sum(np.hypot(...))`` (libm's hypot, numpy's pairwise sum);
* ``round`` of the sample count: Python's (half to even);
* the resampling (:func:`mhmap.geometry.curves.resample_polyline`): points closer than 1e-9 to
  their predecessor dropped, segment lengths ``sqrt(dx² + dy²)`` (``np.linalg.norm`` along an
  axis), a running sum (``np.cumsum``), ``np.linspace`` (i·step, the last set to the end) and
  ``np.interp`` (slope·(x − x_j) + y_j, the node's value on a node);
* the filter: scipy's ``correlate1d`` of a symmetric kernel, mode ``nearest``:
  out_i = x_i·w_0 + Σ_{j=r..1} (x_{i−j} + x_{i+j})·w_j, terms added from the kernel's edge in;
  the kernel ``weights`` (2r + 1 values) is scipy's (see ``skeleton._gaussian_weights``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .overlap import _arc

DEDUPE_EPS = 1e-9       # resample_polyline's _dedupe


@njit(cache=True)
def _round_half_even(x):
    """Python's ``round(x)`` of a float (ties to even), as an int."""
    r = math.floor(x)
    d = x - r
    if d > 0.5 or (d == 0.5 and r % 2.0 != 0.0):
        r += 1.0
    return int(r)


@njit(cache=True)
def _interp(x, xp, fp):
    """``np.interp(x, xp, fp)`` at one point, ``xp`` strictly increasing."""
    m = xp.shape[0]
    if x > xp[m - 1]:
        return fp[m - 1]
    if x < xp[0]:
        return fp[0]
    lo = 0
    hi = m
    while lo < hi:                      # the last j with xp[j] <= x
        mid = lo + ((hi - lo) >> 1)
        if x >= xp[mid]:
            lo = mid + 1
        else:
            hi = mid
    j = lo - 1
    if j == m - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[j]


@njit(cache=True)
def resample_polyline(pts, n):
    """:func:`mhmap.geometry.curves.resample_polyline`: ``n`` points uniform in arc length;
    (0, 2) when fewer than 2 distinct points are left (the reference raises)."""
    m = pts.shape[0]
    px = np.empty(m, np.float64)
    py = np.empty(m, np.float64)
    k = 0
    for i in range(m):
        if i > 0:
            dx = pts[i, 0] - pts[i - 1, 0]
            dy = pts[i, 1] - pts[i - 1, 1]
            if not math.sqrt(dx * dx + dy * dy) > DEDUPE_EPS:
                continue
        px[k] = pts[i, 0]
        py[k] = pts[i, 1]
        k += 1
    if k < 2:
        return np.empty((0, 2), np.float64)
    d = np.empty(k, np.float64)
    d[0] = 0.0
    for i in range(1, k):
        dx = px[i] - px[i - 1]
        dy = py[i] - py[i - 1]
        d[i] = d[i - 1] + math.sqrt(dx * dx + dy * dy)
    stop = d[k - 1]
    step = stop / (n - 1)
    out = np.empty((n, 2), np.float64)
    for i in range(n):
        if i == n - 1:
            t = stop
        elif step == 0.0:
            t = i / (n - 1) * stop + 0.0
        else:
            t = i * step + 0.0
        out[i, 0] = _interp(t, d[:k], px[:k])
        out[i, 1] = _interp(t, d[:k], py[:k])
    return out


@njit(cache=True)
def _correlate_nearest(x, w):
    """scipy's ``correlate1d(x, w, mode="nearest")`` for a symmetric ``w`` of 2r + 1 values."""
    n = x.shape[0]
    r = w.shape[0] // 2
    out = np.empty(n, np.float64)
    for i in range(n):
        acc = x[i] * w[r]
        for j in range(-r, 0):
            a = x[min(max(i + j, 0), n - 1)]
            b = x[min(max(i - j, 0), n - 1)]
            acc += (a + b) * w[r + j]
        out[i] = acc
    return out


@njit(cache=True)
def smooth_polyline(pts, spacing, weights, keep_ends):
    """:func:`mhmap.mapping.skeleton.smooth_polyline` with the Gaussian of ``weights`` (empty:
    no smoothing). Returns (points, ok); ok is False when the resampling found fewer than 2
    distinct points (the reference raises there)."""
    if pts.shape[0] > 1:
        length = _arc(pts)
    else:
        length = 0.0
    if length < 1e-9:
        return pts[:1].copy(), True
    n = max(2, _round_half_even(length / spacing) + 1)
    r = resample_polyline(pts, n)
    if r.shape[0] == 0:
        return r, False
    if weights.shape[0] > 0 and n > 4:
        s = np.empty((n, 2), np.float64)
        s[:, 0] = _correlate_nearest(r[:, 0].copy(), weights)
        s[:, 1] = _correlate_nearest(r[:, 1].copy(), weights)
        if keep_ends:
            s[0, 0] = r[0, 0]
            s[0, 1] = r[0, 1]
            s[n - 1, 0] = r[n - 1, 0]
            s[n - 1, 1] = r[n - 1, 1]
        r = s
    return r, True


@njit(cache=True)
def tip_tangent(tip_line, tip_trim, tip_window):
    """The numeric start of ``skeleton._extrapolate``: a line longer than ``tip_trim +
    tip_window`` keeps its points within ``length − tip_trim`` of its start (a prefix, the
    running sum of ``np.hypot`` steps); the tangent is tip − the point ``k`` back, k the first
    whose distance back from the tip (same sums) reaches ``tip_window`` (``np.searchsorted``),
    kept within [1, m − 1]. Returns (m points kept, trimmed, v_x, v_y)."""
    m = tip_line.shape[0]
    trimmed = False
    total = 0.0
    for i in range(1, m):
        total += math.hypot(tip_line[i, 0] - tip_line[i - 1, 0], tip_line[i, 1] - tip_line[i - 1, 1])
    if total > tip_trim + tip_window:
        trimmed = True
        limit = total - tip_trim
        d = 0.0
        keep = 1                         # dd[0] = 0 <= limit
        for i in range(1, m):
            d += math.hypot(tip_line[i, 0] - tip_line[i - 1, 0], tip_line[i, 1] - tip_line[i - 1, 1])
            if d <= limit:
                keep = i + 1
        m = keep
    # back from the tip: back[i] = tip_line[m − 1 − i]
    k = 0
    d = 0.0
    if not d >= tip_window:
        k = m
        for i in range(1, m):
            a = m - 1 - i
            d += math.hypot(tip_line[a, 0] - tip_line[a + 1, 0], tip_line[a, 1] - tip_line[a + 1, 1])
            if d >= tip_window:
                k = i
                break
    k = min(max(k, 1), m - 1)
    vx = tip_line[m - 1, 0] - tip_line[m - 1 - k, 0]
    vy = tip_line[m - 1, 1] - tip_line[m - 1 - k, 1]
    return m, trimmed, vx, vy


@njit(cache=True)
def extend_tip(tip_line, end, n):
    """``np.vstack([tip_line, tip + np.outer(np.linspace(0, 1, n)[1:], end − tip)])``, tip the
    line's last point."""
    m = tip_line.shape[0]
    out = np.empty((m + n - 1, 2), np.float64)
    out[:m] = tip_line
    tx = tip_line[m - 1, 0]
    ty = tip_line[m - 1, 1]
    ex = end[0] - tx
    ey = end[1] - ty
    step = 1.0 / (n - 1)
    for i in range(1, n):
        f = 1.0 if i == n - 1 else i * step + 0.0
        out[m + i - 1, 0] = tx + f * ex
        out[m + i - 1, 1] = ty + f * ey
    return out

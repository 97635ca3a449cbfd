"""numba kernels of curve registration (section 6.2.2, eqs. 6.4–6.5).

Small, typed loops compiled with ``cache=True``; each has a plain-numpy twin of the same name in
:mod:`mhmap.mapping.kernels_ref` (tests check equivalence, ``mhmap bench kernels`` the speed).

Conventions shared by both modules:

* Curves are (n, 2) float64 arrays; tangent angles are (n,) float64 arrays.
* The closest point is found by brute force; of equally close points the first wins.
* A match is kept when its distance is ``<= max_dist`` (D = 0.2) and the wrapped tangent
  difference is ``<= angle_gate`` (π/4). ``period`` chooses how tangents compare: 2π for
  directed curves, π for undirected ones (a curve and its reverse then match);
  :mod:`mhmap.mapping.icp` documents which one the mapper uses.
* Bidirectional matching (section 6.2.2): every point of A is matched to its closest point of B,
  then every point of B to its closest of A; pairs (i_a, i_b) found both ways are kept once.
  Order: the A→B pairs by i_a, then the new B→A pairs by i_b.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def wrap_period(d, period):
    """``d`` wrapped to [−period/2, period/2)."""
    return d - period * math.floor(d / period + 0.5)


@njit(cache=True)
def closest_indices(a, b):
    """For every point of ``a`` the index of its closest point of ``b`` and that distance."""
    na = a.shape[0]
    nb = b.shape[0]
    idx = np.empty(na, np.int64)
    dist = np.empty(na, np.float64)
    for i in range(na):
        best = np.inf
        bj = 0
        for j in range(nb):
            dx = a[i, 0] - b[j, 0]
            dy = a[i, 1] - b[j, 1]
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                bj = j
        idx[i] = bj
        dist[i] = math.sqrt(best)
    return idx, dist


@njit(cache=True)
def _gated(a, ang_a, b, ang_b, max_dist, angle_gate, period):
    na = a.shape[0]
    nb = b.shape[0]
    out = np.full(na, -1, np.int64)
    lim = max_dist * max_dist
    for i in range(na):
        best = np.inf
        bj = 0
        for j in range(nb):
            dx = a[i, 0] - b[j, 0]
            dy = a[i, 1] - b[j, 1]
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                bj = j
        if best <= lim and abs(wrap_period(ang_a[i] - ang_b[bj], period)) <= angle_gate:
            out[i] = bj
    return out


@njit(cache=True)
def match_pairs(a, ang_a, b, ang_b, max_dist, angle_gate, period):
    """Gated closest-point pairs A→B then the new ones of B→A, as an (m, 2) int array (i_a, i_b)."""
    ab = _gated(a, ang_a, b, ang_b, max_dist, angle_gate, period)
    ba = _gated(b, ang_b, a, ang_a, max_dist, angle_gate, period)
    out = np.empty((a.shape[0] + b.shape[0], 2), np.int64)
    k = 0
    for i in range(a.shape[0]):
        if ab[i] >= 0:
            out[k, 0] = i
            out[k, 1] = ab[i]
            k += 1
    for j in range(b.shape[0]):
        i = ba[j]
        if i >= 0 and ab[i] != j:
            out[k, 0] = i
            out[k, 1] = j
            k += 1
    return out[:k].copy()


@njit(cache=True)
def gicp_cost(a, ang_a, b, ang_b, pose, pairs, cov_along, cov_across):
    """Eq. 6.5: Σ dᵢᵀ (C_aᵢ + R C_bᵢ Rᵀ)⁻¹ dᵢ, dᵢ = a_i − T(b_j), with the point covariances of
    eq. 6.4 (diag(along, across) rotated to the tangent, R Σ Rᵀ). ``pose`` = (x, y, θ) of T."""
    x = pose[0]
    y = pose[1]
    th = pose[2]
    c = math.cos(th)
    s = math.sin(th)
    dal = cov_along - cov_across
    total = 0.0
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        bx = x + c * b[j, 0] - s * b[j, 1]
        by = y + s * b[j, 0] + c * b[j, 1]
        dx = a[i, 0] - bx
        dy = a[i, 1] - by
        ca = math.cos(ang_a[i])
        sa = math.sin(ang_a[i])
        eb = ang_b[j] + th
        cb = math.cos(eb)
        sb = math.sin(eb)
        m11 = cov_along * ca * ca + cov_across * sa * sa + cov_along * cb * cb + cov_across * sb * sb
        m22 = cov_along * sa * sa + cov_across * ca * ca + cov_along * sb * sb + cov_across * cb * cb
        m12 = dal * ca * sa + dal * cb * sb
        det = m11 * m22 - m12 * m12
        total += (m22 * dx * dx - 2.0 * m12 * dx * dy + m11 * dy * dy) / det
    return total

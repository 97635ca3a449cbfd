"""The curve-overlap metrics of :func:`mhmap.mapping.overlap.compare` in one call (sections 6.2.2,
8.10.5, 8.11; the conventions are in :mod:`mhmap.mapping.kernels`).

Sums are numpy's pairwise sums (:func:`pairwise_sum`), so the metrics are bit-for-bit those of
the numpy reference (:func:`mhmap.mapping.kernels_ref.overlap_metrics`)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .matching import (GRID_MARGIN, _pairs, closest_indices, closest_within, gate_nearest, gicp_cost, match_pairs,
                       nearest_on_grid, wrap_period)

_BLOCK = 128     # numpy's pairwise-summation block (PW_BLOCKSIZE)


@njit(cache=True)
def _block_sum(x, lo, n):
    """numpy's sum of a block of ``n`` ≤ 128 values from ``x[lo]``: sequential below 8, else
    eight interleaved partial sums combined as a tree, then the remainder."""
    if n < 8:
        s = 0.0
        for i in range(lo, lo + n):
            s += x[i]
        return s
    r0 = x[lo]
    r1 = x[lo + 1]
    r2 = x[lo + 2]
    r3 = x[lo + 3]
    r4 = x[lo + 4]
    r5 = x[lo + 5]
    r6 = x[lo + 6]
    r7 = x[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += x[lo + i]
        r1 += x[lo + i + 1]
        r2 += x[lo + i + 2]
        r3 += x[lo + i + 3]
        r4 += x[lo + i + 4]
        r5 += x[lo + i + 5]
        r6 += x[lo + i + 6]
        r7 += x[lo + i + 7]
        i += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        s += x[lo + i]
        i += 1
    return s


@njit(cache=True)
def pairwise_sum(x):
    """Sum of a 1-d float64 array as numpy sums it (``x.sum()``: blocks of 128 halved
    recursively, the halves' sums added). Written with an explicit stack: numba's cached
    recursive functions crash on reload."""
    n = x.shape[0]
    if n <= _BLOCK:
        return _block_sum(x, 0, n)
    lo_s = np.empty(64, np.int64)
    n_s = np.empty(64, np.int64)
    st_s = np.zeros(64, np.int64)
    vals = np.empty(64, np.float64)
    top = 0
    nv = 0
    lo_s[0] = 0
    n_s[0] = n
    st_s[0] = 0
    while top >= 0:
        lo = lo_s[top]
        m = n_s[top]
        if m <= _BLOCK:
            vals[nv] = _block_sum(x, lo, m)
            nv += 1
            top -= 1
            continue
        h = m // 2
        h -= h % 8
        if st_s[top] == 0:
            st_s[top] = 1
            top += 1
            lo_s[top], n_s[top], st_s[top] = lo, h, 0
        elif st_s[top] == 1:
            st_s[top] = 2
            top += 1
            lo_s[top], n_s[top], st_s[top] = lo + h, m - h, 0
        else:
            nv -= 1
            vals[nv - 1] = vals[nv - 1] + vals[nv]
            top -= 1
    return vals[0]


@njit(cache=True)
def _arc(p):
    n = p.shape[0]
    seg = np.empty(max(n - 1, 0), np.float64)
    for i in range(n - 1):
        seg[i] = math.hypot(p[i + 1, 0] - p[i, 0], p[i + 1, 1] - p[i, 1])
    return pairwise_sum(seg)


@njit(cache=True)
def _longest_run(near, dist, ang_s, ang_o, gate, angle_gate, period):
    """Longest run of points whose closest point ``near`` (at ``dist``) lies within ``gate`` and
    passes the tangent gate."""
    best = 0
    run = 0
    for i in range(near.shape[0]):
        j = near[i] if near[i] >= 0 else 0
        ok = dist[i] <= gate and abs(wrap_period(ang_s[i] - ang_o[j], period)) <= angle_gate
        if ok:
            run += 1
            if run > best:
                best = run
        else:
            run = 0
    return best


@njit(cache=True)
def _contig_run(s, ang_s, o, ang_o, gate, angle_gate, period):
    """Longest run of points of ``s`` whose closest point of ``o`` lies within ``gate`` and
    passes the tangent gate (8.11 getContiguity, before dividing by len(s))."""
    idx, dist = closest_within(s, o, gate)
    return _longest_run(idx, dist, ang_s, ang_o, gate, angle_gate, period)


@njit(cache=True)
def _placed_points(pose, pts):
    """``pts`` given in frame ``pose`` = (x, y, θ), expressed in the parent frame."""
    x = pose[0]
    y = pose[1]
    c = math.cos(pose[2])
    sn = math.sin(pose[2])
    out = np.empty_like(pts)
    for j in range(pts.shape[0]):
        out[j, 0] = x + c * pts[j, 0] - sn * pts[j, 1]
        out[j, 1] = y + sn * pts[j, 0] + c * pts[j, 1]
    return out


@njit(cache=True)
def _placed_curve(pose, b, ang_b):
    """Curve ``b`` with tangents ``ang_b`` (own frame) placed at ``pose``: points and tangents."""
    tb = _placed_points(pose, b)
    tang = np.empty(b.shape[0], np.float64)
    for j in range(b.shape[0]):
        tang[j] = ang_b[j] + pose[2]
    return tb, tang


@njit(cache=True)
def overlap_metrics(a, ang_a, b, ang_b, pose, max_dist, angle_gate, period, contig_gate, cov_along, cov_across):
    """Curve ``b`` (own frame) placed at ``pose`` on ``a``: (n_matches, overlap_sum, ang_sum,
    cost, contig_frac) — the bidirectional gated matches, the sum of their distances and of
    their wrapped tangent differences, the eq. 6.5 cost over them, and the contiguity fraction
    of the shorter curve (by arc length; ``b`` on ties)."""
    nb = b.shape[0]
    tb, tang = _placed_curve(pose, b, ang_b)
    pairs = match_pairs(a, ang_a, tb, tang, max_dist, angle_gate, period)
    if _arc(tb) <= _arc(a):
        run = _contig_run(tb, tang, a, ang_a, contig_gate, angle_gate, period)
        contig = run / nb
    else:
        run = _contig_run(a, ang_a, tb, tang, contig_gate, angle_gate, period)
        contig = run / a.shape[0]
    return _metrics(a, ang_a, b, ang_b, tb, tang, pose, pairs, contig, period, cov_along, cov_across)


@njit(cache=True)
def _metrics(a, ang_a, b, ang_b, tb, tang, pose, pairs, contig, period, cov_along, cov_across):
    """:func:`overlap_metrics`' result from its pairs and contiguity fraction."""
    m = pairs.shape[0]
    if m == 0:
        return 0, 0.0, 0.0, 0.0, contig
    d = np.empty(m, np.float64)
    da = np.empty(m, np.float64)
    for k in range(m):
        i = pairs[k, 0]
        j = pairs[k, 1]
        d[k] = math.hypot(a[i, 0] - tb[j, 0], a[i, 1] - tb[j, 1])
        da[k] = abs(wrap_period(ang_a[i] - tang[j], period))
    cost = gicp_cost(a, ang_a, b, ang_b, pose, pairs, cov_along, cov_across)
    return m, pairwise_sum(d), pairwise_sum(da), cost, contig


@njit(cache=True)
def overlap_metrics_on_grid(a, ang_a, grid, arc_a, b, ang_b, pose, max_dist, angle_gate, period, contig_gate,
                            cov_along, cov_across):
    """:func:`overlap_metrics` with the host ``a`` bucketed once (``grid`` = :func:`host_grid` of
    ``a`` for ``max_dist``; ``arc_a`` = ``_arc(a)``): the matches and the contiguity read from one
    pass of :func:`nearest_on_grid` (the same result; a contiguity gate wider than the cell, or a
    host that could not be bucketed, goes through :func:`overlap_metrics`)."""
    h = max_dist * (1.0 + GRID_MARGIN)
    if grid[4][0] < 0 or not contig_gate <= h:
        return overlap_metrics(a, ang_a, b, ang_b, pose, max_dist, angle_gate, period, contig_gate, cov_along,
                               cov_across)
    nb = b.shape[0]
    tb, tang = _placed_curve(pose, b, ang_b)
    j_a, d2_a, i_b, d2_b = nearest_on_grid(a, grid, h, tb)
    ab = gate_nearest(j_a, d2_a, ang_a, tang, max_dist, angle_gate, period)
    ba = gate_nearest(i_b, d2_b, tang, ang_a, max_dist, angle_gate, period)
    pairs = _pairs(ab, ba, a.shape[0], nb)
    if _arc(tb) <= arc_a:
        contig = _longest_run(i_b, np.sqrt(d2_b), tang, ang_a, contig_gate, angle_gate, period) / nb
    else:
        contig = _longest_run(j_a, np.sqrt(d2_a), ang_a, tang, contig_gate, angle_gate, period) / a.shape[0]
    return _metrics(a, ang_a, b, ang_b, tb, tang, pose, pairs, contig, period, cov_along, cov_across)


@njit(cache=True)
def _placed_with_tangents(child, x, y, c, sn, pts, tang):
    """``child`` placed at (x, y) with cos θ = ``c``, sin θ = ``sn`` into ``pts``, its tangents into
    ``tang`` (central differences, one-sided at the ends: ``tangent_angles``); returns the placed
    points' box (x min, x max, y min, y max)."""
    n = child.shape[0]
    for j in range(n):
        pts[j, 0] = x + c * child[j, 0] - sn * child[j, 1]
        pts[j, 1] = y + sn * child[j, 0] + c * child[j, 1]
    lo0 = hi0 = pts[0, 0]
    lo1 = hi1 = pts[0, 1]
    for j in range(n):
        gx = pts[min(j + 1, n - 1), 0] - pts[max(j - 1, 0), 0]
        gy = pts[min(j + 1, n - 1), 1] - pts[max(j - 1, 0), 1]
        if 0 < j < n - 1:
            gx = gx / 2.0
            gy = gy / 2.0
        tang[j] = math.atan2(gy, gx)
        lo0 = min(lo0, pts[j, 0])
        hi0 = max(hi0, pts[j, 0])
        lo1 = min(lo1, pts[j, 1])
        hi1 = max(hi1, pts[j, 1])
    return lo0, hi0, lo1, hi1


@njit(cache=True)
def _host_in_box(host, ang_host, lo0, hi0, lo1, hi1):
    """The host points (and tangents) inside the box, in order; the whole host when fewer than
    2 are inside but some are; none (0 rows) when none is."""
    nh = host.shape[0]
    keep = np.empty(nh, np.bool_)
    m = 0
    for i in range(nh):
        keep[i] = lo0 <= host[i, 0] <= hi0 and lo1 <= host[i, 1] <= hi1
        m += keep[i]
    if m == 1:
        return host, ang_host
    a = np.empty((m, 2), np.float64)
    ang_a = np.empty(m, np.float64)
    k = 0
    for i in range(nh):
        if keep[i]:
            a[k, 0] = host[i, 0]
            a[k, 1] = host[i, 1]
            ang_a[k] = ang_host[i]
            k += 1
    return a, ang_a


@njit(cache=True)
def branch_scores(host, ang_host, child, placements, max_dist, angle_gate, period):
    """The 8.15 score of each placement of a child skeleton on its parent's host splice
    (:func:`mhmap.filter.branches.branch_score`: matches × (1 − mean distance / D), 0 without a
    match). ``child`` (n, 2): the child's points in its frame; ``placements`` (U, 4): x, y,
    cos θ, sin θ of each placement. The child's tangents are taken at each placement, and the
    host is cut to the box about the placed child widened by 1.01 D: no host point outside it
    can be matched, so the score is that of the whole host."""
    n = child.shape[0]
    out = np.zeros(placements.shape[0], np.float64)
    pts = np.empty((n, 2), np.float64)
    tang = np.empty(n, np.float64)
    pad = 1.01 * max_dist
    for u in range(placements.shape[0]):
        lo0, hi0, lo1, hi1 = _placed_with_tangents(child, placements[u, 0], placements[u, 1], placements[u, 2],
                                                   placements[u, 3], pts, tang)
        a, ang_a = _host_in_box(host, ang_host, lo0 - pad, hi0 + pad, lo1 - pad, hi1 + pad)
        if a.shape[0] == 0:
            continue
        pairs = match_pairs(a, ang_a, pts, tang, max_dist, angle_gate, period)
        npairs = pairs.shape[0]
        if npairs == 0:
            continue
        d = np.empty(npairs, np.float64)
        for k in range(npairs):
            d[k] = math.hypot(a[pairs[k, 0], 0] - pts[pairs[k, 1], 0], a[pairs[k, 0], 1] - pts[pairs[k, 1], 1])
        out[u] = float(npairs) * max(0.0, 1.0 - (pairwise_sum(d) / npairs) / max_dist)
    return out


@njit(cache=True)
def divergence_code(h, ang_h, c0, ang_c0, pose, div_dist, div_ang, period, ext_tol):
    """The kind of :func:`mhmap.mapping.divergence.compute_divergence` alone, as a code:
    0 contained, 1 extending, 2 diverging (``ext_tol`` < 0: half the host's mean spacing)."""
    th = pose[2]
    n = c0.shape[0]
    c = _placed_points(pose, c0)
    nh = h.shape[0]
    if ext_tol < 0.0:
        arc = 0.0
        for i in range(nh - 1):
            arc += math.hypot(h[i + 1, 0] - h[i, 0], h[i + 1, 1] - h[i, 1])
        ext_tol = 0.5 * arc / (nh - 1)
    tips = np.empty((2, 2), np.float64)
    tips[0, 0] = c[0, 0]
    tips[0, 1] = c[0, 1]
    tips[1, 0] = c[n - 1, 0]
    tips[1, 1] = c[n - 1, 1]
    idx, dist = closest_indices(tips, h)
    extending = False
    for t in range(2):
        k = 0 if t == 0 else n - 1
        j = idx[t]
        dang = abs(wrap_period(ang_c0[k] + th - ang_h[j], period))
        beyond = 0.0
        if j == 0 or j == nh - 1:
            if j == 0:
                ox = h[0, 0] - h[1, 0]
                oy = h[0, 1] - h[1, 1]
            else:
                ox = h[nh - 1, 0] - h[nh - 2, 0]
                oy = h[nh - 1, 1] - h[nh - 2, 1]
            nrm = math.hypot(ox, oy)
            if nrm != 0.0:
                beyond = (tips[t, 0] - h[j, 0]) * (ox / nrm) + (tips[t, 1] - h[j, 1]) * (oy / nrm)
        if (j == 0 or j == nh - 1) and beyond > ext_tol:
            extending = True
        elif dist[t] > div_dist and dang > div_ang:
            return 2
    return 1 if extending else 0

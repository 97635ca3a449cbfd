"""Matching kernels: closest points, gated bidirectional matches and the cost of eq. 6.4–6.5
(the conventions are in :mod:`mhmap.mapping.kernels`)."""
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
def _within_brute(a, b, max_dist):
    """:func:`closest_within` by brute force (:func:`closest_indices`, then the distance gate)."""
    idx, dist = closest_indices(a, b)
    for i in range(a.shape[0]):
        if not dist[i] <= max_dist:
            idx[i] = -1
            dist[i] = np.inf
    return idx, dist


GRID_MARGIN = 1e-6        # cell = max_dist (1 + margin): points within max_dist are in adjacent cells


@njit(cache=True)
def _bucket(b, near, nn, h):
    """Points ``b[near[:nn]]`` in square cells of side ``h`` (counting sort, stable: ascending
    index within a cell): (x0, y0, mx, my, start, members); cell (col, row) holds
    ``members[start[c]:start[c + 1]]``, c = col·(my + 1) + row, col = ⌊(x − x0)/h⌋."""
    x0 = np.inf
    y0 = np.inf
    for q in range(nn):
        x0 = min(x0, b[near[q], 0])
        y0 = min(y0, b[near[q], 1])
    gx = np.empty(nn, np.int64)
    gy = np.empty(nn, np.int64)
    mx = 0
    my = 0
    for q in range(nn):
        j = near[q]
        gx[q] = int(math.floor((b[j, 0] - x0) / h))
        gy[q] = int(math.floor((b[j, 1] - y0) / h))
        mx = max(mx, gx[q])
        my = max(my, gy[q])
    ncell = (mx + 1) * (my + 1)
    start = np.zeros(ncell + 1, np.int64)
    members = np.empty(nn, np.int64)
    if ncell > GRID_MAX_CELLS_PER_POINT * nn + GRID_MAX_CELLS:
        start[:] = -1                     # too sparse: the caller searches by brute force
        return x0, y0, mx, my, start, members
    for q in range(nn):
        start[gx[q] * (my + 1) + gy[q] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:ncell].copy()
    for q in range(nn):
        c = gx[q] * (my + 1) + gy[q]
        members[fill[c]] = near[q]
        fill[c] += 1
    return x0, y0, mx, my, start, members


@njit(cache=True)
def _home_cell(px, py, x0, y0, mx, my, h):
    """(near, col, row) of the point (px, py) in a grid of (mx + 1) × (my + 1) cells of side
    ``h`` from (x0, y0); near is False for a non-finite point or one whose 3 × 3 cells miss the grid."""
    if not (math.isfinite(px) and math.isfinite(py)):
        return False, 0, 0
    fx = math.floor((px - x0) / h)
    fy = math.floor((py - y0) / h)
    if fx < -1.0 or fy < -1.0 or fx > mx + 1.0 or fy > my + 1.0:
        return False, 0, 0
    return True, int(fx), int(fy)


@njit(cache=True)
def _query(a, b, x0, y0, mx, my, start, members, h, max_dist):
    """For every point of ``a`` its closest bucketed point of ``b`` within ``max_dist`` (else −1
    and inf), searching the 3 × 3 cells around it (cell side h ≥ max_dist), ties to the lowest index."""
    na = a.shape[0]
    idx = np.full(na, -1, np.int64)
    dist = np.full(na, np.inf)
    for i in range(na):
        ax = a[i, 0]
        ay = a[i, 1]
        near, cx, cy = _home_cell(ax, ay, x0, y0, mx, my, h)
        if not near:
            continue                      # no point of b within max_dist
        best = np.inf
        bj = -1
        for col in range(max(cx - 1, 0), min(cx + 1, mx) + 1):
            for row in range(max(cy - 1, 0), min(cy + 1, my) + 1):
                c = col * (my + 1) + row
                for r in range(start[c], start[c + 1]):
                    j = members[r]
                    dx = ax - b[j, 0]
                    dy = ay - b[j, 1]
                    d2 = dx * dx + dy * dy
                    if d2 < best or (d2 == best and j < bj):
                        best = d2
                        bj = j
        if bj >= 0:
            d = math.sqrt(best)
            if d <= max_dist:
                idx[i] = bj
                dist[i] = d
    return idx, dist


GRID_MAX_CELLS_PER_POINT = 8
GRID_MAX_CELLS = 1024


@njit(cache=True)
def _gridable(b, max_dist):
    """Whether ``b`` can be bucketed for a ``max_dist`` search (finite gate and points)."""
    if b.shape[0] == 0 or not (max_dist > 0.0) or not math.isfinite(max_dist):
        return False
    for j in range(b.shape[0]):
        if not (math.isfinite(b[j, 0]) and math.isfinite(b[j, 1])):
            return False
    return True


@njit(cache=True)
def closest_within(a, b, max_dist):
    """For every point of ``a`` its closest point of ``b`` and that distance when it is within
    ``max_dist`` (else −1 and inf): the index and distance :func:`closest_indices` gives (ties
    to the lowest index), found among the points of ``b`` in the 3 × 3 grid cells (cell ≥
    ``max_dist``) around each point — every point within ``max_dist`` is among them."""
    na = a.shape[0]
    nb = b.shape[0]
    if not _gridable(b, max_dist):
        return _within_brute(a, b, max_dist)
    h = max_dist * (1.0 + GRID_MARGIN)
    # only the points of b within h of a's bounding box can be within max_dist of a point of a
    lx = np.inf
    ly = np.inf
    ux = -np.inf
    uy = -np.inf
    for i in range(na):
        if math.isfinite(a[i, 0]) and math.isfinite(a[i, 1]):
            lx = min(lx, a[i, 0])
            ly = min(ly, a[i, 1])
            ux = max(ux, a[i, 0])
            uy = max(uy, a[i, 1])
    lx -= h
    ly -= h
    ux += h
    uy += h
    near = np.empty(nb, np.int64)
    nn = 0
    for j in range(nb):
        if lx <= b[j, 0] <= ux and ly <= b[j, 1] <= uy:
            near[nn] = j
            nn += 1
    if nn == 0:
        return np.full(na, -1, np.int64), np.full(na, np.inf)
    x0, y0, mx, my, start, members = _bucket(b, near, nn, h)
    if start[0] < 0:                      # sparse: far-apart points, few pairs to test
        return _within_brute(a, b, max_dist)
    return _query(a, b, x0, y0, mx, my, start, members, h, max_dist)


@njit(cache=True)
def _gated(a, ang_a, b, ang_b, max_dist, angle_gate, period):
    """Closest point of ``b`` to each point of ``a`` (:func:`closest_within`), kept (else −1)
    when within ``max_dist`` and the tangent gate."""
    idx, _ = closest_within(a, b, max_dist)
    out = np.full(a.shape[0], -1, np.int64)
    for i in range(a.shape[0]):
        j = idx[i]
        if j >= 0 and abs(wrap_period(ang_a[i] - ang_b[j], period)) <= angle_gate:
            out[i] = j
    return out


@njit(cache=True)
def _gated_brute(a, ang_a, b, ang_b, max_dist, angle_gate, period):
    """:func:`_gated` by brute force (the equivalence reference of the grid search)."""
    idx, dist = closest_indices(a, b)
    out = np.full(a.shape[0], -1, np.int64)
    for i in range(a.shape[0]):
        if dist[i] <= max_dist and abs(wrap_period(ang_a[i] - ang_b[idx[i]], period)) <= angle_gate:
            out[i] = idx[i]
    return out


@njit(cache=True)
def match_pairs(a, ang_a, b, ang_b, max_dist, angle_gate, period):
    """Gated closest-point pairs A→B then the new ones of B→A, as an (m, 2) int array (i_a, i_b)."""
    ab = _gated(a, ang_a, b, ang_b, max_dist, angle_gate, period)
    ba = _gated(b, ang_b, a, ang_a, max_dist, angle_gate, period)
    return _pairs(ab, ba, a.shape[0], b.shape[0])


@njit(cache=True)
def host_grid(a, max_dist):
    """All points of the host ``a`` bucketed once for :func:`match_pairs_on_grid` (an ICP keeps
    its host fixed): (x0, y0, mx, my, start, members); ``start[0] < 0`` when ``a`` cannot be
    bucketed (then :func:`match_pairs` is used)."""
    if not _gridable(a, max_dist):
        start = np.full(1, -1, np.int64)
        return 0.0, 0.0, 0, 0, start, np.empty(0, np.int64)
    near = np.arange(a.shape[0])
    return _bucket(a, near, a.shape[0], max_dist * (1.0 + GRID_MARGIN))


@njit(cache=True)
def nearest_on_grid(a, grid, h, b):
    """Closest points both ways between the host ``a``, bucketed in cells of side ``h``
    (``grid`` = :func:`host_grid`), and the points ``b``, in one pass over ``b``: (j_a, d2_a,
    i_b, d2_b) — for each host point the closest point of ``b`` among those whose 3 × 3 host
    cells hold it, for each point of ``b`` the closest host point in those cells (−1 and inf when
    none). Each is the closest point overall whenever that one lies within ``h`` (a nearer or
    equally near point lies within ``h`` too; ties go to the lowest index), so a distance gate
    ≤ ``h`` gives :func:`closest_within`'s result both ways, with its squared distances to the
    bit ((−d)² = d²). :func:`_query` is the one-way scan: ``closest_within`` through this one
    measured 15–30 % slower (n = 50–200), so the two scans stay apart."""
    x0, y0, mx, my, start, members = grid
    na = a.shape[0]
    nb = b.shape[0]
    d2_a = np.full(na, np.inf)
    j_a = np.full(na, -1, np.int64)
    d2_b = np.full(nb, np.inf)
    i_b = np.full(nb, -1, np.int64)
    for j in range(nb):
        bx = b[j, 0]
        by = b[j, 1]
        near, cx, cy = _home_cell(bx, by, x0, y0, mx, my, h)
        if not near:
            continue                      # no host point within h
        for col in range(max(cx - 1, 0), min(cx + 1, mx) + 1):
            for row in range(max(cy - 1, 0), min(cy + 1, my) + 1):
                c = col * (my + 1) + row
                for r in range(start[c], start[c + 1]):
                    i = members[r]
                    dx = bx - a[i, 0]
                    dy = by - a[i, 1]
                    d2 = dx * dx + dy * dy
                    if d2 < d2_b[j] or (d2 == d2_b[j] and i < i_b[j]):
                        d2_b[j] = d2
                        i_b[j] = i
                    if d2 < d2_a[i] or (d2 == d2_a[i] and j < j_a[i]):
                        d2_a[i] = d2
                        j_a[i] = j
    return j_a, d2_a, i_b, d2_b


@njit(cache=True)
def gate_nearest(near, d2, ang_q, ang_t, max_dist, angle_gate, period):
    """The nearest indices of :func:`nearest_on_grid` kept (else −1) when within ``max_dist`` and
    the tangent gate (query tangents ``ang_q``, target tangents ``ang_t``): :func:`_gated`."""
    out = np.full(near.shape[0], -1, np.int64)
    for q in range(near.shape[0]):
        t = near[q]
        if t >= 0 and math.sqrt(d2[q]) <= max_dist and abs(wrap_period(ang_q[q] - ang_t[t], period)) <= angle_gate:
            out[q] = t
    return out


@njit(cache=True)
def match_pairs_on_grid(a, ang_a, grid, b, ang_b, max_dist, angle_gate, period):
    """:func:`match_pairs` with both searches in one pass over ``b`` in the host grid of
    :func:`host_grid` (:func:`nearest_on_grid`; the same pairs)."""
    x0, y0, mx, my, start, members = grid
    if start[0] < 0:
        return match_pairs(a, ang_a, b, ang_b, max_dist, angle_gate, period)
    j_a, d2_a, i_b, d2_b = nearest_on_grid(a, grid, max_dist * (1.0 + GRID_MARGIN), b)
    ab = gate_nearest(j_a, d2_a, ang_a, ang_b, max_dist, angle_gate, period)
    ba = gate_nearest(i_b, d2_b, ang_b, ang_a, max_dist, angle_gate, period)
    return _pairs(ab, ba, a.shape[0], b.shape[0])


@njit(cache=True)
def _pairs(ab, ba, na, nb):
    """Pairs A→B, then the B→A ones not already there, as an (m, 2) int array (i_a, i_b)."""
    out = np.empty((na + nb, 2), np.int64)
    k = 0
    for i in range(na):
        if ab[i] >= 0:
            out[k, 0] = i
            out[k, 1] = ab[i]
            k += 1
    for j in range(nb):
        i = ba[j]
        if i >= 0 and ab[i] != j:
            out[k, 0] = i
            out[k, 1] = j
            k += 1
    return out[:k].copy()


@njit(cache=True)
def _pair_terms(ca, sa, eb, cov_along, cov_across):
    """(m11, m12, m22, det) of C_a + R(θ) C_b R(θ)ᵀ for one pair from cos and sin of the host
    tangent (``ca``, ``sa``) and the placed source tangent ``eb`` = ang_b + θ (eq. 6.4)."""
    dal = cov_along - cov_across
    cb = math.cos(eb)
    sb = math.sin(eb)
    m11 = cov_along * ca * ca + cov_across * sa * sa + cov_along * cb * cb + cov_across * sb * sb
    m22 = cov_along * sa * sa + cov_across * ca * ca + cov_along * sb * sb + cov_across * cb * cb
    m12 = dal * ca * sa + dal * cb * sb
    return m11, m12, m22, m11 * m22 - m12 * m12


@njit(cache=True)
def _pair_info(ang_ai, ang_bj, th, cov_along, cov_across):
    """(m11, m12, m22, det) of C_a + R(θ) C_b R(θ)ᵀ for one pair (eq. 6.4 covariances)."""
    return _pair_terms(math.cos(ang_ai), math.sin(ang_ai), ang_bj + th, cov_along, cov_across)


@njit(cache=True)
def host_trig(ang_a):
    """(n, 2) cos and sin of the host tangents: an ICP keeps its host, so its loop reads them
    instead of taking them again for every pair of every iteration (the same values)."""
    out = np.empty((ang_a.shape[0], 2), np.float64)
    for i in range(ang_a.shape[0]):
        out[i, 0] = math.cos(ang_a[i])
        out[i, 1] = math.sin(ang_a[i])
    return out


@njit(cache=True)
def _pair_cost(a, b, i, j, x, y, c, s, m11, m12, m22, det):
    """dᵢᵀ (C_aᵢ + R C_bᵢ Rᵀ)⁻¹ dᵢ of one pair, dᵢ = a_i − T(b_j), T = (x, y, θ) with cos θ = c."""
    dx = a[i, 0] - (x + c * b[j, 0] - s * b[j, 1])
    dy = a[i, 1] - (y + s * b[j, 0] + c * b[j, 1])
    return (m22 * dx * dx - 2.0 * m12 * dx * dy + m11 * dy * dy) / det


@njit(cache=True)
def gicp_cost(a, ang_a, b, ang_b, pose, pairs, cov_along, cov_across):
    """Eq. 6.5: Σ dᵢᵀ (C_aᵢ + R C_bᵢ Rᵀ)⁻¹ dᵢ, dᵢ = a_i − T(b_j), with the point covariances of
    eq. 6.4 (diag(along, across) rotated to the tangent, R Σ Rᵀ). ``pose`` = (x, y, θ) of T."""
    th = pose[2]
    c = math.cos(th)
    s = math.sin(th)
    total = 0.0
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        m11, m12, m22, det = _pair_info(ang_a[i], ang_b[j], th, cov_along, cov_across)
        total += _pair_cost(a, b, i, j, pose[0], pose[1], c, s, m11, m12, m22, det)
    return total


@njit(cache=True)
def gicp_cost_trig(a, trig_a, b, ang_b, pose, pairs, cov_along, cov_across):
    """:func:`gicp_cost` with the host tangents' cos and sin read from ``trig_a`` (:func:`host_trig`)."""
    th = pose[2]
    c = math.cos(th)
    s = math.sin(th)
    total = 0.0
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        m11, m12, m22, det = _pair_terms(trig_a[i, 0], trig_a[i, 1], ang_b[j] + th, cov_along, cov_across)
        total += _pair_cost(a, b, i, j, pose[0], pose[1], c, s, m11, m12, m22, det)
    return total


# ---------------------------------------------------------------- closest sample of a curve to one point

@njit(cache=True)
def closest_sample(points, x, y):
    """Index of the point of ``points`` closest to (x, y) — the argmin of (pₓ − x)² + (p_y − y)²
    as :meth:`mhmap.geometry.curves.Curve.closest` takes it (first of equal ones; the first NaN
    if any, as numpy's argmin)."""
    best = np.inf
    bi = 0
    for i in range(points.shape[0]):
        dx = points[i, 0] - x
        dy = points[i, 1] - y
        d = dx * dx + dy * dy
        if d != d:
            return i
        if d < best:
            best = d
            bi = i
    return bi


@njit(cache=True)
def min_distance(points, x, y):
    """min over the points of hypot(pₓ − x, p_y − y) (NaN if any distance is NaN, as np.min)."""
    best = np.inf
    for i in range(points.shape[0]):
        d = math.hypot(points[i, 0] - x, points[i, 1] - y)
        if d != d:
            return d
        if d < best:
            best = d
    return best

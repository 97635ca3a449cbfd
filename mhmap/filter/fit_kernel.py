"""Steps 2–3 of the particle-filter update (section 8.14.1) for a batch of distinct ICP starts in
one numba call that releases the GIL, so two threads share the particles' fits.

:func:`fit_batch` computes, for each start, what :func:`mhmap.filter.fits.fit_job_pair`
computes in Python — the (u, θ) ICP of 6.2.1 with the 8.6 prior, the start unmoved, the start
with the fit's heading ("align angle only") — and the 8.10.5 evaluation of each candidate
(:func:`mhmap.filter.fits.evaluate_fit`). The Python functions stay as the reference: the
arithmetic here repeats theirs operation for operation (``SpliceCurve.point_at`` for the host
position, numpy's ``interp`` for the host heading, ``arctan2(sin, cos)`` for wrapping), and the
tests require the same bits. Each candidate is also judged there (:func:`_judge`, the arithmetic
of :func:`mhmap.filter.fits.judge_scalars`, CPython's ``math.hypot`` and ``x ** 2`` included).

The rest of the update's arithmetic is here too, run in the calling thread: the move
(:func:`move_batch`, 8.14.1 step 1), the distinct starts (:func:`start_table`), each particle's
best candidate (:func:`choose_best`, step 4) and the landing reads (:func:`utheta_reads`).

Splices arrive concatenated (``pts``, ``ang``, ``dist``, ``unw`` with ``offsets``), each start
as the index of its splice in that list.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..mapping.kernels import closest_sample, divergence_code, host_grid, min_distance, overlap_metrics_on_grid
from ..mapping.kernels.gauss_newton import _icp_on_grid
from ..mapping.kernels.overlap import _arc

# columns of the outputs, per candidate: floats (pose, arc, dθ, overlap metrics) and ints
X, Y, TH, ARC, DTHETA, OVERLAP, CONTIG, ANG = range(8)
N_FLOAT = 8
MATCHES, KIND = range(2)
N_INT = 2
# and the judgement of each candidate (mhmap.filter.fits.judge_scalars): posDist, reason code, utility, log L
POS, CODE, UTIL, LOGL = range(4)
N_JUDGE = 4


@njit(cache=True, nogil=True)
def _wrap(a):
    """``numpy.arctan2(numpy.sin(a), numpy.cos(a))`` (mhmap.geometry.poses.wrap_angle)."""
    return math.atan2(math.sin(a), math.cos(a))


@njit(cache=True, nogil=True)
def _two_prod(x, y):
    """x·y as hi + lo exactly (Dekker's product with Veltkamp's split)."""
    hi = x * y
    c = 134217729.0 * x                          # 2^27 + 1
    xh = c - (c - x)
    xl = x - xh
    c = 134217729.0 * y
    yh = c - (c - y)
    yl = y - yh
    return hi, ((xh * yh - hi) + xh * yl + xl * yh) + xl * yl


@njit(cache=True, nogil=True)
def _hypot(x, y):
    """``math.hypot(x, y)`` bit for bit. CPython (≥ 3.10) does not call libm's hypot: it scales
    both by the power of two of the larger, sums the squares as exact products into a
    compensated sum and corrects the square root by one Newton step; libm's (numba's
    ``math.hypot``) differs from it in the last bit for about 1 pair in 400. The test checks
    millions of pairs against ``math.hypot``."""
    x = abs(x)
    y = abs(y)
    if math.isinf(x) or math.isinf(y):
        return math.inf
    if math.isnan(x) or math.isnan(y):
        return math.nan
    m = max(x, y)
    if m == 0.0:
        return 0.0
    e = math.frexp(m)[1]
    if e < -1021:                                # subnormal range: lift both by 2^1022 first
        return _hypot(x * 4.49423283715579e+307, y * 4.49423283715579e+307) / 4.49423283715579e+307
    scale = math.ldexp(1.0, -e)
    csum = 1.0
    f1 = 0.0
    f2 = 0.0
    for v in (x * scale, y * scale):
        hi, lo = _two_prod(v, v)
        t = csum + hi
        f2 += (csum - t) + hi
        csum = t
        f1 += lo
    h = math.sqrt(csum - 1.0 + (f1 + f2))
    hi, lo = _two_prod(-h, h)
    t = csum + hi
    f2 += (csum - t) + hi
    csum = t
    f1 += lo
    h += (csum - 1.0 + (f1 + f2)) / (2.0 * h)
    return h / scale


@njit(cache=True, nogil=True)
def _judge(of, oi, pred, jp, oj):
    """:func:`mhmap.filter.fits.judge_scalars` of one candidate row into ``oj`` (N_JUDGE):
    ``pred`` the pose posDist is measured from, ``jp`` = (min_contig_frac, max_pos_dist,
    max_ang_diff, fit_sigma, fit_sigma_ang, 2.0). The 2.0 comes as data so that ``x ** jp[5]``
    calls libm's pow as CPython's ``x ** 2`` does (a constant exponent would be folded into
    x·x, which differs from glibc's pow in about 1 value in 1200)."""
    pos = _hypot(of[X] - pred[0], of[Y] - pred[1])
    ang = of[ANG] if math.isfinite(of[ANG]) else math.pi
    contig = of[CONTIG]
    code = 0
    if oi[MATCHES] == 0:
        code = 1
    elif contig <= jp[0]:
        code = 2
    elif pos >= jp[1]:
        code = 3
    elif ang > jp[2]:
        code = 4
    util = (0.5 - ang) / 0.5 + (contig - 0.5) / 0.5 + (3.0 - pos) / 3.0 + 1.0 - (0.5 if oi[KIND] != 0 else 0.0)
    if code:
        ll = -200.0                              # fits.REJECTED_LOGL
    else:
        floor = 1e-9 if 1e-9 > contig else contig      # Python's max(contig, 1e-9), NaN kept
        ll = -0.5 * (of[OVERLAP] / jp[3]) ** jp[5] - 0.5 * (ang / jp[4]) ** jp[5] + math.log(floor)
    oj[POS] = pos
    oj[CODE] = code
    oj[UTIL] = util
    oj[LOGL] = ll


@njit(cache=True, nogil=True)
def _better(a0, a1, a2, b0, b1, b2):
    """Python's ``(a0, a1, a2) > (b0, b1, b2)`` for floats (the first unequal item decides)."""
    if a0 != b0:
        return a0 > b0
    if a1 != b1:
        return a1 > b1
    return a2 > b2


@njit(cache=True, nogil=True)
def choose_best(out_f, out_j, job_sp, ptr, idx, predicted, has_pred, mp, best_j, best_c, total):
    """Step 4 of 8.14.1 (:func:`mhmap.filter.fits.best_fits`) on the judged rows: for particle i
    (its starts ``idx[ptr[i]:ptr[i + 1]]``) the accepted candidate of highest log L + motion
    bias against ``predicted[i]`` (when ``has_pred``), utility then the lower splice index
    breaking ties; with none accepted, the one of highest utility. Writes its start and
    candidate (−1 for none) and its total log L (the motion bias added when accepted).
    ``mp`` = (motion σ_pos, σ_θ, 2.0), the 2.0 as data (see :func:`_judge`)."""
    for i in range(ptr.shape[0] - 1):
        bj = -1
        bc = -1
        k0 = 0.0
        k1 = 0.0
        k2 = 0.0
        for q in range(ptr[i], ptr[i + 1]):
            j = idx[q]
            for c in range(3):
                if out_j[j, c, CODE] != 0:
                    continue
                m = out_j[j, c, LOGL]
                if has_pred:
                    d = _hypot(out_f[j, c, X] - predicted[i, 0], out_f[j, c, Y] - predicted[i, 1])
                    a = abs(_wrap(out_f[j, c, TH] - predicted[i, 2]))
                    m = m + (-0.5 * (d / mp[0]) ** mp[2] - 0.5 * (a / mp[1]) ** mp[2])
                if bj < 0 or _better(m, out_j[j, c, UTIL], -job_sp[j], k0, k1, k2):
                    bj, bc, k0, k1, k2 = j, c, m, out_j[j, c, UTIL], -job_sp[j]
        if bj < 0:                               # none accepted: the rejected one of highest utility
            k0 = -200.0                          # fits.REJECTED_LOGL (also with no start at all)
            for q in range(ptr[i], ptr[i + 1]):
                j = idx[q]
                for c in range(3):
                    if bj < 0 or _better(out_j[j, c, UTIL], -job_sp[j], 0.0, k1, k2, 0.0):
                        bj, bc, k1, k2 = j, c, out_j[j, c, UTIL], -job_sp[j]
        best_j[i] = bj
        best_c[i] = bc
        total[i] = k0


@njit(cache=True, nogil=True)
def _xy_at(pts, dist, d):
    """Position of ``SpliceCurve.point_at(d)``: clamped arc, linear between samples."""
    n = dist.shape[0]
    L = dist[n - 1]
    if d < 0.0:
        d = 0.0
    elif d > L:
        d = L
    i = np.searchsorted(dist, d)                 # bisect_left
    if i < 1:
        i = 1
    elif i > n - 1:
        i = n - 1
    span = dist[i] - dist[i - 1]
    t = (d - dist[i - 1]) / span if span > 0 else 0.0
    return pts[i - 1, 0] + t * (pts[i, 0] - pts[i - 1, 0]), pts[i - 1, 1] + t * (pts[i, 1] - pts[i - 1, 1])


@njit(cache=True, nogil=True)
def _interp(x, xp, fp):
    """``numpy.interp(x, xp, fp)`` for one x inside [xp[0], xp[-1]] (numpy's arithmetic)."""
    n = xp.shape[0]
    j = np.searchsorted(xp, x, side="right") - 1
    if j < 0:
        return fp[0]
    if j >= n - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[j]


@njit(cache=True, nogil=True)
def _host_frame(pts, dist, unw, arc):
    """:func:`mhmap.mapping.icp.host_frame`: (x, y, heading), straight past either end."""
    n = dist.shape[0]
    L = dist[n - 1]
    if arc < 0.0:
        px, py = _xy_at(pts, dist, 0.0)
        h = unw[0]
        return px + arc * math.cos(h), py + arc * math.sin(h), h
    if arc > L:
        px, py = _xy_at(pts, dist, L)
        h = unw[n - 1]
        e = arc - L
        return px + e * math.cos(h), py + e * math.sin(h), h
    px, py = _xy_at(pts, dist, arc)
    return px, py, _interp(arc, dist, unw)


@njit(cache=True, nogil=True)
def _utheta(pts, dist, unw, x, y, th):
    """:func:`mhmap.filter.splice_frames.splice_utheta` of the pose (x, y, θ)."""
    d = dist[closest_sample(pts, x, y)]          # SpliceCurve.closest
    return d, _wrap(th - _host_frame(pts, dist, unw, d)[2])


@njit(cache=True, nogil=True)
def _compose(ax, ay, ath, bx, by, bth):
    """:func:`mhmap.geometry.poses.compose` of two poses."""
    c = math.cos(ath)
    s = math.sin(ath)
    return ax + c * bx - s * by, ay + s * bx + c * by, _wrap(ath + bth)


@njit(cache=True, nogil=True)
def _evaluate(pts, ang, grid, arc, b, ang_b, pose, icp_p, div_p, of, oi):
    """The overlap metrics (:func:`mhmap.mapping.overlap.compare`) and divergence kind of
    ``pose`` into the rows ``of`` / ``oi``; ``grid``/``arc``: the splice bucketed
    (:func:`~mhmap.mapping.kernels.host_grid`) and its arc length; ``icp_p`` = (match_dist,
    angle_gate, period, cov_along, cov_across), ``div_p`` = (contig_gate, div_dist, div_ang)."""
    n, s, sa, _, contig = overlap_metrics_on_grid(pts, ang, grid, arc, b, ang_b, pose, icp_p[0], icp_p[1], icp_p[2],
                                                  div_p[0], icp_p[3], icp_p[4])
    of[X] = pose[0]
    of[Y] = pose[1]
    of[TH] = pose[2]
    of[OVERLAP] = s / n if n > 0 else np.inf
    of[CONTIG] = contig
    of[ANG] = sa / n if n > 0 else np.inf
    oi[MATCHES] = n
    oi[KIND] = divergence_code(pts, ang, b, ang_b, pose, div_p[1], div_p[2], icp_p[2], -1.0)


@njit(cache=True, nogil=True)
def fit_batch(pts_all, ang_all, dist_all, unw_all, offsets, job_splice, job_start, b, ang_b, ref, inv_ref, icp_p, max_iter,
              cost_tol, prior_w, div_p, jp, order, first, step, out_f, out_i, out_j):
    """Starts ``order[first]``, ``order[first + step]``, …: the three candidates of
    ``fit_job_pair`` each (:func:`_fit_start`), written into ``out_f`` (k, 3, N_FLOAT) and
    ``out_i`` (k, 3, N_INT). ``order``: the starts grouped by splice (:func:`by_splice`), so that
    each splice is bucketed once per run of its starts; the result does not depend on it.
    ``b``/``ang_b``: the node's curve and tangents in the node frame; ``ref``: its reference point
    (x, y, tangent), ``inv_ref`` the inverse pose. Each candidate is judged (:func:`_judge`, posDist
    from its start) into ``out_j`` (k, 3, N_JUDGE)."""
    cur = -1
    grid = host_grid(pts_all[:0], icp_p[0])      # (typed here; every splice is bucketed below)
    arc_s = 0.0
    for q in range(first, order.shape[0], step):
        r = order[q]
        s = job_splice[r]
        o0 = offsets[s]
        o1 = offsets[s + 1]
        pts = pts_all[o0:o1]
        if s != cur:
            cur = s
            grid = host_grid(pts, icp_p[0])
            arc_s = _arc(pts)
        _fit_start(pts, ang_all[o0:o1], dist_all[o0:o1], unw_all[o0:o1], grid, arc_s, job_start[r], b, ang_b, ref,
                   inv_ref, icp_p, max_iter, cost_tol, prior_w, div_p, out_f[r], out_i[r])
        for c in range(3):
            _judge(out_f[r, c], out_i[r, c], job_start[r], jp, out_j[r, c])


@njit(cache=True, nogil=True)
def _fit_start(pts, ang, dist, unw, grid, arc_s, start, b, ang_b, ref, inv_ref, icp_p, max_iter, cost_tol, prior_w,
               div_p, of, oi):
    """The three candidates of one start on one splice into ``of`` (3, N_FLOAT) / ``oi`` (3, N_INT):
    the ICP fit, the start itself and the start with the fit's heading (``fit_job_pair``)."""
    # the ICP fit (fit_job): start converted through the placed reference point (utheta_from_pose)
    px, py, pth = _compose(start[0], start[1], start[2], ref[0], ref[1], ref[2])
    p0 = np.empty(2, np.float64)
    p0[0], p0[1] = _utheta(pts, dist, unw, px, py, pth)
    params, _, _ = _icp_on_grid(grid, pts, ang, b, ang_b, p0.copy(), 1, dist, unw, inv_ref, icp_p[0], icp_p[1],
                                icp_p[2], icp_p[3], icp_p[4], max_iter, cost_tol, p0, prior_w)
    hx, hy, hh = _host_frame(pts, dist, unw, params[0])
    pose = np.empty(3, np.float64)
    pose[0], pose[1], pose[2] = _compose(hx, hy, hh + params[1], inv_ref[0], inv_ref[1], inv_ref[2])
    arc = params[0]
    dth = _wrap(params[1])
    if not (math.isfinite(pose[0]) and math.isfinite(pose[1]) and math.isfinite(pose[2])):
        pose[0], pose[1], pose[2] = start[0], start[1], start[2]
    _evaluate(pts, ang, grid, arc_s, b, ang_b, pose, icp_p, div_p, of[0], oi[0])
    of[0, ARC] = arc
    of[0, DTHETA] = dth
    # the start itself
    u0, th0 = _utheta(pts, dist, unw, start[0], start[1], start[2])
    _evaluate(pts, ang, grid, arc_s, b, ang_b, start.copy(), icp_p, div_p, of[1], oi[1])
    of[1, ARC] = u0
    of[1, DTHETA] = th0
    # the start at its own arc with the fit's heading and lateral offset
    if oi[0, MATCHES] > 0:
        u1, th1 = _utheta(pts, dist, unw, pose[0], pose[1], pose[2])
        fx, fy, fh = _host_frame(pts, dist, unw, u1)
        lat = -(pose[0] - fx) * math.sin(fh) + (pose[1] - fy) * math.cos(fh)
        gx, gy, gh = _host_frame(pts, dist, unw, u0)
        c = math.cos(gh)
        sn = math.sin(gh)
        aligned = np.empty(3, np.float64)
        aligned[0] = gx - sn * lat
        aligned[1] = gy + c * lat
        aligned[2] = _wrap(gh + th1)
        _evaluate(pts, ang, grid, arc_s, b, ang_b, aligned, icp_p, div_p, of[2], oi[2])
        of[2, ARC] = u0
        of[2, DTHETA] = th1
    else:
        of[2] = of[1]
        oi[2] = oi[1]


def by_splice(job_splice) -> np.ndarray:
    """The starts' order for :func:`fit_batch`: grouped by splice, in start order within one."""
    return np.argsort(np.asarray(job_splice), kind="stable").astype(np.int64)


# ---------------------------------------------------------------- the particles' own reads of their splices

@njit(cache=True, nogil=True)
def move_batch(pts_all, dist_all, unw_all, offsets, rows, prev, motion, noise, sig_arc, sig_theta, preds, out_u, out_th,
               out_pose):
    """Step 1 of 8.14.1 (:func:`mhmap.filter.particles.move`): each particle's predicted pose
    ``prev`` ∘ ``motion`` into ``preds``; for a particle with a splice (``rows`` ≥ 0) the
    prediction projected on the splice, carried past a splice end along the end tangent,
    displaced by ``sig_arc``·noise along it, heading offset + ``sig_theta``·noise, the predicted
    lateral offset kept, into u, θ and the pose (a particle without one keeps the prediction)."""
    for i in range(rows.shape[0]):
        preds[i, 0], preds[i, 1], preds[i, 2] = _compose(prev[i, 0], prev[i, 1], prev[i, 2], motion[0], motion[1],
                                                         motion[2])
        k = rows[i]
        if k < 0:
            out_pose[i] = preds[i]
            continue
        o0 = offsets[k]
        o1 = offsets[k + 1]
        pts = pts_all[o0:o1]
        dist = dist_all[o0:o1]
        unw = unw_all[o0:o1]
        px, py, pth = preds[i, 0], preds[i, 1], preds[i, 2]
        u, th = _utheta(pts, dist, unw, px, py, pth)
        L = dist[dist.shape[0] - 1]
        along = 0.0
        if not (0.0 < u < L):                           # splice_frames.beyond
            bx, by, bh = _host_frame(pts, dist, unw, u)
            d = (px - bx) * math.cos(bh) + (py - by) * math.sin(bh)
            if (u >= L and d > 0) or (u <= 0.0 and d < 0):
                along = d
        u = u + along + sig_arc * noise[i, 0]
        th = th + sig_theta * noise[i, 1]
        hx, hy, hh = _host_frame(pts, dist, unw, u)
        fx, fy, fh = _host_frame(pts, dist, unw, u - sig_arc * noise[i, 0])
        lat = -(px - fx) * math.sin(fh) + (py - fy) * math.cos(fh)      # splice_frames.lateral
        c = math.cos(hh)
        sn = math.sin(hh)
        out_u[i] = u
        out_th[i] = th
        out_pose[i, 0] = hx - sn * lat
        out_pose[i, 1] = hy + c * lat
        out_pose[i, 2] = _wrap(hh + th)


@njit(cache=True, nogil=True)
def _farther_than(pts, x, y, dist):
    """``min_distance(pts, x, y) > dist`` from the squared distances, the hypots taken only when
    the nearest squared distance is within 10⁻⁹ (relative) of dist² (the same answer)."""
    if not dist >= 0.0:
        return min_distance(pts, x, y) > dist
    best = np.inf
    for i in range(pts.shape[0]):
        dx = pts[i, 0] - x
        dy = pts[i, 1] - y
        d = dx * dx + dy * dy
        if d != d:
            return False                         # a NaN distance: min_distance is NaN, never > dist
        if d < best:
            best = d
    lim = dist * dist
    if best > lim * (1.0 + 1e-9):
        return True
    if best < lim * (1.0 - 1e-9):
        return False
    return min_distance(pts, x, y) > dist


@njit(cache=True, nogil=True)
def start_table(pts_all, dist_all, unw_all, offsets, pair_row, pair_own, own_ut, poses, local_dist, qa, qt,
                job_of_pair, job_pair, job_start):
    """Step 2 of 8.14.1's distinct starts (:func:`mhmap.filter.fits.icp_jobs_ref`) for the
    (particle, splice) pairs in particle then splice order: a pair is local when it is the
    particle's own splice (``pair_own``; its (u, θ) is ``own_ut``) or the pose passes within
    ``local_dist`` of the splice (then (u, θ) are read on it); its start is keyed by the splice's
    packed row and (u / ``qa``, θ / ``qt``) rounded half to even. Writes each pair's start index
    (−1 if not local) and, per distinct start in order of first appearance, its first pair and
    quantized start pose (host frame at the arc quantum, heading + θ quantum). Returns the
    number of starts. A new key is looked up among the starts of its splice so far (a splice
    has tens of distinct starts)."""
    last = np.full(offsets.shape[0], -1, np.int64)      # per splice row: its latest start
    prev = np.empty(job_of_pair.shape[0], np.int64)     # per start: the previous start of its splice
    job_key = np.empty((job_of_pair.shape[0], 2))      # per start: its (arc, heading) quanta
    k = 0
    for m in range(pair_row.shape[0]):
        r = pair_row[m]
        o0 = offsets[r]
        o1 = offsets[r + 1]
        pts = pts_all[o0:o1]
        if pair_own[m]:
            u = own_ut[m, 0]
            th = own_ut[m, 1]
        else:
            if _farther_than(pts, poses[m, 0], poses[m, 1], local_dist):
                job_of_pair[m] = -1
                continue
            u, th = _utheta(pts, dist_all[o0:o1], unw_all[o0:o1], poses[m, 0], poses[m, 1], poses[m, 2])
        ku = np.rint(u / qa)
        kt = np.rint(th / qt)
        j = last[r]
        while j >= 0 and not (job_key[j, 0] == ku and job_key[j, 1] == kt):
            j = prev[j]
        if j < 0:
            j = k
            prev[k] = last[r]
            last[r] = k
            hx, hy, hh = _host_frame(pts, dist_all[o0:o1], unw_all[o0:o1], ku * qa)
            job_pair[k] = m
            job_key[k, 0] = ku
            job_key[k, 1] = kt
            job_start[k, 0] = hx
            job_start[k, 1] = hy
            job_start[k, 2] = _wrap(hh + kt * qt)
            k += 1
        job_of_pair[m] = j
    return k


@njit(cache=True, nogil=True)
def utheta_reads(pts_all, dist_all, unw_all, offsets, rows, poses, out_u, out_th):
    """For each (splice row, pose) pair: the pose's (u, θ) on the splice
    (:func:`mhmap.filter.splice_frames.splice_utheta`)."""
    for m in range(rows.shape[0]):
        k = rows[m]
        o0 = offsets[k]
        o1 = offsets[k + 1]
        out_u[m], out_th[m] = _utheta(pts_all[o0:o1], dist_all[o0:o1], unw_all[o0:o1], poses[m, 0], poses[m, 1],
                                      poses[m, 2])

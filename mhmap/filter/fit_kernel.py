"""Steps 2–3 of the particle-filter update (section 8.14.1) for a batch of distinct ICP starts in
one numba call that releases the GIL, so two threads share the particles' fits.

:func:`fit_batch` computes, for each start, what :func:`mhmap.filter.fits.fit_job_pair`
computes in Python — the (u, θ) ICP of 6.2.1 with the 8.6 prior, the start unmoved, the start
with the fit's heading ("align angle only") — and the 8.10.5 evaluation of each candidate
(:func:`mhmap.filter.fits.evaluate_fit`). The Python functions stay as the reference: the
arithmetic here repeats theirs operation for operation (``SpliceCurve.point_at`` for the host
position, numpy's ``interp`` for the host heading, ``arctan2(sin, cos)`` for wrapping), and the
tests require the same bits.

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


@njit(cache=True, nogil=True)
def _wrap(a):
    """``numpy.arctan2(numpy.sin(a), numpy.cos(a))`` (mhmap.geometry.poses.wrap_angle)."""
    return math.atan2(math.sin(a), math.cos(a))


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
              cost_tol, prior_w, div_p, order, first, step, out_f, out_i):
    """Starts ``order[first]``, ``order[first + step]``, …: the three candidates of
    ``fit_job_pair`` each (:func:`_fit_start`), written into ``out_f`` (k, 3, N_FLOAT) and
    ``out_i`` (k, 3, N_INT). ``order``: the starts grouped by splice (:func:`by_splice`), so that
    each splice is bucketed once per run of its starts; the result does not depend on it.
    ``b``/``ang_b``: the node's curve and tangents in the node frame; ``ref``: its reference point
    (x, y, tangent), ``inv_ref`` the inverse pose."""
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
def move_batch(pts_all, dist_all, unw_all, offsets, rows, preds, noise, sig_arc, sig_theta, out_u, out_th, out_pose):
    """Step 1 of 8.14.1 (:func:`mhmap.filter.particles.move`) for each particle with a splice
    (``rows`` ≥ 0): its predicted pose projected on the splice, carried past a splice end along
    the end tangent, displaced by ``sig_arc``·noise along it, heading offset + ``sig_theta``·noise,
    the predicted lateral offset kept. Writes u, θ and the pose."""
    for i in range(rows.shape[0]):
        k = rows[i]
        if k < 0:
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
def splice_reads(pts_all, dist_all, unw_all, offsets, rows, poses, out_d, out_u, out_th):
    """For each (splice row, pose) pair: the pose's distance to the splice
    (:func:`mhmap.filter.splice_frames.splice_distance`) and its (u, θ) on it
    (:func:`mhmap.filter.splice_frames.splice_utheta`)."""
    for m in range(rows.shape[0]):
        k = rows[m]
        o0 = offsets[k]
        o1 = offsets[k + 1]
        pts = pts_all[o0:o1]
        out_d[m] = min_distance(pts, poses[m, 0], poses[m, 1])
        out_u[m], out_th[m] = _utheta(pts, dist_all[o0:o1], unw_all[o0:o1], poses[m, 0], poses[m, 1], poses[m, 2])

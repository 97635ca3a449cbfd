"""Plain-numpy references of the curve-registration kernels in :mod:`mhmap.mapping.kernels`
(and networkx references of its pixel-tree kernels, at the end).

Each function here computes exactly what its numba twin computes (same gates, same tie rule:
the first of equally close points wins, same output order), written with whole-array numpy
operations. Tests check the two agree on seeded random curves; ``mhmap bench kernels`` prints
the speed ratio. See the kernel module for the definitions (section 6.2.2, eqs. 6.4–6.5).
"""
from __future__ import annotations

import math

import numpy as np


def wrap_period(d, period):
    """``d`` wrapped to [−period/2, period/2) (period 2π: directed tangents, π: undirected)."""
    return d - period * np.floor(d / period + 0.5)


def _sqdist(a, b):
    dx = a[:, 0][:, None] - b[:, 0][None, :]
    dy = a[:, 1][:, None] - b[:, 1][None, :]
    return dx * dx + dy * dy


def closest_indices(a, b):
    """For every point of ``a`` the index of its closest point of ``b`` and that distance."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    d2 = _sqdist(a, b)
    idx = np.argmin(d2, axis=1)
    return idx.astype(np.int64), np.sqrt(d2[np.arange(len(a)), idx])


def closest_within(a, b, max_dist):
    """:func:`closest_indices` where the distance is within ``max_dist``, else −1 and inf."""
    idx, dist = closest_indices(a, b)
    ok = dist <= max_dist
    return np.where(ok, idx, -1).astype(np.int64), np.where(ok, dist, np.inf)


def _gated(a, ang_a, b, ang_b, max_dist, angle_gate, period):
    d2 = _sqdist(a, b)
    idx = np.argmin(d2, axis=1)
    best = d2[np.arange(len(a)), idx]
    dang = np.abs(wrap_period(ang_a - ang_b[idx], period))
    ok = (best <= max_dist * max_dist) & (dang <= angle_gate)
    return np.where(ok, idx, -1)


def match_pairs(a, ang_a, b, ang_b, max_dist, angle_gate, period):
    """Gated closest-point pairs A→B then the new ones of B→A, as an (m, 2) int array (i_a, i_b)."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    ab = _gated(a, ang_a, b, ang_b, max_dist, angle_gate, period)
    ba = _gated(b, ang_b, a, ang_a, max_dist, angle_gate, period)
    ia = np.flatnonzero(ab >= 0)
    first = np.column_stack([ia, ab[ia]])
    jb = np.flatnonzero(ba >= 0)
    new = ab[ba[jb]] != jb
    second = np.column_stack([ba[jb][new], jb[new]])
    return np.concatenate([first, second]).astype(np.int64).reshape(-1, 2)


def tangent_covariances(angles, cov_along, cov_across):
    """Eq. 6.4: diag(along, across) rotated to each tangent angle, R Σ Rᵀ, shape (n, 2, 2)."""
    c, s = np.cos(angles), np.sin(angles)
    out = np.empty((len(angles), 2, 2))
    out[:, 0, 0] = cov_along * c * c + cov_across * s * s
    out[:, 1, 1] = cov_along * s * s + cov_across * c * c
    out[:, 0, 1] = out[:, 1, 0] = (cov_along - cov_across) * c * s
    return out


def gicp_cost(a, ang_a, b, ang_b, pose, pairs, cov_along, cov_across):
    """Eq. 6.5: Σ dᵢᵀ (C_aᵢ + R C_bᵢ Rᵀ)⁻¹ dᵢ with dᵢ = a_i − T(b_j) over the matched pairs."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    if len(pairs) == 0:
        return 0.0
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    bi = b[pairs[:, 1]]
    tb = np.column_stack([x + c * bi[:, 0] - s * bi[:, 1], y + s * bi[:, 0] + c * bi[:, 1]])
    d = a[pairs[:, 0]] - tb
    m = tangent_covariances(ang_a[pairs[:, 0]], cov_along, cov_across) \
        + tangent_covariances(ang_b[pairs[:, 1]] + th, cov_along, cov_across)
    sol = np.linalg.solve(m, d[:, :, None])[:, :, 0]
    return float(np.sum(d * sol))


# ---------------------------------------------------------------- Gauss-Newton / LM minimization of eq. 6.5
# (numpy twins of the kernels of the same names; see mapping/kernels.py for the method)

LM_LAMBDA0 = 1e-6
LM_MAX_INNER = 8
LM_MAX_TRIES = 8
LM_STEP_TOL = 1e-9
CYCLE_TOL = 1e-10


def gicp_weights(ang_a, ang_b, th, pairs, cov_along, cov_across):
    """Per pair (w11, w12, w22) of Wᵢ = (C_aᵢ + R(θ) C_bᵢ R(θ)ᵀ)⁻¹, shape (m, 3)."""
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    m = tangent_covariances(ang_a[pairs[:, 0]], cov_along, cov_across) \
        + tangent_covariances(ang_b[pairs[:, 1]] + th, cov_along, cov_across)
    winv = np.linalg.inv(m) if len(pairs) else np.zeros((0, 2, 2))
    return np.column_stack([winv[:, 0, 0], winv[:, 0, 1], winv[:, 1, 1]]).reshape(-1, 3)


def _residuals(a, b, pose, pairs):
    c, s = np.cos(pose[2]), np.sin(pose[2])
    bi = b[pairs[:, 1]]
    d = a[pairs[:, 0]] - np.column_stack([pose[0] + c * bi[:, 0] - s * bi[:, 1],
                                          pose[1] + s * bi[:, 0] + c * bi[:, 1]])
    return d, bi, c, s


def _wmat(w):
    return np.stack([np.stack([w[:, 0], w[:, 1]], -1), np.stack([w[:, 1], w[:, 2]], -1)], -2)


def weighted_cost(a, b, pose, pairs, w):
    """Σ dᵢᵀ Wᵢ dᵢ with fixed weights ``w`` (rows (w11, w12, w22))."""
    d, _, _, _ = _residuals(a, b, pose, pairs)
    return float(np.einsum("ki,kij,kj->", d, _wmat(w), d))


def host_pose_jac(host_pts, host_dist, host_ang, inv_ref, params):
    """Pose of the source frame at (u, θ) on the host and ∂pose/∂(u, θ), shape (3,), (3, 2)."""
    u, dth = float(params[0]), float(params[1])
    n = len(host_dist)
    L = host_dist[-1]
    if u < 0.0 or u > L:
        e = 0 if u < 0.0 else n - 1
        h = host_ang[e]
        t = np.array([np.cos(h), np.sin(h)])
        hxy = host_pts[e] + (u - host_dist[e]) * t
        dhxy, dh = t, 0.0
    else:
        i = int(np.clip(np.searchsorted(host_dist, u), 1, n - 1))
        span = host_dist[i] - host_dist[i - 1]
        t = (u - host_dist[i - 1]) / span if span > 0 else 0.0
        inv = 1.0 / span if span > 0 else 0.0
        hxy = host_pts[i - 1] + t * (host_pts[i] - host_pts[i - 1])
        h = host_ang[i - 1] + t * (host_ang[i] - host_ang[i - 1])
        dhxy = (host_pts[i] - host_pts[i - 1]) * inv
        dh = (host_ang[i] - host_ang[i - 1]) * inv
    phi = h + dth
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    drot = np.array([[-np.sin(phi), -np.cos(phi)], [np.cos(phi), -np.sin(phi)]])
    q = np.asarray(inv_ref[:2], np.float64)
    pose = np.concatenate([hxy + rot @ q, [wrap_period(phi + inv_ref[2], 2.0 * np.pi)]])
    rq = drot @ q
    jac = np.column_stack([np.concatenate([dhxy + rq * dh, [dh]]), np.concatenate([rq, [1.0]])])
    return pose, jac


def params_pose_jac(mode, params, host_pts, host_dist, host_ang, inv_ref):
    if mode == 0:
        return np.array(params, np.float64), np.eye(3)
    return host_pose_jac(host_pts, host_dist, host_ang, inv_ref, params)


def gn_normal(a, b, pose, dpose, pairs, w):
    """H = Σ Jᵢᵀ Wᵢ Jᵢ, g = Σ Jᵢᵀ Wᵢ dᵢ, cost = Σ dᵢᵀ Wᵢ dᵢ at ``pose`` (Jᵢ = ∂dᵢ/∂pose · dpose)."""
    d, bi, c, s = _residuals(a, b, pose, pairs)
    m = len(d)
    jpose = np.zeros((m, 2, 3))
    jpose[:, 0, 0] = -1.0
    jpose[:, 1, 1] = -1.0
    jpose[:, 0, 2] = s * bi[:, 0] + c * bi[:, 1]
    jpose[:, 1, 2] = -c * bi[:, 0] + s * bi[:, 1]
    J = jpose @ dpose                                 # (m, 2, k)
    W = _wmat(w)
    WJ = W @ J
    H = np.einsum("kai,kaj->ij", J, WJ)
    g = np.einsum("kai,ka->i", WJ, d)
    return H, g, float(np.einsum("ki,kij,kj->", d, W, d))


def _prior_diff(p, prior0):
    d = np.asarray(p, np.float64) - np.asarray(prior0, np.float64)
    d[-1] = wrap_period(d[-1], 2.0 * np.pi)
    return d


def prior_cost(p, prior0, prior_w):
    """Σ w_q (p_q − p0_q)² (heading = last parameter, wrapped); the 8.6 motion prior."""
    w = np.asarray(prior_w, np.float64)
    d = np.where(w > 0, _prior_diff(p, prior0), 0.0)
    return float(np.sum(w * d * d))


def add_prior(p, prior0, prior_w, H, g):
    """H += diag w, g += w (p − p0) in place; returns the prior cost."""
    w = np.asarray(prior_w, np.float64)
    d = np.where(w > 0, _prior_diff(p, prior0), 0.0)
    H[np.diag_indices(len(w))] += w
    g += w * d
    return float(np.sum(w * d * d))


def gn_minimize(a, b, params, mode, host_pts, host_dist, host_ang, inv_ref, pairs, w, cost_tol):
    """Levenberg–Marquardt on the fixed-weight cost (same schedule as the kernel)."""
    z = np.zeros(len(params))
    return gn_minimize_prior(a, b, params, mode, host_pts, host_dist, host_ang, inv_ref, pairs, w, cost_tol, z, z)


def gn_minimize_prior(a, b, params, mode, host_pts, host_dist, host_ang, inv_ref, pairs, w, cost_tol, prior0, prior_w):
    """Levenberg–Marquardt on the fixed-weight cost plus the motion prior (as the kernel)."""
    p = np.array(params, np.float64)
    pose, dp = params_pose_jac(mode, p, host_pts, host_dist, host_ang, inv_ref)
    H, g, cost = gn_normal(a, b, pose, dp, pairs, w)
    cost += add_prior(p, prior0, prior_w, H, g)
    lam = LM_LAMBDA0
    for _ in range(LM_MAX_INNER):
        accepted, step_norm, new_cost = False, 0.0, cost
        for _t in range(LM_MAX_TRIES):
            A = H + np.diag(lam * np.diag(H) + 1e-12)
            try:
                delta = np.linalg.solve(A, -g)
            except np.linalg.LinAlgError:
                delta = np.full_like(g, np.nan)
            if not np.all(np.isfinite(delta)):
                lam *= 10.0
                continue
            trial = p + delta
            tpose, _ = params_pose_jac(mode, trial, host_pts, host_dist, host_ang, inv_ref)
            tc = weighted_cost(a, b, tpose, pairs, w) + prior_cost(trial, prior0, prior_w)
            if tc <= cost:
                step_norm = float(np.linalg.norm(delta))
                p, new_cost, accepted = trial, tc, True
                lam = max(lam * 0.1, 1e-12)
                break
            lam *= 10.0
        if not accepted:
            break
        drop = cost - new_cost
        pose, dp = params_pose_jac(mode, p, host_pts, host_dist, host_ang, inv_ref)
        H, g, cost = gn_normal(a, b, pose, dp, pairs, w)
        cost += add_prior(p, prior0, prior_w, H, g)
        if drop < 0.1 * cost_tol or step_norm < LM_STEP_TOL:
            break
    return p, cost


def interior_pairs(pairs, na, nb):
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    ia, ib = pairs[:, 0], pairs[:, 1]
    return pairs[(ia > 0) & (ia < na - 1) & (ib > 0) & (ib < nb - 1)]


def icp_gn(a, ang_a, b, ang_b, params0, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
           cov_along, cov_across, max_iter, cost_tol):
    """:func:`icp_gn_prior` without a prior."""
    z = np.zeros(len(params0))
    return icp_gn_prior(a, ang_a, b, ang_b, params0, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                        cov_along, cov_across, max_iter, cost_tol, z, z)


def icp_gn_prior(a, ang_a, b, ang_b, params0, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                 cov_along, cov_across, max_iter, cost_tol, prior0, prior_w):
    """The ICP loop of section 6.2.2 with :func:`gn_minimize_prior` inside, stopping on the
    change of the MAP cost, ``max_iter`` or a 2-cycle (as the kernel); returns (params,
    iterations, converged)."""
    p = np.array(params0, np.float64)
    prev, converged, it = np.inf, False, 0
    p_prev = p_prev2 = p.copy()
    for it in range(1, max_iter + 1):
        pose, _ = params_pose_jac(mode, p, a, host_dist, host_ang, inv_ref)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        tb = np.column_stack([pose[0] + c * b[:, 0] - s * b[:, 1], pose[1] + s * b[:, 0] + c * b[:, 1]])
        pairs = interior_pairs(match_pairs(a, ang_a, tb, ang_b + pose[2], max_dist, angle_gate, period),
                               len(a), len(b))
        if len(pairs) == 0:
            break
        w = gicp_weights(ang_a, ang_b, pose[2], pairs, cov_along, cov_across)
        p, _ = gn_minimize_prior(a, b, p, mode, a, host_dist, host_ang, inv_ref, pairs, w, cost_tol, prior0, prior_w)
        pose, _ = params_pose_jac(mode, p, a, host_dist, host_ang, inv_ref)
        cost = gicp_cost(a, ang_a, b, ang_b, pose, pairs, cov_along, cov_across) + prior_cost(p, prior0, prior_w)
        if it > 1 and abs(prev - cost) < cost_tol:
            converged = True
            break
        if it > 2 and np.max(np.abs(p - p_prev2)) < CYCLE_TOL:
            if prev < cost:
                p = p_prev
            break
        p_prev2, p_prev, prev = p_prev, p.copy(), cost
    return p, it, converged


def icp_full_prior(a, ang_a, b, ang_b, init, max_dist, angle_gate, period, cov_along, cov_across, max_iter, cost_tol,
                   prior0, prior_w):
    """One full-pose ICP and the eq. 6.5 cost at its result (θ wrapped), as the kernel."""
    empty = np.empty(0)
    p, it, conv = icp_gn_prior(a, ang_a, b, ang_b, init, 0, empty, empty, np.zeros(3), max_dist, angle_gate, period,
                               cov_along, cov_across, max_iter, cost_tol, prior0, prior_w)
    pose = np.array([p[0], p[1], math.atan2(math.sin(p[2]), math.cos(p[2]))])
    cost, n = placed_cost(a, ang_a, b, ang_b, pose, max_dist, angle_gate, period, cov_along, cov_across)
    return pose, it, conv, cost, n


def icp_gn_many(a, ang_a, b, ang_b, starts, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                cov_along, cov_across, max_iter, cost_tol):
    z = np.zeros(np.asarray(starts).shape[1])
    return icp_gn_many_prior(a, ang_a, b, ang_b, starts, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate,
                             period, cov_along, cov_across, max_iter, cost_tol, z, z)


def icp_gn_many_prior(a, ang_a, b, ang_b, starts, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                      cov_along, cov_across, max_iter, cost_tol, prior0, prior_w):
    rows = [icp_gn_prior(a, ang_a, b, ang_b, s, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                         cov_along, cov_across, max_iter, cost_tol, prior0, prior_w)
            for s in np.asarray(starts, np.float64)]
    return (np.array([r[0] for r in rows]).reshape(len(rows), -1), np.array([r[1] for r in rows], np.int64),
            np.array([r[2] for r in rows], bool))


def closest_sample(points, x, y):
    """Index of the point of ``points`` closest to (x, y) (numpy argmin, as Curve.closest)."""
    return int(np.argmin(np.sum((np.asarray(points, np.float64) - np.array([x, y])) ** 2, axis=1)))


def min_distance(points, x, y):
    """min over the points of hypot(pₓ − x, p_y − y)."""
    p = np.asarray(points, np.float64)
    return float(np.min(np.hypot(p[:, 0] - x, p[:, 1] - y)))


def placed_cost(a, ang_a, b, ang_b, pose, max_dist, angle_gate, period, cov_along, cov_across):
    """Eq. 6.5 cost and match count of ``b`` placed at ``pose`` on ``a`` (numpy)."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = np.cos(th), np.sin(th)
    b = np.asarray(b, np.float64)
    tb = np.column_stack([x + c * b[:, 0] - s * b[:, 1], y + s * b[:, 0] + c * b[:, 1]])
    pairs = match_pairs(a, ang_a, tb, np.asarray(ang_b) + th, max_dist, angle_gate, period)
    return gicp_cost(a, ang_a, b, ang_b, np.asarray(pose, np.float64), pairs, cov_along, cov_across), len(pairs)


def overlap_metrics(a, ang_a, b, ang_b, pose, max_dist, angle_gate, period, contig_gate, cov_along, cov_across):
    """(n_matches, overlap_sum, ang_sum, cost, contig_frac) of ``b`` placed at ``pose`` on ``a``
    (numpy; the definitions are in :func:`mhmap.mapping.kernels.overlap_metrics`)."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(th), math.sin(th)
    b = np.asarray(b, np.float64)
    tb = np.empty_like(b)
    tb[:, 0] = x + c * b[:, 0] - s * b[:, 1]
    tb[:, 1] = y + s * b[:, 0] + c * b[:, 1]
    tang = np.asarray(ang_b) + th
    pairs = match_pairs(a, ang_a, tb, tang, max_dist, angle_gate, period)

    def arc(p):
        return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))

    if arc(tb) <= arc(a):
        sh, ang_s, o, ang_o = tb, tang, a, ang_a
    else:
        sh, ang_s, o, ang_o = a, ang_a, tb, tang
    idx, dist = closest_within(sh, o, contig_gate)
    dang = np.abs(wrap_period(ang_s - ang_o[np.maximum(idx, 0)], period))
    ok = np.concatenate(([False], (dist <= contig_gate) & (dang <= angle_gate), [False])).astype(np.int8)
    edges = np.diff(ok)
    runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    contig = int(runs.max(initial=0)) / len(sh)
    if len(pairs) == 0:
        return 0, 0.0, 0.0, 0.0, contig
    d = np.hypot(*(a[pairs[:, 0]] - tb[pairs[:, 1]]).T)
    da = np.abs(wrap_period(ang_a[pairs[:, 0]] - tang[pairs[:, 1]], period))
    cost = gicp_cost(a, ang_a, b, ang_b, np.asarray(pose, np.float64), pairs, cov_along, cov_across)
    return len(pairs), float(d.sum()), float(da.sum()), float(cost), contig


def branch_scores(host, ang_host, child, placements, max_dist, angle_gate, period):
    """The 8.15 score of each placement (x, y, cos θ, sin θ) of ``child`` on ``host`` (numpy;
    the definitions are in :func:`mhmap.mapping.kernels.branch_scores`)."""
    out = np.zeros(len(placements))
    for u, (x, y, c, s) in enumerate(np.asarray(placements, np.float64)):
        pts = np.column_stack([x + c * child[:, 0] - s * child[:, 1], y + s * child[:, 0] + c * child[:, 1]])
        g = np.gradient(pts, axis=0)
        tang = np.arctan2(g[:, 1], g[:, 0])
        lo, hi = pts.min(axis=0) - 1.01 * max_dist, pts.max(axis=0) + 1.01 * max_dist
        keep = np.all((host >= lo) & (host <= hi), axis=1)
        if not keep.any():
            continue
        a, ang_a = (host, ang_host) if keep.sum() < 2 else (host[keep], ang_host[keep])
        pairs = match_pairs(a, ang_a, pts, tang, max_dist, angle_gate, period)
        if len(pairs):
            mean = float(np.hypot(*(a[pairs[:, 0]] - pts[pairs[:, 1]]).T).sum()) / len(pairs)
            out[u] = len(pairs) * max(0.0, 1.0 - mean / max_dist)
    return out


def divergence_code(h, ang_h, c0, ang_c0, pose, div_dist, div_ang, period, ext_tol):
    """0 contained, 1 extending, 2 diverging: the kind of the 7.1 test of ``c0`` placed at
    ``pose`` on host ``h`` (numpy; the definitions are in :mod:`mhmap.mapping.divergence`)."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    co, sn = math.cos(th), math.sin(th)
    c0 = np.asarray(c0, np.float64)
    tips = c0[[0, -1]]
    tips = np.column_stack([x + co * tips[:, 0] - sn * tips[:, 1], y + sn * tips[:, 0] + co * tips[:, 1]])
    ang = np.asarray(ang_c0)[[0, -1]] + th
    h = np.asarray(h, np.float64)
    nh = len(h)
    if ext_tol < 0:
        ext_tol = 0.5 * float(np.cumsum(np.hypot(*np.diff(h, axis=0).T))[-1]) / (nh - 1)
    idx, dist = closest_indices(tips, h)
    extending = False
    for t in range(2):
        j = int(idx[t])
        dang = abs(float(wrap_period(ang[t] - ang_h[j], period)))
        beyond = 0.0
        if j in (0, nh - 1):
            out = h[0] - h[1] if j == 0 else h[-1] - h[-2]
            nrm = math.hypot(out[0], out[1])
            if nrm != 0.0:
                beyond = float((tips[t, 0] - h[j, 0]) * (out[0] / nrm) + (tips[t, 1] - h[j, 1]) * (out[1] / nrm))
        if j in (0, nh - 1) and beyond > ext_tol:
            extending = True
        elif dist[t] > div_dist and dang > div_ang:
            return 2
    return 1 if extending else 0


# ---------------------------------------------------------------- the skeleton's pixel tree
# (mhmap.mapping.kernels.skeleton_tree): networkx, as mhmap.mapping.skeleton used it

def tree_graph(adj, adjw, deg, alive):
    """The networkx tree of arrays ``adj``/``adjw``/``deg``/``alive`` with the same node order
    (index order) and adjacency order: its edges are added in an order that puts every node's
    neighbours in their listed order (an edge goes in when it heads both ends' remaining lists)."""
    import networkx as nx
    n = len(deg)
    g = nx.Graph()
    g.add_nodes_from(i for i in range(n) if alive[i])
    head = np.zeros(n, np.int64)

    def ready(i):
        if head[i] < deg[i]:
            j = int(adj[i, head[i]])
            if head[j] < deg[j] and int(adj[j, head[j]]) == i:
                return j
        return None

    todo = [i for i in range(n) if alive[i]][::-1]
    while todo:
        i = todo.pop()
        j = ready(i)
        if j is None:
            continue
        g.add_edge(i, j, weight=float(adjw[i, head[i]]))
        head[i] += 1
        head[j] += 1
        todo += [j, i]
    if not np.array_equal(head, np.asarray(deg)):
        raise ValueError("no edge order gives these adjacency orders")
    return g


def _tree_arrays(t, n, width):
    """``adj``, ``adjw``, ``deg``, ``alive`` of a networkx tree on nodes 0..n−1."""
    adj = np.full((n, width), -1, np.int64)
    adjw = np.zeros((n, width))
    deg = np.zeros(n, np.int64)
    alive = np.zeros(n, bool)
    for i in t.nodes:
        alive[i] = True
        for s, (j, d) in enumerate(t.adj[i].items()):
            adj[i, s], adjw[i, s] = j, d["weight"]
        deg[i] = len(t.adj[i])
    return adj, adjw, deg, alive


def mst_edges(nb):
    """``nx.minimum_spanning_edges`` (Kruskal) of the pixel graph ``nb`` (E, S, SE, SW
    neighbours, edges added pixel by pixel in that order), in the order accepted."""
    import networkx as nx
    nb = np.asarray(nb, np.int64)
    g = nx.Graph()
    g.add_nodes_from(range(len(nb)))
    w = [1.0, 1.0, math.sqrt(2.0), math.sqrt(2.0)]
    ks, ds = np.nonzero(nb >= 0)
    g.add_edges_from((int(k), int(nb[k, d]), {"weight": w[d], "step": int(d)})
                     for k, d in zip(ks.tolist(), ds.tolist()))
    acc = list(nx.minimum_spanning_edges(g, algorithm="kruskal", data=True))
    edges = np.array([(u, v) for u, v, _ in acc], np.int64).reshape(-1, 2)
    return edges, np.array([d["step"] for _, _, d in acc], np.int64)


def tree_adjacency(n, edges, weights, width):
    """The networkx tree of ``edges`` added in order, as arrays."""
    import networkx as nx
    g = nx.Graph()
    g.add_nodes_from(range(n))
    g.add_edges_from((int(u), int(v), {"weight": float(w)}) for (u, v), w in zip(edges, weights))
    adj, adjw, deg, _ = _tree_arrays(g, n, width)
    return adj, adjw, deg


def prune_spurs(adj, adjw, deg, alive, min_branch):
    """:func:`mhmap.mapping.skeleton.prune_spurs` (networkx) of the tree, as arrays."""
    from .skeleton_nx import prune_spurs as prune_nx
    t = prune_nx(tree_graph(adj, adjw, deg, alive), min_branch)
    return _tree_arrays(t, len(deg), adj.shape[1])


def tree_chains(adj, deg, alive):
    """The key nodes and chains of :func:`mhmap.mapping.skeleton_nx.skeleton_from_tree`
    (networkx), flattened as :func:`mhmap.mapping.kernels.tree_chains` gives them."""
    from .skeleton_nx import _key_chains
    key, paths = _key_chains(tree_graph(adj, np.ones(adj.shape), deg, alive))
    flat = [n for p in paths for n in p]
    off = np.concatenate([[0], np.cumsum([len(p) for p in paths])]).astype(np.int64)
    return np.array(key, np.int64), np.array(flat, np.int64), off


# ---------------------------------------------------------------- polyline smoothing
# (mhmap.mapping.kernels.polyline): numpy and scipy, as mhmap.mapping.skeleton used them

def resample_polyline(pts, n):
    """:func:`mhmap.geometry.curves.resample_polyline`, (0, 2) where it raises."""
    from ..geometry.curves import CurveError, resample_polyline as resample
    try:
        return resample(pts, n)
    except CurveError:
        return np.zeros((0, 2))


def smooth_polyline(pts, spacing, weights, keep_ends):
    """The skeleton's smoothing with scipy's ``correlate1d`` of ``weights`` (mode nearest; what
    ``gaussian_filter1d`` runs) — (points, ok) as the kernel returns them."""
    from scipy.ndimage import correlate1d
    from ..geometry.curves import CurveError, resample_polyline as resample
    pts = np.asarray(pts, float)
    L = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0
    if L < 1e-9:
        return pts[:1].copy(), True
    n = max(2, int(round(L / spacing)) + 1)
    try:
        r = resample(pts, n)
    except CurveError:
        return np.zeros((0, 2)), False
    if len(weights) > 0 and n > 4:
        s = np.column_stack([correlate1d(r[:, 0], weights, mode="nearest"),
                             correlate1d(r[:, 1], weights, mode="nearest")])
        if keep_ends:
            s[0], s[-1] = r[0], r[-1]
        r = s
    return r, True


def tip_tangent(tip_line, tip_trim, tip_window):
    """The trimming and tip tangent of ``skeleton_nx._extrapolate_numpy``, as the kernel returns
    them: (m points kept, trimmed, v_x, v_y)."""
    tip_line = np.asarray(tip_line, float)
    dd = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(tip_line, axis=0).T))])
    trimmed = bool(dd[-1] > tip_trim + tip_window)
    if trimmed:
        tip_line = tip_line[dd <= dd[-1] - tip_trim]
    back = tip_line[::-1]
    d = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(back, axis=0).T))])
    k = int(np.searchsorted(d, tip_window))
    k = min(max(k, 1), len(back) - 1)
    v = tip_line[-1] - back[k]
    return len(tip_line), trimmed, float(v[0]), float(v[1])


def extend_tip(tip_line, end, n):
    """The extension of ``skeleton_nx._extrapolate_numpy`` from the line's tip to ``end``."""
    tip = tip_line[-1]
    return np.vstack([tip_line, tip + np.outer(np.linspace(0, 1, n)[1:], end - tip)])

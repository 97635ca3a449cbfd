"""Gauss-Newton / Levenberg-Marquardt kernels of the ICP minimization of eq. 6.5, with the 8.6
motion prior as a MAP term (the conventions are in :mod:`mhmap.mapping.kernels`)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .matching import wrap_period, match_pairs_on_grid, host_grid, host_trig, _pair_info, _pair_terms, gicp_cost, gicp_cost_trig

# ---------------------------------------------------------------- Gauss-Newton / LM minimization of eq. 6.5
#
# With the matches of one ICP iteration held fixed, eq. 6.5 is minimized by Levenberg–Marquardt
# steps on the residuals dᵢ = a_i − T(b_j) weighted by Wᵢ = (C_aᵢ + R C_bᵢ Rᵀ)⁻¹; as in
# generalized ICP the weights are evaluated once per iteration (at the pose the iteration starts
# from) and held fixed while stepping. Parameters p are either the full pose (x, y, θ) (mode 0)
# or (u, θ) along a host curve (mode 1, section 6.2.1); the pose Jacobian ∂(x, y, θ)/∂p of the
# (u, θ) form goes through the host frame at arc u (:func:`host_pose_jac`).

@njit(cache=True)
def gicp_weights(ang_a, ang_b, th, pairs, cov_along, cov_across):
    """Per pair (w11, w12, w22) of Wᵢ = (C_aᵢ + R(θ) C_bᵢ R(θ)ᵀ)⁻¹ (eq. 6.4 covariances), shape (m, 3)."""
    m = pairs.shape[0]
    out = np.empty((m, 3), np.float64)
    for k in range(m):
        i = pairs[k, 0]
        j = pairs[k, 1]
        m11, m12, m22, det = _pair_info(ang_a[i], ang_b[j], th, cov_along, cov_across)
        out[k, 0] = m22 / det
        out[k, 1] = -m12 / det
        out[k, 2] = m11 / det
    return out


@njit(cache=True)
def gicp_weights_trig(trig_a, ang_b, th, pairs, cov_along, cov_across):
    """:func:`gicp_weights` with the host tangents' cos and sin read from ``trig_a`` (:func:`host_trig`)."""
    m = pairs.shape[0]
    out = np.empty((m, 3), np.float64)
    for k in range(m):
        m11, m12, m22, det = _pair_terms(trig_a[pairs[k, 0], 0], trig_a[pairs[k, 0], 1], ang_b[pairs[k, 1]] + th,
                                         cov_along, cov_across)
        out[k, 0] = m22 / det
        out[k, 1] = -m12 / det
        out[k, 2] = m11 / det
    return out


@njit(cache=True)
def weighted_cost(a, b, pose, pairs, w):
    """Σ dᵢᵀ Wᵢ dᵢ with fixed weights ``w`` (rows (w11, w12, w22)), dᵢ = a_i − T(pose) b_j."""
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    total = 0.0
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        dx = a[i, 0] - (pose[0] + c * b[j, 0] - s * b[j, 1])
        dy = a[i, 1] - (pose[1] + s * b[j, 0] + c * b[j, 1])
        total += w[k, 0] * dx * dx + 2.0 * w[k, 1] * dx * dy + w[k, 2] * dy * dy
    return total


@njit(cache=True)
def host_frame_rate(host_pts, host_dist, host_ang, u):
    """Host frame (x, y, heading) at arc ``u`` and its rate d/du, as
    :func:`mhmap.mapping.icp.host_frame`: linear interpolation of the samples (``host_ang`` =
    unwrapped tangents), straight past the ends. Returns (hx, hy, h, dhx, dhy, dh)."""
    n = host_pts.shape[0]
    L = host_dist[n - 1]
    if u < 0.0:
        h = host_ang[0]
        hx = host_pts[0, 0] + u * math.cos(h)
        hy = host_pts[0, 1] + u * math.sin(h)
        dhx = math.cos(h)
        dhy = math.sin(h)
        dh = 0.0
    elif u > L:
        h = host_ang[n - 1]
        e = u - L
        hx = host_pts[n - 1, 0] + e * math.cos(h)
        hy = host_pts[n - 1, 1] + e * math.sin(h)
        dhx = math.cos(h)
        dhy = math.sin(h)
        dh = 0.0
    else:
        i = np.searchsorted(host_dist, u)        # first index with dist >= u
        if i < 1:
            i = 1
        if i > n - 1:
            i = n - 1
        span = host_dist[i] - host_dist[i - 1]
        if span > 0.0:
            t = (u - host_dist[i - 1]) / span
            inv = 1.0 / span
        else:
            t = 0.0
            inv = 0.0
        hx = host_pts[i - 1, 0] + t * (host_pts[i, 0] - host_pts[i - 1, 0])
        hy = host_pts[i - 1, 1] + t * (host_pts[i, 1] - host_pts[i - 1, 1])
        h = host_ang[i - 1] + t * (host_ang[i] - host_ang[i - 1])
        dhx = (host_pts[i, 0] - host_pts[i - 1, 0]) * inv
        dhy = (host_pts[i, 1] - host_pts[i - 1, 1]) * inv
        dh = (host_ang[i] - host_ang[i - 1]) * inv
    return hx, hy, h, dhx, dhy, dh


@njit(cache=True)
def host_pose_jac(host_pts, host_dist, host_ang, inv_ref, params):
    """Pose (x, y, θ) of the source frame for (u, θ) = ``params`` on the host and its Jacobian
    ∂pose/∂(u, θ) (3, 2), the host frame from :func:`host_frame_rate`. ``inv_ref`` = inverse of
    the source's reference point (x, y, tangent) in the source frame."""
    hx, hy, h, dhx, dhy, dh = host_frame_rate(host_pts, host_dist, host_ang, params[0])
    phi = h + params[1]
    c = math.cos(phi)
    s = math.sin(phi)
    qx = inv_ref[0]
    qy = inv_ref[1]
    pose = np.empty(3, np.float64)
    pose[0] = hx + c * qx - s * qy
    pose[1] = hy + s * qx + c * qy
    pose[2] = wrap_period(phi + inv_ref[2], 2.0 * math.pi)
    rx = -s * qx - c * qy                        # ∂/∂φ of R(φ) q
    ry = c * qx - s * qy
    jac = np.empty((3, 2), np.float64)
    jac[0, 0] = dhx + rx * dh
    jac[1, 0] = dhy + ry * dh
    jac[2, 0] = dh
    jac[0, 1] = rx
    jac[1, 1] = ry
    jac[2, 1] = 1.0
    return pose, jac


@njit(cache=True)
def params_pose_jac(mode, params, host_pts, host_dist, host_ang, inv_ref):
    """Pose and ∂pose/∂params: identity for mode 0 (full), :func:`host_pose_jac` for mode 1."""
    if mode == 0:
        pose = params.copy()
        return pose, np.eye(3)
    return host_pose_jac(host_pts, host_dist, host_ang, inv_ref, params)


@njit(cache=True)
def gn_normal(a, b, pose, dpose, pairs, w):
    """Gauss-Newton normal equations of the fixed-weight cost at ``pose``: H = Σ Jᵢᵀ Wᵢ Jᵢ,
    g = Σ Jᵢᵀ Wᵢ dᵢ with Jᵢ = ∂dᵢ/∂pose · ``dpose`` (analytic: ∂dᵢ/∂(x, y) = −I,
    ∂dᵢ/∂θ = −R′(θ) b_j), and the cost Σ dᵢᵀ Wᵢ dᵢ. Shapes (k, k), (k,), k = dpose.shape[1]."""
    kdim = dpose.shape[1]
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    H = np.zeros((kdim, kdim), np.float64)
    g = np.zeros(kdim, np.float64)
    jx = np.empty(kdim, np.float64)
    jy = np.empty(kdim, np.float64)
    cost = 0.0
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        bx = b[j, 0]
        by = b[j, 1]
        dx = a[i, 0] - (pose[0] + c * bx - s * by)
        dy = a[i, 1] - (pose[1] + s * bx + c * by)
        tx = s * bx + c * by                     # ∂dx/∂θ
        ty = -c * bx + s * by                    # ∂dy/∂θ
        for q in range(kdim):
            jx[q] = -dpose[0, q] + tx * dpose[2, q]
            jy[q] = -dpose[1, q] + ty * dpose[2, q]
        w11 = w[k, 0]
        w12 = w[k, 1]
        w22 = w[k, 2]
        wdx = w11 * dx + w12 * dy
        wdy = w12 * dx + w22 * dy
        cost += dx * wdx + dy * wdy
        for q in range(kdim):
            wjx = w11 * jx[q] + w12 * jy[q]
            wjy = w12 * jx[q] + w22 * jy[q]
            g[q] += wjx * dx + wjy * dy
            for r in range(kdim):
                H[q, r] += wjx * jx[r] + wjy * jy[r]
    return H, g, cost


@njit(cache=True)
def prior_delta(p, prior0, q):
    """p_q − p0_q, wrapped to [−π, π) for the last parameter (the heading)."""
    d = p[q] - prior0[q]
    if q == p.shape[0] - 1:
        d = wrap_period(d, 2.0 * math.pi)
    return d


@njit(cache=True)
def prior_cost(p, prior0, prior_w):
    """Gaussian motion prior of section 8.6 as a MAP term: Σ_q w_q (p_q − p0_q)², w_q = 1/σ_q²
    (0 = no prior on that parameter); the heading difference wrapped (:func:`prior_delta`)."""
    cost = 0.0
    for q in range(p.shape[0]):
        if prior_w[q] > 0.0:
            cost += prior_w[q] * prior_delta(p, prior0, q) ** 2
    return cost


@njit(cache=True)
def add_prior(p, prior0, prior_w, H, g):
    """Adds the prior of :func:`prior_cost` to normal equations in place (H += diag w,
    g += w (p − p0), the same half-gradient convention as :func:`gn_normal`) and returns its cost."""
    for q in range(p.shape[0]):
        if prior_w[q] > 0.0:
            g[q] += prior_w[q] * prior_delta(p, prior0, q)
            H[q, q] += prior_w[q]
    return prior_cost(p, prior0, prior_w)


@njit(cache=True)
def solve_small(A, rhs):
    """x with A x = rhs for a small dense system (Gaussian elimination, partial pivoting);
    NaNs when A is singular."""
    n = rhs.shape[0]
    M = A.copy()
    x = rhs.copy()
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(M[r, col]) > abs(M[piv, col]):
                piv = r
        if M[piv, col] == 0.0:
            x[:] = np.nan
            return x
        if piv != col:
            for q in range(n):
                tmp = M[col, q]
                M[col, q] = M[piv, q]
                M[piv, q] = tmp
            tmp = x[col]
            x[col] = x[piv]
            x[piv] = tmp
        for r in range(col + 1, n):
            f = M[r, col] / M[col, col]
            for q in range(col, n):
                M[r, q] -= f * M[col, q]
            x[r] -= f * x[col]
    for col in range(n - 1, -1, -1):
        acc = x[col]
        for q in range(col + 1, n):
            acc -= M[col, q] * x[q]
        x[col] = acc / M[col, col]
    return x


LM_LAMBDA0 = 1e-6         # initial Marquardt damping (relative to diag H)
LM_MAX_INNER = 8          # LM steps per ICP iteration (matches and weights fixed)
LM_MAX_TRIES = 8          # damping increases before a step is given up
LM_STEP_TOL = 1e-9        # parameter step below which the inner loop stops


@njit(cache=True)
def gn_minimize_prior(a, b, params, mode, host_pts, host_dist, host_ang, inv_ref, pairs, w, cost_tol, prior0,
                      prior_w):
    """Levenberg–Marquardt on the fixed-weight eq. 6.5 cost over ``params`` (matches ``pairs``
    and weights ``w`` held fixed): solve (H + λ diag H) δ = −g, accept δ when the cost drops
    (λ ÷ 10) else λ × 10; stop on a cost drop below ``0.1·cost_tol``, a tiny step, or
    ``LM_MAX_INNER`` steps. With ``prior_w`` > 0 the cost includes the Gaussian prior of
    :func:`prior_cost` about ``prior0`` (MAP). Returns (params, fixed-weight cost incl. prior)."""
    p = params.copy()
    pose, dp = params_pose_jac(mode, p, host_pts, host_dist, host_ang, inv_ref)
    H, g, cost = gn_normal(a, b, pose, dp, pairs, w)
    cost += add_prior(p, prior0, prior_w, H, g)
    lam = LM_LAMBDA0
    kdim = p.shape[0]
    for _ in range(LM_MAX_INNER):
        accepted = False
        step_norm = 0.0
        new_cost = cost
        for _t in range(LM_MAX_TRIES):
            A = H.copy()
            for q in range(kdim):
                A[q, q] += lam * H[q, q] + 1e-12
            delta = solve_small(A, -g)
            if not np.all(np.isfinite(delta)):
                lam *= 10.0
                continue
            trial = p + delta
            tpose, tdp = params_pose_jac(mode, trial, host_pts, host_dist, host_ang, inv_ref)
            tc = weighted_cost(a, b, tpose, pairs, w) + prior_cost(trial, prior0, prior_w)
            if tc <= cost:
                step_norm = 0.0
                for q in range(kdim):
                    step_norm += delta[q] * delta[q]
                step_norm = math.sqrt(step_norm)
                p = trial
                new_cost = tc
                lam = max(lam * 0.1, 1e-12)
                accepted = True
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


@njit(cache=True)
def gn_minimize(a, b, params, mode, host_pts, host_dist, host_ang, inv_ref, pairs, w, cost_tol):
    """:func:`gn_minimize_prior` without a prior (the plain eq. 6.5 cost)."""
    z = np.zeros(params.shape[0], np.float64)
    return gn_minimize_prior(a, b, params, mode, host_pts, host_dist, host_ang, inv_ref, pairs, w, cost_tol, z, z)


@njit(cache=True)
def interior_pairs(pairs, na, nb):
    """Pairs whose points are not an end point of either curve (see mapping/icp.py)."""
    keep = np.empty(pairs.shape[0], np.bool_)
    k = 0
    for r in range(pairs.shape[0]):
        ia = pairs[r, 0]
        ib = pairs[r, 1]
        ok = ia > 0 and ia < na - 1 and ib > 0 and ib < nb - 1
        keep[r] = ok
        if ok:
            k += 1
    out = np.empty((k, 2), np.int64)
    k = 0
    for r in range(pairs.shape[0]):
        if keep[r]:
            out[k, 0] = pairs[r, 0]
            out[k, 1] = pairs[r, 1]
            k += 1
    return out


@njit(cache=True)
def _placed(pose, b, ang_b):
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    tb = np.empty_like(b)
    for j in range(b.shape[0]):
        tb[j, 0] = pose[0] + c * b[j, 0] - s * b[j, 1]
        tb[j, 1] = pose[1] + s * b[j, 0] + c * b[j, 1]
    return tb, ang_b + pose[2]


CYCLE_TOL = 1e-10         # parameters this close to those of two iterations before = a 2-cycle


@njit(cache=True)
def icp_gn_prior(a, ang_a, b, ang_b, params0, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                 cov_along, cov_across, max_iter, cost_tol, prior0, prior_w):
    """The ICP loop of section 6.2.2 with :func:`gn_minimize` as the inner minimization: per
    iteration re-match (gated, both ways, end-point pairs dropped), weights at the current
    pose, LM with both fixed, then the eq. 6.5 cost of those pairs at the new pose; stop when it
    changes by less than ``cost_tol`` (converged) or after ``max_iter``. For mode 1 the host is
    ``a`` itself with sample arc lengths ``host_dist`` and unwrapped tangents ``host_ang``
    (unused in mode 0). Returns (params, iterations, converged).

    Match cycles: on noisy curves the match set can toggle between two sets whose optima differ
    by micrometres, and the cost then alternates by more than ``cost_tol`` for ever. The step is
    deterministic, so when the parameters come back to those of two iterations before (within
    ``CYCLE_TOL``) the rest of the run would only repeat the pair: the loop stops there (not
    converged) and returns the lower-cost member of the pair."""
    return _icp_on_grid(host_grid(a, max_dist), a, ang_a, b, ang_b, params0, mode, host_dist, host_ang, inv_ref,
                        max_dist, angle_gate, period, cov_along, cov_across, max_iter, cost_tol, prior0, prior_w)


@njit(cache=True)
def _icp_on_grid(grid, a, ang_a, b, ang_b, params0, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                 cov_along, cov_across, max_iter, cost_tol, prior0, prior_w):
    """:func:`icp_gn_prior` with the host already bucketed (``grid`` = :func:`host_grid` of ``a``)."""
    na = a.shape[0]
    trig = host_trig(ang_a)
    p = params0.copy()
    prev = np.inf
    p_prev = p.copy()          # params after the previous iteration
    p_prev2 = p.copy()         # and the one before
    converged = False
    it = 0
    for it in range(1, max_iter + 1):
        pose, _ = params_pose_jac(mode, p, a, host_dist, host_ang, inv_ref)
        tb, tang = _placed(pose, b, ang_b)
        pairs = interior_pairs(match_pairs_on_grid(a, ang_a, grid, tb, tang, max_dist, angle_gate, period), na,
                               b.shape[0])
        if pairs.shape[0] == 0:
            break
        w = gicp_weights_trig(trig, ang_b, pose[2], pairs, cov_along, cov_across)
        p, _ = gn_minimize_prior(a, b, p, mode, a, host_dist, host_ang, inv_ref, pairs, w, cost_tol, prior0, prior_w)
        pose, _ = params_pose_jac(mode, p, a, host_dist, host_ang, inv_ref)
        cost = gicp_cost_trig(a, trig, b, ang_b, pose, pairs, cov_along, cov_across) + prior_cost(p, prior0, prior_w)
        if it > 1 and abs(prev - cost) < cost_tol:
            converged = True
            break
        if it > 2 and np.max(np.abs(p - p_prev2)) < CYCLE_TOL:
            if prev < cost:
                p = p_prev
            break
        p_prev2 = p_prev
        p_prev = p.copy()
        prev = cost
    return p, it, converged


@njit(cache=True)
def icp_full_prior(a, ang_a, b, ang_b, init, max_dist, angle_gate, period, cov_along, cov_across, max_iter, cost_tol,
                   prior0, prior_w):
    """One full-pose (x, y, θ) ICP (:func:`icp_gn_prior`, mode 0) and the eq. 6.5 cost of the
    source placed at its result, in one call on one bucketing of the host: (pose with θ wrapped to
    (−π, π], iterations, converged, cost, matches) — what :func:`mhmap.mapping.icp.icp_full`
    returned from the loop followed by :func:`placed_cost` (the same pairs: match_pairs_on_grid)."""
    grid = host_grid(a, max_dist)
    empty = np.empty(0, np.float64)
    p, it, conv = _icp_on_grid(grid, a, ang_a, b, ang_b, init.copy(), 0, empty, empty, np.zeros(3), max_dist,
                               angle_gate, period, cov_along, cov_across, max_iter, cost_tol, prior0, prior_w)
    pose = p.copy()
    pose[2] = math.atan2(math.sin(p[2]), math.cos(p[2]))
    cost, n = _placed_cost_on_grid(a, ang_a, grid, b, ang_b, pose, max_dist, angle_gate, period, cov_along, cov_across)
    return pose, it, conv, cost, n


@njit(cache=True)
def icp_gn_many_prior(a, ang_a, b, ang_b, starts, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                      cov_along, cov_across, max_iter, cost_tol, prior0, prior_w):
    """:func:`icp_gn_prior` from each row of ``starts`` (k, n_params) in one call, all with the
    same prior: (params (k, n_params), iterations (k,), converged (k,))."""
    k = starts.shape[0]
    out = np.empty_like(starts)
    its = np.empty(k, np.int64)
    conv = np.empty(k, np.bool_)
    for r in range(k):
        p, i, c = icp_gn_prior(a, ang_a, b, ang_b, starts[r].copy(), mode, host_dist, host_ang, inv_ref, max_dist,
                               angle_gate, period, cov_along, cov_across, max_iter, cost_tol, prior0, prior_w)
        out[r] = p
        its[r] = i
        conv[r] = c
    return out, its, conv


@njit(cache=True)
def icp_gn(a, ang_a, b, ang_b, params0, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
           cov_along, cov_across, max_iter, cost_tol):
    """:func:`icp_gn_prior` without a prior."""
    z = np.zeros(params0.shape[0], np.float64)
    return icp_gn_prior(a, ang_a, b, ang_b, params0, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                        cov_along, cov_across, max_iter, cost_tol, z, z)


@njit(cache=True)
def icp_gn_many(a, ang_a, b, ang_b, starts, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate, period,
                cov_along, cov_across, max_iter, cost_tol):
    """:func:`icp_gn_many_prior` without a prior."""
    z = np.zeros(starts.shape[1], np.float64)
    return icp_gn_many_prior(a, ang_a, b, ang_b, starts, mode, host_dist, host_ang, inv_ref, max_dist, angle_gate,
                             period, cov_along, cov_across, max_iter, cost_tol, z, z)


@njit(cache=True)
def placed_cost(a, ang_a, b, ang_b, pose, max_dist, angle_gate, period, cov_along, cov_across):
    """Eq. 6.5 cost and match count of source ``b`` (own frame) placed at ``pose`` on ``a``:
    the pairs of the placed source (:func:`match_pairs_on_grid`, the pairs of :func:`match_pairs`),
    then :func:`gicp_cost` (what :func:`mhmap.mapping.icp.cost_at` computes, in one call)."""
    return _placed_cost_on_grid(a, ang_a, host_grid(a, max_dist), b, ang_b, pose, max_dist, angle_gate, period,
                                cov_along, cov_across)


@njit(cache=True)
def _placed_cost_on_grid(a, ang_a, grid, b, ang_b, pose, max_dist, angle_gate, period, cov_along, cov_across):
    """:func:`placed_cost` with the host already bucketed (``grid`` = :func:`host_grid` of ``a``)."""
    tb, tang = _placed(pose, b, ang_b)
    pairs = match_pairs_on_grid(a, ang_a, grid, tb, tang, max_dist, angle_gate, period)
    return gicp_cost(a, ang_a, b, ang_b, pose, pairs, cov_along, cov_across), pairs.shape[0]

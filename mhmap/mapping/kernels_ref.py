"""Plain-numpy references of the curve-registration kernels in :mod:`mhmap.mapping.kernels`.

Each function here computes exactly what its numba twin computes (same gates, same tie rule:
the first of equally close points wins, same output order), written with whole-array numpy
operations. Tests check the two agree on seeded random curves; ``mhmap bench kernels`` prints
the speed ratio. See the kernel module for the definitions (section 6.2.2, eqs. 6.4–6.5).
"""
from __future__ import annotations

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

"""2-D poses (x, y, θ) and frame changes (section 4.3.1, eqs. 4.6–4.11).

The dissertation's rotation sequence of eqs. 4.6/4.7 is the ordinary rigid transform; it
is written here in matrix form. A pose P_b^a is pose b expressed in frame a.
"""
from __future__ import annotations

import math

import numpy as np


def wrap_angle(a):
    """Wrap angle(s) to (−π, π]: ``arctan2(sin a, cos a)``; a single float through ``math``
    (the same libm values as numpy's, a sixth of the call cost; a float is returned)."""
    if isinstance(a, float) and math.isfinite(a):       # (math.sin refuses ±inf)
        return math.atan2(math.sin(a), math.cos(a))
    return np.arctan2(np.sin(a), np.cos(a))


def compose(a, b) -> np.ndarray:
    """P_b^g from P_a^g and P_b^a (eqs. 4.7, 4.9)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    c, s = np.cos(a[2]), np.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap_angle(a[2] + b[2])])


def inverse(a) -> np.ndarray:
    """The pose of the global origin in frame a."""
    a = np.asarray(a, float)
    c, s = np.cos(a[2]), np.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], wrap_angle(-a[2])])


def relative(a, b) -> np.ndarray:
    """P_b^a from P_a^g and P_b^g (eqs. 4.6, 4.8)."""
    return compose(inverse(a), b)


def transform_points(pose, pts) -> np.ndarray:
    """Points (n, 2) given in frame ``pose`` expressed in the parent frame."""
    pose = np.asarray(pose, float)
    pts = np.asarray(pts, float).reshape(-1, 2)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.column_stack([pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]])


def rigid_fit(src, dst) -> np.ndarray:
    """The pose f = (dx, dy, dθ) for which ``transform_points(f, src)`` best matches the points
    ``dst`` in least squares (Kabsch in 2-D: a proper rotation, no reflection); the identity for
    fewer than 2 points."""
    src, dst = np.asarray(src, float).reshape(-1, 2), np.asarray(dst, float).reshape(-1, 2)
    if len(src) < 2:
        return np.zeros(3)
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    h = (src - cs).T @ (dst - cd)
    ang = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(ang), math.sin(ang)
    t = cd - np.array([c * cs[0] - s * cs[1], s * cs[0] + c * cs[1]])
    return np.array([t[0], t[1], ang])

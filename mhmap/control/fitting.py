"""Backbone-curve fitting (section 5.3) onto anchor curves (section 5.4, eq. 5.5).

An *anchor curve* is a monotonic-in-x curve y = f(x) in the frame of its root joint: the origin
is the root joint, the x-axis continues the segment on the other side of the root (section 5.5,
"rooted in segment X"). Eq. 5.5 gives one amplitude per period:
    y = Σ_i U(x − iP) U((i+1)P − x) A_i sin(2πx/P)
so that periods join at y = 0 and each period's amplitude is set independently.

Fitting places joint after joint on the curve: for the joint at p_i, the next joint is the
crossing of the circle of radius l about p_i with the curve, with x_{i+1} > x_i and, of several
crossings, the smallest advance x_{i+1} − x_i (no shortcuts across the curve). The crossing is
found as the text describes: uniform samples on the forward half circle, a sign change of
q_y − f(q_x) between neighbours, then a finer (bisection) search between them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AnchorCurve:
    """Eq. 5.5 with per-period amplitudes; ``phase`` 0 gives sine periods, π/2 cosine ones.

    ``extent`` is the curve's length along x (default: all periods). ``sign`` flips the side
    on which the first lobe bulges."""
    amplitudes: tuple
    period: float
    extent: float | None = None
    phase: float = 0.0
    sign: float = 1.0

    def __post_init__(self):
        if self.period <= 0 or not math.isfinite(self.period):
            raise ValueError(f"AnchorCurve: period must be a positive number, got {self.period}")
        if len(self.amplitudes) == 0:
            raise ValueError("AnchorCurve: at least one amplitude is needed")

    @property
    def x_max(self) -> float:
        return float(self.extent) if self.extent is not None else self.period * len(self.amplitudes)

    def y(self, x):
        x = np.asarray(x, float)
        i = np.clip(np.floor(x / self.period).astype(int), 0, len(self.amplitudes) - 1)
        amp = np.asarray(self.amplitudes, float)[i]
        return self.sign * amp * np.sin(2.0 * np.pi * x / self.period + self.phase)


def _g(curve: AnchorCurve, px, py, l, beta):
    qx = px + l * np.cos(beta)
    qy = py + l * np.sin(beta)
    return qy - curve.y(qx)


def _g_scalar(curve: AnchorCurve, px: float, py: float, l: float, beta: float) -> float:
    """:func:`_g` at one angle in plain floats (the bisection's 30 steps per crossing): the
    same operations in the same order, so the same bits (libm's sin/cos, as numpy's here;
    test against :func:`_g`)."""
    qx = px + l * math.cos(beta)
    qy = py + l * math.sin(beta)
    amps = curve.amplitudes
    i = min(max(int(math.floor(qx / curve.period)), 0), len(amps) - 1)
    return qy - curve.sign * float(amps[i]) * math.sin(2.0 * math.pi * qx / curve.period + curve.phase)


def next_point(curve: AnchorCurve, p, l: float, samples: int = 48, refine: int = 30):
    """The next joint on ``curve`` from joint ``p`` = (x, y): circle–curve crossing search.

    Returns the point (x, y), or None when every crossing lies beyond the curve's end."""
    px, py = float(p[0]), float(p[1])
    beta = np.linspace(-np.pi / 2, np.pi / 2, samples)
    g = _g(curve, px, py, l, beta)
    cross = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) <= 0)[0]
    best = None
    for k in cross:
        lo, hi = float(beta[k]), float(beta[k + 1])
        glo = float(g[k])
        for _ in range(refine):
            mid = 0.5 * (lo + hi)
            gm = _g_scalar(curve, px, py, l, mid)
            if gm == gm and (gm > 0) - (gm < 0) == (glo > 0) - (glo < 0) and gm != 0:   # np.sign's test
                lo, glo = mid, gm
            else:
                hi = mid
        b = 0.5 * (lo + hi)
        q = (px + l * math.cos(b), py + l * math.sin(b))
        adv = q[0] - px
        if adv <= 1e-9 or q[0] > curve.x_max + 1e-9:
            continue
        if best is None or adv < best[0] - 1e-12:
            best = (adv, q)
    return None if best is None else np.array(best[1])


def fit_curve(curve: AnchorCurve, n_max: int, l: float) -> tuple[np.ndarray, bool]:
    """Fit up to ``n_max`` segments onto ``curve`` from its root (section 5.3).

    Returns (headings, complete): the heading of each fitted segment in the curve frame and
    whether the curve was used up (the remaining piece shorter than one segment) within
    ``n_max`` segments. Segments beyond the curve's end are not included."""
    p = np.zeros(2)
    heads = []
    complete = False
    for _ in range(n_max):
        q = next_point(curve, p, l)
        if q is None:
            complete = True
            break
        heads.append(math.atan2(q[1] - p[1], q[0] - p[0]))
        p = q
    else:
        complete = next_point(curve, p, l) is None
    return np.array(heads), complete


def chain_angles(headings, forward: bool) -> np.ndarray:
    """Joint angles of a fitted chain, root joint first.

    ``forward`` chains grow towards the head from root joint k: the segment behind the root has
    heading 0 in the curve frame and φ_k = 0 − h_0, φ_{k+m} = h_{m−1} − h_m (θ_{j+1} = θ_j − φ_j).
    Backward chains grow towards the tail from root joint k, with the curve's x-axis pointing
    backwards; the angles are the negated differences: φ_k = h_0, φ_{k−m} = h_m − h_{m−1}."""
    h = np.concatenate([[0.0], np.asarray(headings, float)])
    d = h[:-1] - h[1:]
    d = np.arctan2(np.sin(d), np.cos(d))
    return d if forward else -d


def chain_points(headings, l: float) -> np.ndarray:
    """Joint positions (root first) of a chain with the given segment headings."""
    h = np.asarray(headings, float)
    steps = l * np.column_stack([np.cos(h), np.sin(h)])
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])

"""Curve-overlap metrics of sections 6.2.1, 7.1, 8.10.5 and 8.11.

:func:`compare` places curve B (given in its own frame) at ``pose`` in curve A's frame and
returns every metric at once (:class:`Overlap`):

* ``n_matches`` — bidirectional gated closest-point pairs (D = 0.2, tangent gate π/4), the
  matches of section 6.2.2 (:func:`mhmap.mapping.icp.match`).
* ``overlap_sum`` — sum of the matched pairs' distances [m]; ``overlap_mean`` = that sum over
  the match count (the normalized overlap sum of 8.11); ``inf`` with no match.
* ``contig_frac`` — of the *shorter* curve (arc length), the longest run of consecutive points
  whose closest point on the other curve is within the contiguity gate (0.2) and passes the
  tangent gate, divided by its number of points (8.11, "getContiguity"); 0..1.
* ``ang_diff`` — mean absolute tangent difference over the matched pairs [rad] (8.10.5
  angDiff; tangents compared as ICPConfig.directed_tangents says); ``inf`` with no match.
* ``cost`` — the eq. 6.5 cost over those pairs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import DivergenceConfig, ICPConfig
from ..geometry.runs import longest_run
from . import kernels as K
from .icp import curve_arrays, match, tangent_period, transform


@dataclass(frozen=True)
class Overlap:
    n_matches: int
    overlap_sum: float
    overlap_mean: float
    contig_frac: float
    ang_diff: float
    cost: float

    @property
    def is_overlapped(self) -> bool:
        """8.11 IsOverlapped: some pair passes both gates."""
        return self.n_matches > 0


def _wrap(d, period):
    return d - period * np.floor(d / period + 0.5)


def _arc_length(p) -> float:
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def contiguity(a, ang_a, b, ang_b, icp: ICPConfig = ICPConfig(), div: DivergenceConfig = DivergenceConfig()) -> float:
    """Contiguity fraction of two curves in one frame (see module doc)."""
    if _arc_length(b) <= _arc_length(a):
        s, ang_s, o, ang_o = b, ang_b, a, ang_a
    else:
        s, ang_s, o, ang_o = a, ang_a, b, ang_b
    # only points within the gate can count: their closest points are those of closest_indices
    idx, dist = K.closest_within(s, o, div.contig_gate)
    dang = np.abs(_wrap(ang_s - ang_o[np.maximum(idx, 0)], tangent_period(icp)))
    ok = (dist <= div.contig_gate) & (dang <= icp.angle_gate)
    return longest_run(ok) / len(s)


def compare(curve_a, curve_b, pose=(0.0, 0.0, 0.0), icp: ICPConfig = ICPConfig(),
            div: DivergenceConfig = DivergenceConfig()) -> Overlap:
    """All overlap metrics of ``curve_b`` placed at ``pose`` (its frame in A's frame) on ``curve_a``."""
    a, ang_a = curve_arrays(curve_a, "curve_a")
    b, ang_b = curve_arrays(curve_b, "curve_b")
    p = np.asarray(pose, np.float64).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"compare: pose must be finite (x, y, θ), got {pose!r}")
    tb, tang = transform(p, b, ang_b)
    pairs = match(a, ang_a, tb, tang, icp)
    n = len(pairs)
    contig = contiguity(a, ang_a, tb, tang, icp, div)
    if n == 0:
        return Overlap(0, 0.0, math.inf, contig, math.inf, 0.0)
    d = np.hypot(*(a[pairs[:, 0]] - tb[pairs[:, 1]]).T)
    dang = np.abs(_wrap(ang_a[pairs[:, 0]] - tang[pairs[:, 1]], tangent_period(icp)))
    cost = K.gicp_cost(a, ang_a, b, ang_b, p, pairs, icp.cov_along, icp.cov_across)
    s = float(d.sum())
    return Overlap(n, s, s / n, contig, float(dang.mean()), float(cost))

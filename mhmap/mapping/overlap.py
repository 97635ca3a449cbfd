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
from . import kernels as K
from .icp import curve_arrays, tangent_period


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


def compare(curve_a, curve_b, pose=(0.0, 0.0, 0.0), icp: ICPConfig = ICPConfig(),
            div: DivergenceConfig = DivergenceConfig()) -> Overlap:
    """All overlap metrics of ``curve_b`` placed at ``pose`` (its frame in A's frame) on ``curve_a``
    (one numba call: :func:`mhmap.mapping.kernels.overlap_metrics`)."""
    a, ang_a = curve_arrays(curve_a, "curve_a")
    b, ang_b = curve_arrays(curve_b, "curve_b")
    p = np.asarray(pose, np.float64).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"compare: pose must be finite (x, y, θ), got {pose!r}")
    n, s, sa, cost, contig = K.overlap_metrics(a, ang_a, b, ang_b, np.ascontiguousarray(p), float(icp.match_dist),
                                               float(icp.angle_gate), float(tangent_period(icp)),
                                               float(div.contig_gate), float(icp.cov_along), float(icp.cov_across))
    if n == 0:
        return Overlap(0, 0.0, math.inf, float(contig), math.inf, 0.0)
    return Overlap(int(n), float(s), float(s) / n, float(contig), float(sa) / n, float(cost))

"""The axis mapping method (section 6.3, Algorithm 8; overlapAxis of 6.3.2), kept as a baseline.

Like the naive method (:mod:`mhmap.mapping.naive`), but a node after a step is first guessed by
the step constraint (eq. 6.8) and then fitted by ICP in (u, θ) onto the map axis C_g (eq. 6.9);
in-place nodes use the in-place constraint on the fitted node (eq. 6.10).

The axis is the caller's (6.3.1: the longest leaf-to-leaf path of the skeleton of the union of
the placed posture-image hulls, :class:`~mhmap.mapping.baselines.AxisMapper`); this module does
not build skeletons itself.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..config import ICPConfig
from .icp import ICPResult, as_curve, icp_utheta
from .naive import STEP_DISPLACEMENT, NodeCurve, naive_pose


def overlap_axis(x_guess, curve, axis, cfg: ICPConfig = ICPConfig()) -> tuple[np.ndarray, ICPResult]:
    """overlapAxis (6.3.2): the map-frame pose of a node fitted onto the map axis from a guess."""
    host = as_curve(axis, "axis")
    fit = icp_utheta(host, curve, init_pose=np.asarray(x_guess, float), cfg=cfg)
    return fit.pose, fit


def axis_pose(nodes: Sequence[NodeCurve], poses, k: int, axis, cfg: ICPConfig = ICPConfig(),
              step: float = STEP_DISPLACEMENT) -> tuple[np.ndarray, ICPResult, int]:
    """Algorithm 8, one node: the step-constraint guess of :func:`~mhmap.mapping.naive.naive_pose`
    refined on the map ``axis`` (map frame, (m, 2); eq. 6.9) after a step; in-place nodes keep the
    in-place constraint (eq. 6.10). ``axis`` None or shorter than 3 points keeps the guess."""
    x, fit, j = naive_pose(nodes, poses, k, cfg, step)
    if nodes[k].action != "0" and axis is not None and len(axis) >= 3:
        x, fit = overlap_axis(x, nodes[k].curve, axis, cfg)
    return x, fit, j

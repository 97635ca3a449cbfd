"""The axis mapping method (section 6.3, Algorithm 8; overlapAxis of 6.3.2), kept as a baseline.

Like the naive method (:mod:`mhmap.mapping.naive`), but a node after a step is first guessed by
the step constraint (eq. 6.8) and then fitted by ICP in (u, θ) onto the map axis C_g (eq. 6.9);
in-place nodes use the in-place constraint on the fitted node (eq. 6.10).

The axis is made by the caller's ``make_axis(poses, nodes) -> (m, 2)``: given the map-frame poses
of nodes 0..k−1 and those nodes, it returns the map-frame axis (6.3.1: the longest leaf-to-leaf
path of the skeleton of the union of the placed posture-image hulls). This module does not build
skeletons itself; :func:`placed_curves_axis` is a simple stand-in that needs only the curves.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..config import ICPConfig
from ..geometry.poses import transform_points
from .icp import ICPError, ICPResult, as_curve, curve_arrays, icp_utheta
from .naive import STEP_DISPLACEMENT, MapResult, NodeCurve, constraint_parent, overlap


def overlap_axis(x_guess, curve, axis, cfg: ICPConfig = ICPConfig()) -> tuple[np.ndarray, ICPResult]:
    """overlapAxis (6.3.2): the map-frame pose of a node fitted onto the map axis from a guess."""
    host = as_curve(axis, "axis")
    fit = icp_utheta(host, curve, init_pose=np.asarray(x_guess, float), cfg=cfg)
    return fit.pose, fit


def placed_curves_axis(poses, nodes: Sequence[NodeCurve], join: float = 0.2) -> np.ndarray:
    """Stand-in axis from the placed curves alone (all running tail → head): start with node 0's
    curve; for each later placed curve, append its part beyond the chain's head end and prepend its
    part before the chain's tail end, where it passes within ``join`` of that end."""
    chain = transform_points(poses[0], curve_arrays(nodes[0].curve)[0])
    for p, n in zip(poses[1:], nodes[1:]):
        c = transform_points(p, curve_arrays(n.curve)[0])
        d = np.hypot(*(c - chain[-1]).T)
        i = int(np.argmin(d))
        if d[i] < join and i < len(c) - 1:
            chain = np.vstack([chain, c[i + 1:]])
        d = np.hypot(*(c - chain[0]).T)
        i = int(np.argmin(d))
        if d[i] < join and i > 0:
            chain = np.vstack([c[:i], chain])
    return chain


def axis_map(nodes: Sequence[NodeCurve], make_axis: Callable = placed_curves_axis, start_pose=(0.0, 0.0, 0.0),
             cfg: ICPConfig = ICPConfig(), step: float = STEP_DISPLACEMENT) -> MapResult:
    """Algorithm 8 over a node sequence (see module doc)."""
    if len(nodes) == 0:
        raise ICPError("axis_map: no nodes")
    poses = [np.asarray(start_pose, float).reshape(3)]
    fits, parents = [None], [-1]
    for k in range(1, len(nodes)):
        j = constraint_parent(nodes, k)
        x, fit = overlap(poses[j], nodes[j].curve, nodes[k].curve, nodes[k].action, cfg, step)
        if nodes[k].action != "0":
            axis = np.asarray(make_axis(poses, nodes[:k]), float)
            if len(axis) >= 2:
                x, fit = overlap_axis(x, nodes[k].curve, axis, cfg)
        poses.append(x)
        fits.append(fit)
        parents.append(j)
    return MapResult(np.array(poses), fits, parents)

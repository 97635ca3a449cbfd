"""The overlap function (section 6.2.1, Algorithm 6) and the naive mapping method (section 6.2,
Algorithm 7), kept as a baseline.

Inputs are plain: a sequence of :class:`NodeCurve` (the gait action before the node, its sweep
side, its spatial curve in the node frame, tail → head); :func:`naive_pose` places one node given
the poses of the nodes before it (:class:`~mhmap.mapping.baselines.NaiveMapper` runs it online).

Constraints (6.2.3): a node after no move (action ``'0'``) is constrained in place to the node
before it; a node after a step (``'f'``/``'b'``) is constrained to the last earlier node with the
same sweep side (the step constraint, X_{k−2} → X_k in Algorithm 7), or to the node before it if
there is none.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..config import ICPConfig
from ..geometry.poses import compose
from .icp import ICPError, ICPResult, as_curve, curve_arrays, icp_utheta

STEP_DISPLACEMENT = 0.5        # arc length a locomotion step moves p_a along C_a (6.2.1) [m]


@dataclass(frozen=True)
class NodeCurve:
    """One map node: ``action`` ('f' | 'b' | '0') before it, ``sweep`` ('front' | 'back'), and its
    spatial curve (an (n, 2) array or :class:`Curve`) in the node frame, running tail → head."""
    action: str
    sweep: str
    curve: object

    def __post_init__(self):
        if self.action not in ("f", "b", "0"):
            raise ValueError(f"NodeCurve: action must be 'f', 'b' or '0', got {self.action!r}")
        curve_arrays(self.curve, "NodeCurve.curve")


def displacement(action: str, step: float = STEP_DISPLACEMENT) -> float:
    """Arc displacement of the action estimate (6.2.1): f → +step, b → −step, '0' → 0."""
    return {"f": step, "b": -step, "0": 0.0}[action]


def overlap(x_a, curve_a, curve_b, action: str, cfg: ICPConfig = ICPConfig(),
            step: float = STEP_DISPLACEMENT) -> tuple[np.ndarray, ICPResult]:
    """Algorithm 6: the pose X_b (map frame) of the node whose curve is ``curve_b``, given node a's
    pose ``x_a`` and curve ``curve_a`` (each in its own node frame) and the action between them.

    p_a = point of C_a closest to O_a, displaced along C_a by the action estimate; C_b's point
    closest to O_b is put there with its tangent along C_a's, and ICP in (u, θ) along C_a refines."""
    host = as_curve(curve_a, "curve_a")
    _, arc_a, _ = host.closest((0.0, 0.0))
    fit = icp_utheta(host, curve_b, arc0=arc_a + displacement(action, step), dtheta0=0.0, cfg=cfg)
    return compose(np.asarray(x_a, float), fit.pose), fit


def constraint_parent(nodes: Sequence[NodeCurve], k: int) -> int:
    """The node that node k is constrained to (6.2.3)."""
    if k == 0:
        return -1
    if nodes[k].action == "0":
        return k - 1
    for j in range(k - 1, -1, -1):
        if nodes[j].sweep == nodes[k].sweep:
            return j
    return k - 1


def naive_pose(nodes: Sequence[NodeCurve], poses, k: int, cfg: ICPConfig = ICPConfig(),
               step: float = STEP_DISPLACEMENT) -> tuple[np.ndarray, ICPResult, int]:
    """Algorithm 7, one node: node k (k >= 1) placed by the overlap function against its constraint
    parent j among the placed ``poses`` of nodes 0..k-1; returns (X_k, the fit, j)."""
    if not 0 < k < len(nodes) or len(poses) < k:
        raise ICPError(f"naive_pose: node {k} needs nodes 0..{k - 1} placed ({len(poses)} poses, {len(nodes)} nodes)")
    j = constraint_parent(nodes, k)
    x, fit = overlap(poses[j], nodes[j].curve, nodes[k].curve, nodes[k].action, cfg, step)
    return x, fit, j

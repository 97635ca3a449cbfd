"""The baseline mappers of chapter 6: naive (Algorithm 7) and axis (Algorithm 8), online.

Both place nodes one by one (:func:`~mhmap.mapping.naive.naive_pose`,
:func:`~mhmap.mapping.axis.axis_pose`) and draw the map as the skeleton of the union of the
placed hulls; they have no junctions. The registry of all mappers is :mod:`mhmap.mappers`.
"""
from __future__ import annotations

import numpy as np

from ..config import MhmapConfig
from .axis import axis_pose
from .naive import NodeCurve, naive_pose
from .skeleton import SkeletonError, generate_skeleton, longest_splice, transform_polygon
from .node_geometry import node_geometry


class _BaselineMapper:
    """Shared part of the naive and axis baselines: nodes placed one by one, the map drawn as
    the skeleton of the union of the placed hulls (no junctions: these methods have none)."""

    kind = "baseline"

    def __init__(self, cfg: MhmapConfig = MhmapConfig(), rng=None):
        self.cfg = cfg
        self.rng = rng
        self.origin = np.zeros(3)
        self.geoms = []
        self.nodes: list[NodeCurve] = []
        self._poses: list[np.ndarray] = []

    def set_origin(self, pose) -> None:
        self.origin = np.asarray(pose, float).reshape(3)

    def _place(self, k: int) -> np.ndarray:
        raise NotImplementedError

    def add_node(self, record, sensed) -> np.ndarray:
        # the baselines keep the whole sensed curve (their table was measured so; skeleton_map.swept_part)
        ng = node_geometry(record, sensed, self.cfg.robot, self.cfg.gpac, swept_only=False)
        self.geoms.append(ng)
        self.nodes.append(NodeCurve(ng.action, ng.sweep, ng.curve))
        k = len(self.nodes) - 1
        x = self.origin.copy() if k == 0 else self._place(k)
        self._poses.append(np.asarray(x, float))
        return self._poses[-1]

    @property
    def poses(self) -> np.ndarray:
        return np.array(self._poses).reshape(-1, 3)

    @property
    def node_ids(self) -> list[int]:
        return [g.node for g in self.geoms]

    def skeleton(self, upto: int | None = None):
        n = len(self.geoms) if upto is None else upto
        hulls = [transform_polygon(self._poses[i], self.geoms[i].hull) for i in range(n)]
        return generate_skeleton(hulls)

    def to_map_dict(self) -> dict:
        try:
            sk = self.skeleton()
            lines = self._lines(sk)
        except SkeletonError:
            lines = []
        return {"frame": "world",
                "skeletons": [{"id": 0, "parent": None, "branch_point": None,
                               "polylines": [np.round(p, 6).tolist() for p in lines],
                               "members": [int(g.node) for g in self.geoms]}],
                "junctions": [], "hypotheses": {}}

    def _lines(self, sk):
        return sk.polylines


class NaiveMapper(_BaselineMapper):
    """Algorithm 7: in-place and step constraints between nodes (6.2.3)."""

    kind = "naive"

    def _place(self, k):
        return naive_pose(self.nodes, self._poses, k, self.cfg.mapping.icp)[0]


class AxisMapper(_BaselineMapper):
    """Algorithm 8: the step-constraint guess refined on the map axis — the longest leaf-to-leaf
    path of the skeleton of the union of placed hulls (6.3.1)."""

    kind = "axis"

    def _place(self, k):
        axis = None
        if self.nodes[k].action != "0":
            try:
                axis = longest_splice(self.skeleton(k))
            except SkeletonError:
                pass
        return axis_pose(self.nodes, self._poses, k, axis, self.cfg.mapping.icp)[0]

    def _lines(self, sk):
        return [longest_splice(sk)]

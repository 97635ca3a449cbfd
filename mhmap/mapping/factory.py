"""Mapper factory and the common Mapper protocol.

Every mapper is incremental:

* ``set_origin(pose)`` — the first node's GPAC-frame pose in the world (the only prior);
* ``add_node(record, sensed) -> pose`` — one NodeRecord and its SensedNode; returns X_k, the
  node's GPAC-frame pose in the world;
* ``poses`` — (n, 3) current estimates of all nodes so far, in order; ``node_ids``;
* ``to_map_dict()`` — DESIGN.md's map.json (world frame).

Kinds: ``naive`` (Algorithm 7), ``axis`` (Algorithm 8), ``junction`` (Algorithms 10–12) and
``pf`` (the particle filter of issue 6, looked up in :mod:`mhmap.filter.mapper` when present).
"""
from __future__ import annotations

import importlib
from typing import Protocol, runtime_checkable

import numpy as np

from ..config import MhmapConfig
from ..geometry.poses import transform_points
from .axis import overlap_axis
from .naive import NodeCurve, constraint_parent, overlap
from .skeleton import SkeletonError, generate_skeleton, longest_splice, transform_polygon
from .skeleton_map import node_geometry

MAPPER_KINDS = ("naive", "axis", "junction", "pf")


class MapperError(ValueError):
    pass


@runtime_checkable
class Mapper(Protocol):
    kind: str

    def set_origin(self, pose) -> None: ...

    def add_node(self, record, sensed) -> np.ndarray: ...

    @property
    def poses(self) -> np.ndarray: ...

    def to_map_dict(self) -> dict: ...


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
        j = constraint_parent(self.nodes, k)
        x, _ = overlap(self._poses[j], self.nodes[j].curve, self.nodes[k].curve, self.nodes[k].action, self.cfg.icp)
        return x


class AxisMapper(_BaselineMapper):
    """Algorithm 8: the step-constraint guess refined on the map axis — the longest leaf-to-leaf
    path of the skeleton of the union of placed hulls (6.3.1)."""

    kind = "axis"

    def _place(self, k):
        j = constraint_parent(self.nodes, k)
        x, _ = overlap(self._poses[j], self.nodes[j].curve, self.nodes[k].curve, self.nodes[k].action, self.cfg.icp)
        if self.nodes[k].action != "0":
            try:
                axis = longest_splice(self.skeleton(k))
            except SkeletonError:
                axis = None
            if axis is not None and len(axis) >= 3:
                x, _ = overlap_axis(x, self.nodes[k].curve, axis, self.cfg.icp)
        return x

    def _lines(self, sk):
        return [longest_splice(sk)]


def make_mapper(kind: str, cfg: MhmapConfig | None = None, rng: np.random.Generator | None = None):
    """A mapper of ``kind`` ('naive' | 'axis' | 'junction' | 'pf')."""
    cfg = cfg or MhmapConfig()
    if kind == "naive":
        return NaiveMapper(cfg, rng)
    if kind == "axis":
        return AxisMapper(cfg, rng)
    if kind == "junction":
        from .junction import JunctionMapper
        return JunctionMapper(cfg, rng)
    if kind == "pf":
        try:
            mod = importlib.import_module("mhmap.filter.mapper")
        except ModuleNotFoundError:
            raise MapperError("mapper 'pf' (the particle filter, issue 6) is not available in this build yet; "
                              "use --mapper junction, axis or naive") from None
        return mod.make_pf_mapper(cfg, rng)
    raise MapperError(f"unknown mapper {kind!r}; expected one of {MAPPER_KINDS}")

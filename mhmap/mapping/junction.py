"""The junction mapping method (section 7.2, Algorithms 10–12).

Per node k (Algorithm 10, one node at a time so it works for any sweep/action sequence):

1. Prediction X̂_k = X_{k−1} ⊕ motion_k (the brain's GPAC-frame odometry, record.motion; the
   overlap/step constraint of Algorithm 10 is replaced by this motion estimate). The 8.6 gates
   and prior of steps 2 and 4 are scaled by the node's own motion σ
   (:mod:`mhmap.mapping.motion_noise`).
2. MOTIONONSKELETONS (Algorithm 11): ICP of the node's spatial curve on every global splice of
   the skeleton map from X̂_k; the best result by the utility of 8.10.5 (extension allowed: at
   the frontier every fit extends the map) becomes X_k.
3. ADDTOSKELETONS (Algorithm 12 / 7.2.3): point-soup divergence test; a diverging node starts a
   child skeleton; otherwise it joins the most junior overlapped skeletons.
4. Localization on the map (8.10) when the node is contained in the map: splices chosen by
   the neighbourhood rule, ICP from spaced initial poses, filter (extension/divergence rejected)
   and utility; the best accepted result replaces X_k.
5. GENSKELETONS (Algorithm 13) for the touched skeletons, then skeleton merging (8.12).
"""
from __future__ import annotations

import logging

import numpy as np

from ..config import MhmapConfig
from ..geometry.poses import compose
from .localize import contained_fit, motion_fit
from .motion_noise import node_params
from .node_geometry import node_geometry
from .skeleton_map import SkeletonMap

log = logging.getLogger(__name__)


def start_heading_offset(curve: np.ndarray, lo: float = 0.25, hi: float = 0.75) -> float:
    """Heading of the pipe axis in the first node's GPAC frame: the principal direction of the
    middle stretch (arc fractions ``lo``..``hi``) of its sensed curve, sign along +x.

    Decision (the known start, DESIGN.md, is the pose of the body lying straight along the pipe,
    head towards θ): the first rest posture's GPAC frame is not that straight body's frame — a
    concertina wave tilts it by a few hundredths of a radian, which over a 10 m map is 0.2 m of
    lateral drift. The sensed curve is the medial axis of the swept pipe, so its middle stretch
    gives the pipe axis in the GPAC frame; the first node is placed so that this axis points
    along θ. The swept ends are left out (sweeping bends them)."""
    return pipe_axis([curve], lo, hi)


def pipe_axis(curves, lo: float = 0.25, hi: float = 0.75) -> float:
    """:func:`start_heading_offset` of several curves in one frame, their middle stretches pooled
    (the start posture's two sweeps: each bends its own swept end, their union the least)."""
    pts = []
    for c in curves:
        c = np.asarray(c, float)
        L = np.r_[0.0, np.cumsum(np.hypot(*np.diff(c, axis=0).T))]
        pts.append(c[(L >= lo * L[-1]) & (L <= hi * L[-1])])
    q = np.vstack(pts) if pts else np.zeros((0, 2))
    if len(q) < 3:
        return 0.0
    q = q - q.mean(0)
    d = np.linalg.svd(q, full_matrices=False)[2][0]
    if d[0] < 0:
        d = -d
    return float(np.arctan2(d[1], d[0]))


class JunctionMapper:
    """Incremental junction mapper; ``add_node(record, sensed)`` returns X_k (GPAC frame, world)."""

    kind = "junction"

    def __init__(self, cfg: MhmapConfig = MhmapConfig(), rng: np.random.Generator | None = None):
        self.cfg = cfg
        self.rng = rng
        self.params = cfg.mapping
        self.map = SkeletonMap(cfg.mapping.divergence, cfg.mapping.icp, cfg.mapping.skeleton_map)
        self.origin = np.zeros(3)
        self.order: list[int] = []
        self.last: np.ndarray | None = None
        self.log: list[dict] = []

    def set_origin(self, pose) -> None:
        """The pose of the first node's GPAC frame in the world (from the known start pose)."""
        self.origin = np.asarray(pose, float).reshape(3)

    def add_node(self, record, sensed) -> np.ndarray:
        ng = node_geometry(record, sensed, self.cfg.robot, self.cfg.gpac)
        k = ng.node
        c = self.cfg
        info: dict = {"node": k}
        # the 8.6 gates and prior follow this node's own motion σ (mhmap.mapping.motion_noise)
        lp = node_params(record, c, self.params.localize)
        if self.last is None:
            x = self.origin.copy()
            if self.params.align_start:
                x[2] = x[2] - start_heading_offset(ng.curve)
                info["start_offset"] = round(float(self.origin[2] - x[2]), 4)
        else:
            pred = compose(self.last, record.motion)
            x = pred
            splices = self.map.global_splices()
            # an in-place node (action '0': the other sweep of the same rest posture) keeps the
            # pose: the in-place constraint of 6.2.3 with the GPAC frame unchanged
            if splices and record.action != "0":
                b = motion_fit(ng.curve, pred, splices, c, lp, self.params.motion_prior)
                if b is not None:
                    x = b.pose
                info["motion"] = None if b is None else {"splice": b.splice, "kind": b.kind, "utility": round(b.utility, 3)}
        res = self.map.add_pose(k, x, ng.curve, ng.hull, regenerate=False)
        info["add"] = res["kind"]
        if self.params.relocalize and res["kind"] == "contained" and self.last is not None:
            b = contained_fit(ng.curve, x, self.map.global_splices(), c, lp, self.params.motion_prior)
            if b is not None:
                self.map.set_node_pose(k, b.pose)
                info["localized"] = {"splice": b.splice, "utility": round(b.utility, 3),
                                     "shift": round(float(np.hypot(*(b.pose[:2] - x[:2]))), 3)}
        self.map.regenerate(res["skeletons"])
        if self.params.merge:
            merged = self.map.merge_skeletons()
            if merged:
                info["merged"] = merged
        self.order.append(k)
        self.last = self.map.node_pose(k)
        self.log.append(info)
        log.debug("node %d: %s", k, info)
        return self.last

    @property
    def poses(self) -> np.ndarray:
        return np.array([self.map.node_pose(k) for k in self.order]).reshape(-1, 3)

    @property
    def node_ids(self) -> list[int]:
        return list(self.order)

    def to_map_dict(self) -> dict:
        return self.map.to_map_dict()

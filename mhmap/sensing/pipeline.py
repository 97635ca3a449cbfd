"""The sensing pipeline: snapshots of one sweep → spatial curves and features (chapter 2, 3.6).

``SpatialSensor(cfg).process(node_record) -> SensedNode``:
posture image (2.3.1) → [reference stabilization (2.5.2)] → alpha hull (2.4.2) → hull image →
medial axis (2.4.3) → spatial curves (all leaf pairs) → features (3.6).

Degenerate input gives an explicit result, never a crash:
  * no snapshots → ``SensingError`` (there is nothing to sense; the record is malformed);
  * status ``"empty"``: no free cell at all (cannot happen with ≥ 1 snapshot inside the grid);
  * status ``"footprint"``: the sweep never left the body's own footprint (a single snapshot,
    or a sweep that did not move): the hull is the body itself and the curve is the body's
    gross posture — the "instantaneous shot" fallback of section 2.5.2;
  * status ``"no-axis"``: the skeleton has fewer than two pixels (no curve);
  * status ``"ok"`` otherwise.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .features import Feature, detect_features
from .hull import alpha_hull, hull_image
from .medial_axis import MedialAxis, SpatialCurve, medial_axis, spatial_curves
from .params import SensingConfig
from .posture_image import Grid, PostureImage, SensingError, posture_image, stabilize_poses


@dataclass
class SensedNode:
    node: int
    sweep: str
    status: str                       # ok | footprint | no-axis | empty
    posture: PostureImage
    hull: object                      # shapely Polygon / MultiPolygon (may be empty)
    hull_image: np.ndarray
    axis: MedialAxis | None
    curves: list[SpatialCurve]
    features: list[Feature]
    timings: dict = field(default_factory=dict)
    snapshot_poses: np.ndarray | None = None   # the (possibly stabilized) poses used

    @property
    def grid(self) -> Grid:
        return self.posture.grid

    @property
    def n_leaves(self) -> int:
        return self.axis.n_leaves if self.axis is not None else 0

    @property
    def main_curve(self) -> SpatialCurve | None:
        """The longest spatial curve (the through path), or None."""
        return max(self.curves, key=lambda c: c.length) if self.curves else None


class SpatialSensor:
    """One pipeline object for the sensing job; ``cfg`` is the project-wide MhmapConfig (its
    robot, posture-image and sensing sections) or a SensingConfig (with the default robot and
    posture image)."""

    def __init__(self, cfg=None):
        self.cfg, self.robot, self.posture = SensingConfig.sections(cfg)
        self.grid = Grid.from_config(self.robot, self.posture)

    def process(self, record) -> SensedNode:
        """Sense one NodeRecord (anything with node, sweep, snapshots, snapshot_poses)."""
        where = f"node {getattr(record, 'node', '?')}"
        snaps = np.asarray(record.snapshots, float)
        poses = np.asarray(record.snapshot_poses, float)
        if snaps.size == 0:
            raise SensingError(f"{where}: the sweep has no snapshots")
        try:
            return self.process_snapshots(snaps, poses, sweep=record.sweep, node=int(record.node))
        except SensingError as exc:
            raise SensingError(f"{where}: {exc}") from None

    def process_snapshots(self, snapshots, poses, sweep: str = "front", node: int = -1) -> SensedNode:
        cfg, robot = self.cfg, self.robot
        t = {}
        t0 = time.perf_counter()
        snapshots = np.asarray(snapshots, float)
        if snapshots.ndim != 2 or snapshots.shape[1] != robot.n_joints:
            raise SensingError(f"snapshots must have shape (S, {robot.n_joints}), got {snapshots.shape}")
        poses = np.asarray(poses, float).reshape(-1, 3)
        if len(snapshots) == 0:
            raise SensingError("the sweep has no snapshots")
        if cfg.stabilize:
            poses = stabilize_poses(snapshots, poses, sweep, robot)
        pim = posture_image(snapshots, poses, robot, self.posture, cfg.raster)
        t["image"] = time.perf_counter() - t0
        if pim.n_free == 0:
            empty = np.zeros_like(pim.image)
            return SensedNode(node, sweep, "empty", pim, alpha_hull(np.zeros((0, 2)), 1.0), empty, None, [], [], t, poses)
        t1 = time.perf_counter()
        geom = alpha_hull(pim.free_points(), self.posture.alpha_radius)
        himg = hull_image(geom, self.grid, free=pim.image)
        t["hull"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        axis = medial_axis(himg, self.grid, cfg.min_branch)
        curves = spatial_curves(axis, himg, cfg.smooth_sigma, cfg.spacing, cfg.tip_window, cfg.max_extrapolation,
                                cfg.thin_sigma)
        t["axis"] = time.perf_counter() - t2
        t3 = time.perf_counter()
        feats = detect_features(curves, himg, self.grid, cfg.bloom_ratio, cfg.arch_ratio, cfg.tip_zone,
                                cfg.bend_window, cfg.bend_angle, cfg.feature_merge)
        t["features"] = time.perf_counter() - t3
        t["total"] = time.perf_counter() - t0
        # the sweep added less than one body width of cells beyond the rest posture's body
        moved = pim.swept_beyond_footprint() > robot.n_segments * 0.5
        status = "ok" if moved else "footprint"
        if not curves:
            status = "no-axis"
        return SensedNode(node, sweep, status, pim, geom, himg, axis, curves, feats, t, poses)

    def process_all(self, records) -> list[SensedNode]:
        return [self.process(r) for r in records]

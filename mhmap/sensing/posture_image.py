"""Posture image: the local occupancy grid of section 2.3.1 (eqs. 2.4–2.12).

The grid has square cells of side s_p (0.05 m = l/3), half-size s_M = l·N + pad (eq. 2.4) and
n_p × n_p cells with n_p = ⌈2 s_M / s_p + 1⌉ forced odd (eq. 2.5), so that the centre of the
middle cell ⌊n_p/2⌋ is the origin of the node frame (eq. 2.10: the body frame of the rest
posture). Cell (i_x, i_y) has its centre at p = (i − ⌊n_p/2⌋)·s_p and the point p lies in cell
i = ⌊p/s_p + ½⌋ + ⌊n_p/2⌋. (The printed eqs. 2.6–2.9 mix a factor s_p/2 and a ⌈n_p/2⌉ offset
that contradict each other and the "origin at the centre of the extra cell" of eq. 2.5; this is
the consistent reading.) Arrays are indexed ``image[i_y, i_x]``; 1 = free, 0 = unknown.

Every snapshot of a sweep (joint angles + body-frame pose in the node frame) gives the segment
rectangles of eqs. 2.11/2.12 (:func:`mhmap.geometry.kinematics.segment_rectangles`), which are
rasterized by the numba kernel, its numpy reference or OpenCV (:mod:`.raster_kernel`).
Reference stabilization of the origin (section 2.5.2) is :func:`stabilize_poses`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import splev, splprep

from ..config import PostureImageConfig, RobotConfig
from ..geometry.kinematics import joint_points, segment_poses, segment_rectangles
from ..geometry.poses import compose, rigid_fit
from .raster_kernel import FILLERS
from ..errors import MhmapError


class SensingError(MhmapError, ValueError):
    """Input the sensing pipeline cannot use, with what and where."""


@dataclass(frozen=True)
class Grid:
    """Geometry of the posture-image grid (eqs. 2.4–2.9)."""
    cell: float = 0.05
    n: int = 401

    @classmethod
    def from_config(cls, robot: RobotConfig = RobotConfig(), posture: PostureImageConfig = PostureImageConfig()) -> "Grid":
        if posture.cell <= 0:
            raise SensingError(f"posture image: cell size must be positive, got {posture.cell}")
        s_m = robot.seg_length * robot.n_segments + posture.pad          # eq. 2.4
        n = int(math.ceil(2.0 * s_m / posture.cell + 1.0 - 1e-9))        # eq. 2.5
        if n % 2 == 0:
            n += 1
        return cls(cell=float(posture.cell), n=n)

    @property
    def centre(self) -> int:
        return self.n // 2

    @property
    def half_size(self) -> float:
        return self.centre * self.cell

    def to_pixel(self, pts) -> np.ndarray:
        """Continuous pixel coordinates (x = column, y = row) of node-frame points (…, 2)."""
        return np.asarray(pts, float) / self.cell + self.centre

    def to_index(self, pts) -> np.ndarray:
        """Integer cell indices (i_x, i_y) of the cells containing the points (eqs. 2.8/2.9)."""
        return np.floor(self.to_pixel(pts) + 0.5).astype(np.int64)

    def to_point(self, idx) -> np.ndarray:
        """Node-frame centres of cells (i_x, i_y) (eqs. 2.6/2.7)."""
        return (np.asarray(idx, float) - self.centre) * self.cell

    def inside(self, idx) -> np.ndarray:
        idx = np.asarray(idx)
        return np.all((idx >= 0) & (idx < self.n), axis=-1)


@dataclass
class PostureImage:
    image: np.ndarray          # (n, n) uint8, image[iy, ix], 1 = free
    grid: Grid
    n_snapshots: int
    footprint: np.ndarray      # (n, n) uint8: the first snapshot alone (the rest posture's body)

    @property
    def n_free(self) -> int:
        return int(self.image.sum())

    def free_cells(self) -> np.ndarray:
        """(k, 2) indices (i_x, i_y) of the free cells."""
        iy, ix = np.nonzero(self.image)
        return np.column_stack([ix, iy])

    def free_points(self) -> np.ndarray:
        """(k, 2) node-frame centres of the free cells."""
        return self.grid.to_point(self.free_cells())

    def swept_beyond_footprint(self) -> int:
        """Number of free cells not covered by the first snapshot's body."""
        return int(np.count_nonzero(self.image & (1 - self.footprint)))


def snapshot_rectangles(snapshots, poses, robot: RobotConfig = RobotConfig()) -> np.ndarray:
    """Rectangles (S·N, 4, 2) of every segment of every snapshot in the node frame (eqs. 2.11/2.12):
    snapshot s has joint angles ``snapshots[s]`` and body-frame (segment N/2) pose ``poses[s]``."""
    snapshots = np.asarray(snapshots, float)
    poses = np.asarray(poses, float).reshape(-1, 3)
    if snapshots.ndim != 2 or snapshots.shape[1] != robot.n_joints:
        raise SensingError(f"snapshots must have shape (S, {robot.n_joints}), got {snapshots.shape}")
    if len(snapshots) != len(poses):
        raise SensingError(f"{len(snapshots)} snapshots but {len(poses)} snapshot poses")
    rects = [segment_rectangles(segment_poses(phi, robot.seg_length, root=robot.body_index, root_pose=p),
                                robot.seg_length, robot.seg_width) for phi, p in zip(snapshots, poses)]
    return np.concatenate(rects) if rects else np.zeros((0, 4, 2))


def rasterize(rects, grid: Grid, method: str = "numba", out: np.ndarray | None = None) -> np.ndarray:
    """Occupancy image of node-frame rectangles (R, 4, 2)."""
    if method not in FILLERS:
        raise SensingError(f"unknown rasterizer {method!r}; choose one of {sorted(FILLERS)}")
    img = np.zeros((grid.n, grid.n), np.uint8) if out is None else out
    rects = np.asarray(rects, float).reshape(-1, 4, 2)
    px = grid.to_pixel(rects)
    if len(px) and (px.min() < 0 or px.max() > grid.n - 1):
        raise SensingError(f"posture reaches outside the {grid.n}x{grid.n} posture-image grid "
                           f"(|p| > {grid.half_size:.2f} m): snapshot poses are not in the node frame?")
    return FILLERS[method](img, px)


def posture_image(snapshots, poses, robot: RobotConfig = RobotConfig(), posture: PostureImageConfig = PostureImageConfig(),
                  method: str = "numba") -> PostureImage:
    """The posture image I_k of one sweep (section 2.3.1)."""
    grid = Grid.from_config(robot, posture)
    snapshots = np.asarray(snapshots, float)
    if snapshots.ndim == 1:
        snapshots = snapshots[None]
    poses = np.asarray(poses, float).reshape(-1, 3)
    rects = snapshot_rectangles(snapshots, poses, robot)
    img = rasterize(rects, grid, method)
    foot = rasterize(rects[:robot.n_segments], grid, method) if len(rects) else np.zeros_like(img)
    return PostureImage(image=img, grid=grid, n_snapshots=len(snapshots), footprint=foot)


def anchored_segments(sweep: str, robot: RobotConfig = RobotConfig()) -> slice:
    """Joint points of the half that holds still during a sweep: the back half (tail … body
    frame) for a front sweep, the front half for a back sweep (section 5.13)."""
    b = robot.body_index
    if sweep == "front":
        return slice(0, b + 1)
    if sweep == "back":
        return slice(b, robot.n_segments + 1)
    raise SensingError(f"sweep must be 'front' or 'back', got {sweep!r}")


def _anchor_curve(phi, pose, sel, robot, samples=30, smoothing=0.05):
    pts = joint_points(phi, robot.seg_length, root=robot.body_index, root_pose=pose)[sel]
    tck, _ = splprep([pts[:, 0], pts[:, 1]], s=smoothing, k=3)
    return np.column_stack(splev(np.linspace(0.0, 1.0, samples), tck))


def stabilize_poses(snapshots, poses, sweep: str, robot: RobotConfig = RobotConfig(), smoothing: float = 0.05) -> np.ndarray:
    """Reference stabilization (section 2.5.2): the anchored half's gross posture (a smoothing
    B-spline β_t through its joint points) should not move during a sweep, so each snapshot's
    origin O_t is corrected by the rigid transform that aligns β_t with β_0, the first
    snapshot's. Decision: 2.5.2 aligns β_t with β_{t−1}, the previous corrected snapshot; a
    chain carries one snapshot's error (a joint reading far out in the encoder noise bends β_t)
    into every later one, and on the Bullet sweeps both give the same errors
    (``experiments.snapshot_pose_error``). Returns corrected poses (S, 3)."""
    snapshots = np.asarray(snapshots, float).reshape(-1, robot.n_joints)
    poses = np.array(poses, float).reshape(-1, 3)
    sel = anchored_segments(sweep, robot)
    if len(poses) < 2:
        return poses
    first = _anchor_curve(snapshots[0], poses[0], sel, robot, smoothing=smoothing)
    for t in range(1, len(poses)):
        cur = _anchor_curve(snapshots[t], poses[t], sel, robot, smoothing=smoothing)
        poses[t] = compose(rigid_fit(cur, first), poses[t])
    return poses

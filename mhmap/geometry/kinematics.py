"""Snake kinematics from joint angles (eqs. 2.11, 2.12, 4.12, 4.13; Algorithm 4).

Convention (fixed for the whole project):
  * segments 0..N-1, segment 0 is the tail, segment N-1 the head; "forward" is towards the head;
  * joint j (0..N-2) joins segment j and segment j+1;
  * the pose of segment i, P_i = (x_i, y_i, θ_i), sits at the segment's rear end (the joint
    with segment i-1, or the tail tip for i = 0) and θ_i is the segment's heading, so that
        x_{i+1} = x_i + l cos θ_i,  y_{i+1} = y_i + l sin θ_i,  θ_{i+1} = θ_i − φ_i     (4.12)
        θ_i = θ_{i+1} + φ_i,  x_i = x_{i+1} − l cos θ_i,  y_i = y_{i+1} − l sin θ_i      (4.13)
  * the body frame (eq. 2.10) is P_{N/2}: the body midpoint (joint N/2 − 1, joint 19 for N = 40)
    with the heading of the segment in front of it.
"""
from __future__ import annotations

import numpy as np


def segment_poses(phi, seg_length: float = 0.15, root: int | None = None, root_pose=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Poses P_0..P_{N-1} of all segments, shape (N, 3), given the joint angles ``phi`` (N-1,)
    and the pose of segment ``root`` (default the body-frame segment N/2)."""
    phi = np.asarray(phi, float)
    n = phi.shape[-1] + 1
    if root is None:
        root = n // 2
    if not 0 <= root < n:
        raise ValueError(f"root segment {root} outside 0..{n - 1}")
    theta = np.empty(n)
    theta[root] = root_pose[2]
    # forward: θ_{i+1} = θ_i − φ_i ; backward: θ_i = θ_{i+1} + φ_i
    if root < n - 1:
        theta[root + 1:] = root_pose[2] - np.cumsum(phi[root:])
    if root > 0:
        theta[:root] = (root_pose[2] + np.cumsum(phi[:root][::-1]))[::-1]
    step = seg_length * np.column_stack([np.cos(theta), np.sin(theta)])
    xy = np.empty((n, 2))
    xy[root] = root_pose[:2]
    if root < n - 1:
        xy[root + 1:] = np.asarray(root_pose[:2]) + np.cumsum(step[root:-1], axis=0)
    if root > 0:
        xy[:root] = np.asarray(root_pose[:2]) - np.cumsum(step[:root][::-1], axis=0)[::-1]
    return np.column_stack([xy, theta])


def joint_points(phi, seg_length: float = 0.15, root: int | None = None, root_pose=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The N+1 points along the body: the rear end of every segment and the head tip, (N+1, 2)."""
    poses = segment_poses(phi, seg_length, root, root_pose)
    tip = poses[-1, :2] + seg_length * np.array([np.cos(poses[-1, 2]), np.sin(poses[-1, 2])])
    return np.vstack([poses[:, :2], tip])


def segment_rectangles(poses, seg_length: float = 0.15, seg_width: float = 0.05) -> np.ndarray:
    """Rectangles R_i (eqs. 2.11/2.12) of segments with the given poses, shape (N, 4, 2),
    corners counter-clockwise."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    ax = np.column_stack([c, s]) * seg_length
    nx = np.column_stack([-s, c]) * (seg_width / 2.0)
    p0 = poses[:, :2]
    return np.stack([p0 - nx, p0 + ax - nx, p0 + ax + nx, p0 + nx], axis=1)

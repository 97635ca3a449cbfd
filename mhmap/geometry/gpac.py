"""Gross Posture Approximation Curve and its local frame (section 4.4, eq. 4.22)."""
from __future__ import annotations

import numpy as np

from ..config import GPACConfig, RobotConfig
from .curves import Curve
from .kinematics import joint_points
from .poses import relative


def gpac(phi, robot: RobotConfig = RobotConfig(), cfg: GPACConfig = GPACConfig(), root_pose=(0.0, 0.0, 0.0)) -> Curve:
    """The GPAC of posture ``phi``: a ``splprep`` B-spline (smoothing 0.5) through the segment
    positions (rear ends and head tip) computed from the body frame (section 4.4.1), sampled at 100 arc-length points.
    The curve runs tail → head."""
    pts = joint_points(phi, robot.seg_length, root=robot.body_index, root_pose=root_pose)
    return Curve(pts, smoothing=cfg.smoothing, samples=cfg.samples)


def gpac_frame(phi, robot: RobotConfig = RobotConfig(), cfg: GPACConfig = GPACConfig(), root_pose=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Pose of the GPAC local frame Ô (σ(d_max/2), x-axis forward) in the frame of ``root_pose``."""
    return gpac(phi, robot, cfg, root_pose).frame_at_half()


def step_transform(body_before, phi_before, body_after, phi_after, robot: RobotConfig = RobotConfig(),
                   cfg: GPACConfig = GPACConfig()) -> np.ndarray:
    """Motion estimate of one step (section 4.4.3): the GPAC frame after the step expressed in
    the GPAC frame before it, given each rest posture's body-frame pose in a common frame
    (the reference-pose estimate)."""
    a = gpac_frame(phi_before, robot, cfg, root_pose=body_before)
    b = gpac_frame(phi_after, robot, cfg, root_pose=body_after)
    return relative(a, b)

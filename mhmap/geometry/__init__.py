"""Planar geometry shared by every stage: poses, frames and the snake's kinematics."""
from .poses import compose, inverse, relative, wrap_angle, transform_points
from .kinematics import segment_poses, segment_rectangles, joint_points

__all__ = ["compose", "inverse", "relative", "wrap_angle", "transform_points",
           "segment_poses", "segment_rectangles", "joint_points"]

"""Snapshot body pose from the still half (joint angles only)."""
import numpy as np

from mhmap.geometry.kinematics import segment_poses
from mhmap.motion.estimate import still_half_pose


def test_still_half_pose_recovers_the_body_pose_when_only_the_front_moves():
    rng = np.random.default_rng(3)
    rest = 0.3 * np.sin(np.arange(39) * 0.7)
    rest_body = np.array([1.0, -2.0, 0.4])
    now = rest.copy()
    now[20:] += rng.uniform(-0.4, 0.4, 19)          # the front half sweeps; the rear is held
    still = np.arange(0, 20)                         # segments 0..19 (joints 0..19 unchanged)
    pose = still_half_pose(rest, rest_body, now, still)
    # the tail segment is where it was at rest: the pose must put it there
    tail_rest = segment_poses(rest, 0.15, root=20, root_pose=rest_body)[0]
    tail_now = segment_poses(now, 0.15, root=20, root_pose=pose)[0]
    assert np.allclose(tail_now, tail_rest, atol=1e-9)
    assert np.allclose(pose, rest_body, atol=1e-9)   # joints 0..19 unchanged: same body pose


def test_still_half_pose_needs_two_segments():
    import pytest
    with pytest.raises(ValueError, match="at least 2"):
        still_half_pose(np.zeros(39), np.zeros(3), np.zeros(39), [3])

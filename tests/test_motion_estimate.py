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


def test_a_relaxing_still_joint_is_left_out_of_the_alignment():
    """A loaded anchor joint of the held half (joint 7) relaxes by 0.17 rad during the sweep,
    as measured in Bullet: aligning the whole held half then tilts the body pose, aligning the
    rigid run that kept its shape (segments 8..19, the body side) does not."""
    from mhmap.motion.estimate import rigid_still_segments

    rest = 0.3 * np.sin(np.arange(39) * 0.7)
    rest_body = np.array([1.0, -2.0, 0.4])
    now = rest.copy()
    now[7] += 0.17                                  # the tail side of joint 7 swings
    now[25:] += 0.3                                 # and the front half sweeps
    still = np.arange(0, 20)
    run = rigid_still_segments(rest, now, still, tol=0.05)
    assert run.tolist() == list(range(8, 20))
    exact = still_half_pose(rest, rest_body, now, still, tol=0.05)
    assert np.allclose(exact, rest_body, atol=1e-9)
    whole = still_half_pose(rest, rest_body, now, still)
    assert abs(whole[2] - rest_body[2]) > 0.01      # the whole half would have tilted it


def test_start_axis_keeps_the_known_heading_and_lateral_position():
    """MotionTracker.assume_start_axis: after the first anchors the GPAC frame keeps the known
    start's heading and lateral offset; only the displacement along the pipe is estimated."""
    import pytest

    from mhmap.geometry.gpac import gpac_frame
    from mhmap.motion.estimate import MotionTracker

    tr = MotionTracker(origin=(1.0, 2.0, 0.5))
    with pytest.raises(ValueError, match="no rest posture"):
        tr.assume_start_axis()
    phi = 0.2 * np.sin(np.arange(39) * 0.9)
    tr.rest((0.4, 0.3, 0.2), phi)                   # an estimate that drifted sideways and turned
    raw = gpac_frame(phi, root_pose=(0.4, 0.3, 0.2))
    fixed = tr.assume_start_axis()
    assert fixed == pytest.approx([raw[0], 0.0, 0.0])
    w = tr.world_pose()
    assert w[2] == pytest.approx(0.5)
    assert w[:2] == pytest.approx([1.0 + raw[0] * np.cos(0.5), 2.0 + raw[0] * np.sin(0.5)])
    # later steps compose on the corrected frame
    m = tr.rest((0.9, 0.3, 0.2), phi)
    assert tr.pose == pytest.approx(np.array([raw[0], 0.0, 0.0]) + np.array([m[0], m[1], m[2]]), abs=1e-9)

import numpy as np
import pytest

from mhmap.geometry.gpac import gpac_frame, step_transform
from mhmap.geometry.kinematics import segment_poses
from mhmap.geometry.poses import compose, relative
from mhmap.motion.estimate import MotionTracker, node_record
from mhmap.geometry.runs import longest_run_indices
from mhmap.motion.reference import ReferencePoses, pose_from


def _posture(rng):
    return rng.uniform(-0.4, 0.4, 39)


def test_kinematics_round_trip_eqs_4_12_4_13():
    rng = np.random.default_rng(1)
    phi = _posture(rng)
    p0 = np.array([0.3, -0.2, 0.7])
    p25 = pose_from(phi, 3, p0, 25, 0.15)         # forwards, eq. 4.12
    back = pose_from(phi, 25, p25, 3, 0.15)       # backwards, eq. 4.13
    assert back == pytest.approx(p0, abs=1e-12)


def test_longest_run_indices():
    m = np.zeros(16, bool)
    m[0:10] = True
    m[13:16] = True
    assert list(longest_run_indices(m)) == list(range(10))
    assert longest_run_indices(np.zeros(4, bool)).size == 0


def test_references_track_a_rigidly_anchored_back():
    """Back half immobile, front moving: the body estimate stays on the truth (Algorithm 3)."""
    rng = np.random.default_rng(2)
    phi = _posture(rng) * 0.5
    refs = ReferencePoses()
    refs.initialize(phi)
    tail_world = segment_poses(phi, 0.15)[0]
    pre = np.zeros(40, bool); pre[:15] = True
    for k in range(50):
        phi[20:] += 0.01 * np.sin(k + np.arange(19))
        refs.update(phi, pre, np.ones(40, bool))
    truth = segment_poses(phi, 0.15, root=0, root_pose=tail_world)[20]
    assert refs.estimate(phi) == pytest.approx(truth, abs=1e-9)
    assert refs.active[:15].all() and not refs.active[15:].any()


def test_recovery_from_last_best_reference():
    phi = np.zeros(39)
    refs = ReferencePoses()
    refs.initialize(phi, body_pose=(1.0, 2.0, 0.0))
    none = np.zeros(40, bool)
    refs.update(phi, none, none)                    # everything deactivated
    assert not refs.active.any()
    est = refs.estimate(phi)
    assert est == pytest.approx([1.0, 2.0, 0.0])
    pre = np.zeros(40, bool); pre[5] = True
    refs.update(phi, pre, pre)
    assert refs.active[5] and refs.recoveries >= 1
    assert refs.poses[5] == pytest.approx(segment_poses(phi, 0.15, root=20, root_pose=(1, 2, 0))[5])


def test_gpac_step_transform_recovers_known_motion():
    rng = np.random.default_rng(3)
    phi = np.sin(np.arange(39) / 2.0) * 0.3
    body_a = np.array([0.0, 0.0, 0.1])
    move = np.array([0.4, 0.05, 0.0])
    body_b = compose(body_a, move)
    # same posture, body moved: the GPAC frames move rigidly with it
    t = step_transform(body_a, phi, body_b, phi)
    fa = gpac_frame(phi, root_pose=body_a)
    fb = gpac_frame(phi, root_pose=body_b)
    assert t == pytest.approx(relative(fa, fb), abs=1e-9)
    assert np.linalg.norm(fb[:2] - fa[:2]) == pytest.approx(np.linalg.norm(move[:2]), abs=1e-6)


def test_motion_tracker_accumulates_and_node_record():
    phi = np.zeros(39)
    tr = MotionTracker(origin=(1.0, 0.0, 0.0))
    assert tr.rest((0, 0, 0), phi) == pytest.approx(np.zeros(3))
    m = tr.rest((0.3, 0.0, 0.0), phi)
    assert m == pytest.approx([0.3, 0.0, 0.0], abs=1e-6)
    assert tr.world_pose()[0] == pytest.approx(1.0 + 0.3 + gpac_frame(phi)[0], abs=1e-6)
    rec = node_record(0, "front", "f", phi, (0.3, 0, 0), [phi, phi], [(0.3, 0, 0), (0.3, 0.1, 0)], m)
    assert rec.snapshot_poses[1] == pytest.approx([0.0, 0.1, 0.0])


def test_recovery_places_an_anchored_segment_with_the_angles_of_the_drop():
    """Front anchored, back references dropped, then the back moves with no reference active:
    the front segment activated afterwards is placed from the last best reference with the
    angles of the tick it dropped (it has not moved since), not the current ones."""
    rng = np.random.default_rng(3)
    phi = _posture(rng) * 0.5
    refs = ReferencePoses()
    refs.initialize(phi)
    world = segment_poses(phi, 0.15, root=20, root_pose=(0, 0, 0))
    none = np.zeros(40, bool)
    refs.update(phi, none, none)                    # all drop on this tick (angles = phi)
    moved = phi.copy()
    moved[:10] += 0.2                               # the back (tail side) moves, front stays put
    front = np.zeros(40, bool); front[35] = True
    refs.update(moved, front, front)
    assert refs.active[35] and refs.recoveries >= 1
    assert refs.poses[35] == pytest.approx(world[35], abs=1e-9)


def test_estimate_drops_a_stale_reference():
    """A reference whose pose is off by 12 cm (a stale head reference) is left out of the
    average instead of pulling the body estimate by 12/40 of its error."""
    import numpy as np
    from mhmap.motion.reference import ReferencePoses, reject_outliers

    phi = np.zeros(39)
    refs = ReferencePoses()
    refs.initialize(phi)
    refs.poses[39, :2] += (0.12, 0.0)
    est = refs.estimate(phi)
    assert np.allclose(est, [0.0, 0.0, 0.0], atol=1e-9)
    keep_all = ReferencePoses(outlier_tol=None)
    keep_all.initialize(phi)
    keep_all.poses[39, :2] += (0.12, 0.0)
    assert abs(keep_all.estimate(phi)[0] - 0.12 / 40) < 1e-9
    # the estimate nearest the median always survives
    assert len(reject_outliers(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), 0.01)) == 1

"""Anchor odometry (control.odometry): the step's end pose from the anchors the gait holds."""
import numpy as np
import pytest

from mhmap.control.odometry import AnchorOdometry, anchor_segments
from mhmap.config.gait import GaitConfig
from mhmap.control.step import StepResult
from mhmap.geometry.kinematics import segment_poses
from mhmap.geometry.poses import compose, inverse
from mhmap.motion.reference import ReferencePoses


class _Driver:
    """The parts of control.driver.Driver the odometry reads: angles, references, listeners."""

    def __init__(self, phi, body):
        self.n = len(phi)
        self.phi = np.asarray(phi, float)
        self.refs = ReferencePoses()
        self.refs.initialize(self.phi, body_pose=body)
        self.stage_listeners = []

    def body_estimate(self):
        return self.refs.estimate(self.phi)

    def stage(self, name, phi):
        self.phi = np.asarray(phi, float)
        for cb in self.stage_listeners:
            cb(name, "ok")


def _body_keeping(phi_old, body_old, phi_new, seg):
    """The body pose that leaves segment ``seg`` where it was (exact kinematics)."""
    world = segment_poses(phi_old, 0.15, root=20, root_pose=body_old)[seg]
    rel = segment_poses(phi_new, 0.15, root=20, root_pose=(0, 0, 0))[seg]
    return compose(world, inverse(rel))


@pytest.mark.parametrize("forward", [True, False])
def test_anchor_odometry_hands_the_pose_over_from_the_rear_to_the_front_anchor(forward):
    """Rear held while the front moves, front held while the rear moves: the end pose follows
    exactly, and the references are re-seeded there; the per-tick references play no part."""
    rng = np.random.default_rng(5)
    g = GaitConfig()
    merge = 9
    front, rear = anchor_segments(39, forward, merge, int(g.extend.slide_c_to))
    assert (front.max() == 39 and rear.min() == 0) if forward else (front.min() == 0 and rear.max() == 39)
    phi0 = 0.3 * np.sin(np.arange(39) * 0.8)
    body0 = np.array([0.5, -0.2, 0.3])
    d = _Driver(phi0, body0)
    odo = AnchorOdometry(d, g)
    odo.begin()
    # Front-Extend / Front-Anchor: only joints 0..c_to+1 from the front change
    t_from_front = (38 - np.arange(39)) if forward else np.arange(39)
    phi_h = phi0.copy()
    moved_front = t_from_front <= int(g.extend.slide_c_to) + 1
    phi_h[moved_front] += rng.uniform(-0.3, 0.3, moved_front.sum())
    d.stage("front_extend", phi_h)
    d.stage("front_anchor", phi_h)
    body_h = _body_keeping(phi0, body0, phi_h, rear[len(rear) // 2])
    # Back-Extend / Back-Anchor: only joints behind the merge joint change
    phi1 = phi_h.copy()
    moved_back = t_from_front > merge
    phi1[moved_back] = 0.25 * np.cos(np.arange(moved_back.sum()) * 0.9)
    d.stage("back_anchor", phi1)
    expected = _body_keeping(phi_h, body_h, phi1, front[len(front) // 2])
    res = StepResult("ok", forward, 0, {"front_anchor": {"merge": merge}})
    got = odo.finish(res)
    assert got == pytest.approx(expected, abs=1e-9)
    assert d.body_estimate() == pytest.approx(expected, abs=1e-9)
    assert not np.allclose(expected, body0, atol=0.05)          # the body did move


def test_anchor_odometry_of_a_stall_keeps_the_rear_anchor():
    g = GaitConfig()
    phi0 = 0.2 * np.sin(np.arange(39))
    d = _Driver(phi0, (0.0, 0.0, 0.0))
    odo = AnchorOdometry(d, g)
    odo.begin()
    phi1 = phi0.copy()
    phi1[30:] += 0.2                                  # the front moved, never anchored
    d.stage("front_extend", phi1)
    got = odo.finish(StepResult("stalled", True, 0, {}))
    _, rear = anchor_segments(39, True, 0, int(g.extend.slide_c_to))
    assert got == pytest.approx(_body_keeping(phi0, np.zeros(3), phi1, rear[0]), abs=1e-9)
    with pytest.raises(ValueError, match="without begin"):
        odo.finish(StepResult("ok", True, 0, {}))
    with pytest.raises(ValueError, match="outside"):
        anchor_segments(39, True, 39, 20)

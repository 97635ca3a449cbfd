"""One full adaptive concertina step in Bullet (seeded): the robot advances and the motion
estimate from joint angles agrees with the ground truth within tolerance."""
import numpy as np
import pytest

import pybullet  # noqa: F401  (a missing body is a failure, not a skip)

from mhmap.control.driver import Driver
from mhmap.control.odometry import AnchorOdometry
from mhmap.config.gait import GaitConfig
from mhmap.control.step import concertina_step, initial_anchor
from mhmap.geometry.gpac import gpac_frame
from mhmap.geometry.poses import relative
from mhmap.motion.estimate import MotionTracker


@pytest.mark.bullet
def test_one_concertina_step_advances_and_estimate_agrees():
    from sim.bullet_probe import BulletProbe
    from sim.worlds import load_world

    probe = BulletProbe(load_world("straight"), seed=0)
    try:
        d = Driver(probe)
        cfg = GaitConfig()
        assert initial_anchor(d, True, cfg).status == "ok"
        tr, tr_odo = MotionTracker(), MotionTracker()
        tr.rest(d.body_estimate(), d.phi)
        tr_odo.rest(d.body_estimate(), d.phi)
        odo = AnchorOdometry(d, cfg)
        t0 = gpac_frame(d.phi, root_pose=probe.true_body_pose())
        odo.begin()
        res = concertina_step(d, True, cfg)
        est = tr.rest(d.body_estimate(), d.phi)            # the per-tick references
        est_odo = tr_odo.rest(odo.finish(res), d.phi)      # the anchors' hand-over
        true = relative(t0, gpac_frame(d.phi, root_pose=probe.true_body_pose()))
    finally:
        probe.close()
    assert res.stages["front_anchor"]["status"] == "ok"
    assert true[0] > 0.2                                   # advanced along the pipe
    assert abs(est[0] - true[0]) < 0.5 * true[0] + 0.05    # estimate within tolerance of the truth
    # the anchor odometry (the default motion estimate of the Bullet sources) is tighter
    assert np.abs(est_odo - true).max() < 0.05


@pytest.mark.bullet
def test_motion_estimate_survives_the_sweeps_of_the_bullet_source():
    """sim.bullet_source: after the front and back sweeps of the initial rest posture, the next
    step's motion estimate still agrees with the truth (the held half re-seeds the references)."""
    from sim.bullet_source import BulletSource
    from sim.worlds import load_world

    exp = BulletSource(load_world("straight"), seed=0).run(1)
    assert [r.action for r in exp.nodes] == ["0", "0", "f", "0"]
    rec, prev = exp.nodes[2], exp.nodes[1]
    true = relative(prev.truth_gpac_pose, rec.truth_gpac_pose)
    assert true[0] > 0.3                                      # the robot advanced
    assert abs(rec.motion[0] - true[0]) < 0.1                 # forward travel (seed 0: 0.576 vs 0.587 m)
    assert abs(rec.motion[1] - true[1]) < 0.2 and abs(rec.motion[2] - true[2]) < 0.2
    # the odometer reports its own σ with the step (the walk's first free step after the initial
    # anchor: the "first" class), in both sweeps' records
    from mhmap.config import StepSigmaConfig
    for r in exp.nodes[2:]:
        assert r.extra["step_class"] == "first" and r.extra["motion_sigma"] == list(StepSigmaConfig().first)
    assert "motion_sigma" not in exp.nodes[0].extra                  # the start: no step
    # the start the mappers use is the brain's own estimate of node 0's GPAC frame, not the
    # straight body's placement, which the initial anchor has moved
    start = np.asarray(exp.meta["start"])
    assert np.hypot(*(start[:2] - exp.nodes[0].truth_gpac_pose[:2])) < 0.3
    assert np.hypot(*(np.asarray(exp.meta["placed_at"])[:2] - exp.nodes[0].truth_gpac_pose[:2])) > 0.4


@pytest.mark.bullet
def test_a_steered_move_takes_the_commanded_arm_of_a_y(tmp_path):
    """experiments.steer_matrix, one cell: the Bullet body started 0.45 m nearer the Y junction,
    moves steered right (then straight once the head is in the arm), ends with its head at least
    1 m inside the right arm (seed 0: 1.27 m after 3 moves; the whole matrix is in
    experiments/results/steer_matrix.md)."""
    from experiments.runner import Task
    from experiments.steer_matrix import INSIDE, arms, load, locate, trial

    w = load("Y_junction")
    lines, centre = arms(w)
    assert sorted(lines) == ["left", "right"]
    # the harness's arm test: a point 1.5 m along the right arm is in it, the start is in neither
    right = lines["right"]
    far = centre + 1.5 * (right[-1] - centre) / np.hypot(*(right[-1] - centre))
    assert locate(far, lines, w.pipe_width)[0] == "right"
    assert locate(np.asarray(w.start[:2]), lines, w.pipe_width)[0] is None
    row = trial(Task("Y_junction", 0, params={"steer": "right", "shift": 0.45}), tmp_path)
    assert row["arm_reached"] == "right" and row["depth"] >= INSIDE and row["success"]
    assert row["track"][0]["steer"] == "right" and row["moves"] <= 6

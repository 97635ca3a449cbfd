"""One full adaptive concertina step in Bullet (seeded): the robot advances and the motion
estimate from joint angles agrees with the ground truth within tolerance."""
import numpy as np
import pytest

import pybullet  # noqa: F401  (a missing body is a failure, not a skip)

from mhmap.control.driver import Driver
from mhmap.control.params import GaitConfig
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
        tr = MotionTracker()
        tr.rest(d.body_estimate(), d.phi)
        t0 = gpac_frame(d.phi, root_pose=probe.true_body_pose())
        res = concertina_step(d, True, cfg)
        est = tr.rest(d.body_estimate(), d.phi)
        true = relative(t0, gpac_frame(d.phi, root_pose=probe.true_body_pose()))
    finally:
        probe.close()
    assert res.stages["front_anchor"]["status"] == "ok"
    assert true[0] > 0.2                                   # advanced along the pipe
    assert abs(est[0] - true[0]) < 0.5 * true[0] + 0.05    # estimate within tolerance of the truth

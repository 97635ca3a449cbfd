"""The kinematic body goes where the brain's moves send it, and nowhere else."""
import numpy as np
import pytest

from mhmap.body import Body, BodyError, Move
from sim.kinematic_body import KinematicBody


def _walk(moves, world="T_side_junction", seed=0):
    body = KinematicBody(world, seed=seed)
    felt = body.start()
    assert felt.status == "ok" and [n.sweep for n in felt.nodes] == ["front", "back"]
    out = []
    for m in moves:
        out.append(body.move(m))
    return body, out


def test_it_is_a_body_and_has_no_route():
    body = KinematicBody("T_side_junction", seed=0)
    assert isinstance(body, Body)
    assert not any("route" in k or "visited" in k for k in vars(body))


def test_enters_the_side_arm_only_when_commanded():
    # T_side: the junction is at x = 2.19, the arm goes up (+y); the head starts at x = 1.2
    lead = [Move("f", "straight")] * 2
    steered, felt = _walk(lead + [Move("f", "left")] + [Move("f", "straight")] * 4)
    _, head = steered.true_tips()
    assert head[1] > 1.5 and abs(head[0] - 2.19) < 0.3, head
    straight, _ = _walk(lead + [Move("f", "straight")] * 5)
    _, head = straight.true_tips()
    assert abs(head[1]) < 0.2 and head[0] > 3.5, head
    # no arm on the right: "right" takes the straightest
    right, _ = _walk(lead + [Move("f", "right")] + [Move("f", "straight")] * 4)
    np.testing.assert_allclose(right.true_tips()[1], straight.true_tips()[1], atol=0.05)
    assert all(f.status == "ok" and len(f.nodes) == 2 for f in felt)
    assert [n.node for f in felt for n in f.nodes] == list(range(2, 2 + 2 * len(felt)))


def test_stalls_at_a_dead_end_without_sweeping():
    body, felt = _walk([Move("f")] * 8, world="dead_end")
    assert felt[-1].status == "stalled" and felt[-1].nodes == []
    assert felt[0].status == "ok"
    _, head = body.true_tips()
    assert head[0] > 2.6        # the far wall is at x = 3.0


def test_motion_noise_and_sigma_are_reported():
    body = KinematicBody("straight", seed=3, motion_noise=(0.03, 0.01, 0.02))
    body.start()
    f = body.move(Move("f"))
    np.testing.assert_allclose(f.motion_sigma, [0.03, 0.01, 0.02])
    assert f.nodes[0].extra["motion_sigma"] == [0.03, 0.01, 0.02]
    assert f.nodes[0].action == "f" and f.nodes[1].action == "0"
    true_step = np.linalg.norm(f.nodes[0].truth_gpac_pose[:2] - body.world.start[:2])
    assert 0.2 < abs(f.motion[0]) < 0.7 and true_step > 0


def test_state_restores_the_same_future():
    a, _ = _walk([Move("f")] * 3)
    s = a.state()
    b = KinematicBody("T_side_junction", seed=0)
    b.restore(s)
    fa, fb = a.move(Move("f", "left")), b.move(Move("f", "left"))
    for na, nb in zip(fa.nodes, fb.nodes):
        assert na.node == nb.node
        np.testing.assert_array_equal(na.snapshots, nb.snapshots)
        np.testing.assert_array_equal(na.motion, nb.motion)


def test_bad_moves_are_refused():
    with pytest.raises(BodyError, match="direction"):
        Move("x")
    with pytest.raises(BodyError, match="steer"):
        Move("f", "up")
    body = KinematicBody("straight", seed=0)
    with pytest.raises(Exception, match="before start"):
        body.move(Move("f"))


def test_bullet_steer_is_a_head_curl_of_the_side_asked_for():
    """The Bullet body's steer (wiring only, no physics): left curls the head's lead joints
    negative when the head leads (θ_{j+1} = θ_j − φ_j turns left for φ < 0) and positive when
    the tail leads; straight and no steer do not curl."""
    from types import SimpleNamespace
    from sim.bullet_body import BulletBody
    b = SimpleNamespace(steer_bias=0.2)
    assert BulletBody.bias(b, Move("f", "left")) == -0.2 and BulletBody.bias(b, Move("f", "right")) == 0.2
    assert BulletBody.bias(b, Move("b", "left")) == 0.2 and BulletBody.bias(b, Move("b", "right")) == -0.2
    assert BulletBody.bias(b, Move("f", "straight")) == 0.0 == BulletBody.bias(b, Move("b"))


def test_bullet_sweeps_are_named_by_the_half_they_sweep():
    """After a backward move the Bullet body sweeps the tail first: that record is ``back``, as
    the sensing's still half (:func:`anchored_segments`) and the kinematic body read the name
    (it was ``front``, so a stabilized image aligned the moving half)."""
    from mhmap.config import RobotConfig
    from mhmap.control.side import Side
    from mhmap.sensing.posture_image import anchored_segments
    from sim.bullet_body import sweep_halves
    r = RobotConfig()
    assert sweep_halves(True) == (("front", True), ("back", False))
    assert sweep_halves(False) == (("back", False), ("front", True))
    for forward in (True, False):
        for name, half in sweep_halves(forward):
            swept = Side(r.n_joints, half).joints(0, r.n_joints // 2)
            still = anchored_segments(name, r)
            still_mid = 0.5 * (still.start + still.stop - 1)
            # the swept joints and the still points lie on opposite sides of the body frame
            assert (swept.mean() - r.body_index) * (still_mid - r.body_index) < 0, (forward, name)

"""Smoke tests of the Bullet body (sim.bullet_probe): probe interface, PID tracking (Algorithm 1,
section 1.4), the joint error anchoring relies on (section 5.4), compliance (5.9), determinism,
and the placement at the world's start pose."""
import numpy as np
import pytest

from mhmap.config import PIDConfig, RobotConfig
from mhmap.geometry.kinematics import segment_poses
from mhmap.probe import Probe
from sim.bullet_probe import BulletProbe, BulletProbeError, wall_boxes
from sim.worlds import load_world
from sim.worlds.builder import straight_pipe

pytestmark = pytest.mark.bullet

TRACK_TOL = 0.002          # rad: free-space tracking after 2 s (PID dead band is 0.0005)
CONTACT_ERROR = 0.3        # rad: the contact flag of Algorithm 5


def anchor_posture(amplitude, period=10, n=39):
    """The naive sinusoidal anchor posture of eq. 5.1."""
    return amplitude * np.sin(2 * np.pi * np.arange(n) / period)


@pytest.fixture(scope="module")
def wide():
    return straight_pipe(16.0, 3.0)      # walls 1.5 m from the body: free space for these postures


@pytest.fixture(scope="module")
def pipe():
    return load_world("straight")        # 0.4 m pipe


def test_is_a_probe(wide):
    with BulletProbe(wide) as p:
        assert isinstance(p, Probe)
        assert p.n_joints == 39
        assert p.read_angles().shape == (39,)
        with pytest.raises(BulletProbeError, match="39 target angles"):
            p.set_targets(np.zeros(5))
        with pytest.raises(BulletProbeError, match="maximum torques"):
            p.set_targets(np.zeros(39), -1.0)


def test_truth_at_start_is_world_start(pipe):
    with BulletProbe(pipe) as p:
        body = p.true_body_pose()
        np.testing.assert_allclose(body, pipe.start, atol=1e-9)
        expect = segment_poses(np.zeros(39), 0.15, root=20, root_pose=pipe.start)
        np.testing.assert_allclose(p.true_segment_poses(), expect, atol=1e-9)
        np.testing.assert_allclose(p.read_angles(), 0.0, atol=1e-12)


def test_free_space_tracking_and_sign_convention(wide):
    alpha = anchor_posture(0.5)
    with BulletProbe(wide) as p:
        p.set_targets(alpha)
        p.step(200)
        phi = p.read_angles()
        assert np.abs(phi - alpha).max() < TRACK_TOL
        assert p.contact_count() == 0
        # the truth follows the brain's convention θ_{j+1} = θ_j − φ_j
        poses = p.true_segment_poses()
        np.testing.assert_allclose(np.diff(np.unwrap(poses[:, 2])), -phi, atol=1e-6)
        # and Bullet's own link frames agree with it
        links = p.link_frame_poses()
        np.testing.assert_allclose(links[:, :2], poses[:, :2], atol=1e-5)


def test_wall_stops_joints_short(wide, pipe):
    """An anchor posture wider than the pipe cannot be reached: joint error > 0.3 rad (5.4)."""
    alpha = anchor_posture(0.8)
    with BulletProbe(wide) as p:
        p.set_targets(alpha)
        p.step(200)
        free_err = np.abs(p.read_angles() - alpha).max()
    with BulletProbe(pipe) as p:
        p.set_targets(alpha)
        p.step(200)
        err = np.abs(p.read_angles() - alpha)
        assert err.max() > CONTACT_ERROR
        assert p.contact_count() > 0
        # both walls are pressed and nothing passes through them
        rect_y = _rect_y(p)
        assert rect_y.min() > -0.2 - 0.005 and rect_y.max() < 0.2 + 0.005
        assert rect_y.min() < -0.19 and rect_y.max() > 0.19
    assert free_err < TRACK_TOL


def _rect_y(p):
    from mhmap.geometry.kinematics import segment_rectangles
    return segment_rectangles(p.true_segment_poses())[..., 1]


def test_low_torque_joint_yields(wide):
    """Passive compliance through the maximum torque (5.9): the reaction of a fast head swing
    bends low-torque tail joints far more than stiff ones."""
    alpha = np.zeros(39)
    alpha[30] = 1.2
    dev = {}
    for torque in (75.0, 0.05):
        m = np.full(39, 75.0)
        m[:15] = torque
        with BulletProbe(wide) as p:
            p.set_targets(alpha, m)
            p.step(60)
            dev[torque] = np.abs(p.read_angles()[:15]).max()
    assert dev[75.0] < 0.01
    assert dev[0.05] > 10 * dev[75.0]


def test_same_seed_same_commands_same_trajectory(pipe):
    def run():
        with BulletProbe(pipe, seed=3) as p:
            out = []
            for k in range(4):
                p.set_targets(anchor_posture(0.2 * (k + 1)), 75.0 if k % 2 == 0 else 10.0)
                p.step(25)
                out.append(p.read_angles())
            out.append(p.true_segment_poses().ravel())
            return np.concatenate(out)
    a, b = run(), run()
    assert np.array_equal(a, b)


def test_walls_sit_outside_the_free_space(pipe):
    boxes = wall_boxes(pipe)
    # the straight pipe's long walls: centred 0.025 m beyond y = ±0.2
    long = boxes[boxes[:, 3] > 1.0]
    np.testing.assert_allclose(np.sort(np.abs(long[:, 1])), [0.225, 0.225], atol=1e-9)


def test_bad_options_refused(pipe):
    with pytest.raises(BulletProbeError, match="solver"):
        BulletProbe(pipe, solver="magic")
    with pytest.raises(BulletProbeError, match="shape"):
        BulletProbe(pipe, shape="sphere")


def test_wall_boxes_outside_every_builtin_world():
    from shapely.geometry import Point
    from sim.worlds import BUILTIN_WORLDS
    for name in BUILTIN_WORLDS:
        w = load_world(name)
        boxes = wall_boxes(w)
        assert len(boxes) == len(w.wall_segments), name
        inside = [w.free_space.contains(Point(b[0], b[1])) for b in boxes]
        assert not any(inside), f"{name}: a wall box lies in the free space"


def test_explore_writes_run_directory(tmp_path):
    import argparse
    import json
    from mhmap.io.experience import Experience
    from mhmap.io.run_dir import read_trajectory
    from sim.commands.explore import run
    out = tmp_path / "run"
    args = argparse.Namespace(world="T_side_junction", seed=2, out=str(out), hold=0.2, gui=False)
    assert run(args) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "done" and info["world"] == "T_side_junction" and info["seed"] == 2
    assert info["timings"]["real_time_factor"] > 0
    rows = read_trajectory(out / "trajectory.csv")
    assert len(rows) == 1 and rows[0]["action"] == "0" and rows[0]["sweep"] == "front"
    w = load_world("T_side_junction")
    est = [float(rows[0][k]) for k in ("est_x", "est_y", "est_theta")]
    true = [float(rows[0][k]) for k in ("true_x", "true_y", "true_theta")]
    np.testing.assert_allclose(est, w.start, atol=1e-3)      # straight body: GPAC frame = midpoint
    np.testing.assert_allclose(true, est, atol=1e-3)         # held still: truth agrees
    assert json.loads((out / "map.json").read_text())["frame"] == "world"
    exp = Experience.load(out)
    assert len(exp) == 1 and exp.nodes[0].rest_phi.shape == (39,)
    assert (out / "robot.png").stat().st_size > 1000


def test_the_walls_of_a_many_segment_world_stop_a_ray():
    """A generated curved pipe has 92 wall boxes; built into compound bodies of 64 they did not
    collide at all. Every wall box must stop a ray cast at it from the pipe's centreline."""
    import pybullet as pb
    from shapely.geometry import Point
    from sim.worlds.builder import curved_pipe
    w = curved_pipe(seed=2, width=0.5, max_curvature=0.74)
    boxes = wall_boxes(w)
    assert len(boxes) > 64
    probe = BulletProbe(w)
    try:
        hits = 0
        for cx, cy, ang, _, _ in boxes[::7]:
            n = np.array([-np.sin(ang), np.cos(ang)])
            # from 0.2 m inside the wall (towards the free side) through it
            inner = np.array([cx, cy]) + n * 0.2
            if not w.free_space.contains(Point(*inner)):
                n = -n
                inner = np.array([cx, cy]) + n * 0.2
            outer = np.array([cx, cy]) - n * 0.2
            r = pb.rayTest([*inner, 0.1], [*outer, 0.1], physicsClientId=probe._cid)[0]
            hits += r[0] in probe.wall_ids
        assert hits == len(boxes[::7])
    finally:
        probe.close()

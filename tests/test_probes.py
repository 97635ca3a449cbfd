"""Probes (mhmap.explore.probes): a confident swelling beside a straight stretch of the map is an
arm to turn into; at a bend, near a known junction or on the centreline it is not; a probe the
body cannot turn into is given up without making the exploration stuck."""
import numpy as np
import pytest

from mhmap.config import ExploreConfig, MhmapConfig
from mhmap.explore.frontier import Landmark, body_points, hypotheses
from mhmap.explore.probes import feature_landmarks, probe_frontiers, probe_point
from mhmap.io.experience import NodeRecord
from mhmap.sensing.features import Feature
from scipy.spatial import cKDTree

from test_explorer import MAIN, FakeMap, FakeMapper, dead, explorer_at


class SkeletonFakeMap(FakeMap):
    """FakeMap with the skeleton points and junctions the probes read."""

    def __init__(self, polylines, terminals, node_pose=(0.0, 0.0, 0.0), junctions=()):
        super().__init__(polylines, terminals, node_pose)
        self.js = [{"xy": list(j)} for j in junctions]

    def skeleton_points(self):
        return self.P, np.zeros(len(self.P), int)

    def junctions(self):
        return [dict(j) for j in self.js]


CFG = ExploreConfig()
POSE = (-1.5, 0.0, 0.0)          # head at x = 1.425, behind a mouth at x = 2


def feature_at(x, y, pose=POSE):
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = np.array([x - pose[0], y - pose[1]])
    return Landmark("feature", 0, (float(c * d[0] + s * d[1]), float(-s * d[0] + c * d[1])))


def probe_of(m, xy):
    return probe_point(np.asarray(xy, float), m.P, cKDTree(m.P), [np.asarray(j["xy"]) for j in m.js], CFG)


def test_a_swelling_beside_a_straight_pipe_is_a_probe_on_its_side():
    m = SkeletonFakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)])
    assert probe_of(m, (2.0, 0.18)) == pytest.approx((2.0, CFG.probe_reach), abs=1e-6)
    assert probe_of(m, (2.0, -0.15)) == pytest.approx((2.0, -CFG.probe_reach), abs=1e-6)
    # on the centreline the side is unknown: no probe
    assert probe_of(m, (2.0, 0.01)) is None


def test_at_a_bend_a_swelling_outside_the_turn_is_a_probe_and_inside_it_is_not():
    # the body took the left arm of a Y: the right arm's mouth swells outside the turn
    th = np.radians(60.0)
    arm = [(2.0, 0.0), (2.0 + 4.0 * np.cos(th), 4.0 * np.sin(th))]
    bend = SkeletonFakeMap([[(-5.0, 0.0), (2.0, 0.0)], arm], [(-5.0, 0.0), arm[1]])
    p = probe_of(bend, (2.15, -0.15))
    assert p is not None
    c = bend.P[int(np.argmin(np.hypot(*(bend.P - (2.15, -0.15)).T)))]
    assert np.hypot(*(p - c)) == pytest.approx(CFG.probe_reach)
    assert (p - c) @ np.array([1.0, -1.0]) > 0.9 * CFG.probe_reach      # towards the swelling: down and on
    assert probe_of(bend, (1.85, 0.2)) is None              # inside the turn: the turn explains it


def test_no_probe_at_a_known_junction():
    t = SkeletonFakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)], junctions=[(2.3, 0.0)])
    assert probe_of(t, (2.0, 0.18)) is None                 # the arm is known: its terminal is the frontier


def test_the_explorer_steers_into_a_probe_and_closes_it_when_the_arm_is_mapped():
    m = SkeletonFakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)], node_pose=POSE)
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 0.0, POSE), dead(6.0, 0.0, POSE)]
    ex.features.append(feature_at(2.0, 0.18))
    c = ex.choose(hypotheses(ex.mapper))
    assert c.frontier.kind == "probe" and c.frontier.xy == pytest.approx((2.0, 1.0), abs=1e-6)
    assert (c.plan.kind, c.plan.move.direction, c.plan.move.steer) == ("ahead", "f", "left")
    # once the map has the arm, the probe is explained and nothing is left
    mapped = SkeletonFakeMap([MAIN, [(2.0, 0.0), (2.0, 3.0)]], [(-5.0, 0.0), (6.0, 0.0), (2.0, 3.0)],
                             node_pose=POSE, junctions=[(2.0, 0.0)])
    ex.mapper = FakeMapper([(mapped, 1.0)])
    ex.landmarks.append(dead(2.0, 3.0, POSE))
    assert ex.open_frontiers() == []


def test_a_probe_is_turned_into_from_before_its_mouth():
    # the head 0.05 m before the probe's turn: a mapped arm's turn may start there (turn_clearance
    # -0.3 m), a probe's needs the head probe_clearance before it, so the head backs off first
    pose = (2.0 - 0.05 - (1.425 - POSE[0]), 0.0, 0.0)
    m = SkeletonFakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)], node_pose=pose)
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 0.0, pose), dead(6.0, 0.0, pose)]
    ex.features.append(feature_at(2.0, 0.18, pose))
    c = ex.choose(hypotheses(ex.mapper))
    assert c.frontier.kind == "probe"
    assert (c.plan.kind, c.plan.move.direction) == ("clear-head", "b")
    assert CFG.turn_clearance < 0.0 < CFG.probe_clearance


def test_a_probe_given_up_is_probed_and_the_exploration_still_completes():
    m = SkeletonFakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)], node_pose=POSE)
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 0.0, POSE), dead(6.0, 0.0, POSE)]
    ex.features.append(feature_at(2.0, 0.18))
    views = hypotheses(ex.mapper)
    c = ex.choose(views)
    ex._give_up(c.frontier, views)
    assert ex.landmarks[-1].kind == "probed"
    assert ex.step() is None and ex.exit_reason == "complete"
    # the same with a terminal given up is stuck (unchanged)
    ex2 = explorer_at(FakeMapper([(m, 1.0)]))
    ex2.landmarks += [dead(-5.0, 0.0, POSE), Landmark("gave_up", 0, (7.5, 0.0))]
    assert ex2.step() is None and ex2.exit_reason == "stuck"


class Sensed:
    def __init__(self, features):
        self.features = features


def test_feature_landmarks_keep_confident_swellings_in_the_gpac_frame():
    cfg = MhmapConfig()
    rest = np.linspace(-0.2, 0.2, cfg.robot.n_joints)        # a curved body: the frames differ
    rec = NodeRecord(7, "front", "f", rest, rest[None, :], np.zeros((1, 3)), np.zeros(3))
    from mhmap.geometry.kinematics import joint_points
    jp = joint_points(rest, cfg.robot.seg_length, root=cfg.robot.body_index)     # node (body) frame
    feats = [Feature("bloom", jp[30], 1.0, 2.5, 0, 0.0), Feature("arch", jp[10], 0.5, 1.4, 0, 0.0),
             Feature("bend", jp[20], 1.0, 0.9, 0, 0.0)]
    out = feature_landmarks(rec, Sensed(feats), cfg.robot, cfg.gpac, 0.8)
    assert [m.kind for m in out] == ["feature"] and out[0].node == 7
    # the same transform as the body's own joint points in its GPAC frame
    assert np.allclose(out[0].xy, body_points(rest, cfg.robot, cfg.gpac)[30], atol=1e-9)


def test_only_steered_moves_that_get_no_nearer_count_against_a_probe():
    """A steer begins before the mouth: the steered moves that carry the leading tip nearer the
    probe (up to the mouth, and the one that turns it in) do not count towards ``probe_moves``;
    those that leave it as far or farther (the body went on past the mouth) do. Report set
    widths 2051 gave its arm up on the move whose tail had just entered it."""
    m = SkeletonFakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)], node_pose=POSE)
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    from mhmap.body import Move
    # the head 1.9 m from the probe at (2, 1), then nearer at every steered move: none in vain
    ex.steps = [{"steer": "left", "tip_gap": g} for g in (1.9, 1.6, 1.3)]
    assert ex._steered_in_vain(Move("f", "left"), 0.8) == 0
    # past the mouth the gap grows: those moves count, and a straight move never does
    ex.steps += [{"steer": "left", "tip_gap": 0.8}, {"steer": "straight", "tip_gap": 1.0}, {"steer": "left", "tip_gap": 1.2}]
    assert ex._steered_in_vain(Move("f", "left"), 1.5) == 2
    # the leading tip's gap as the most probable map has it: the head (x + 2.925) for a forward move
    view = hypotheses(ex.mapper)[0]
    assert ex._tip_gap("f", (2.0, 1.0), view) == pytest.approx(np.hypot(2.0 - (POSE[0] + 2.925), 1.0), abs=0.05)
    assert ex._tip_gap("b", (2.0, 1.0), view) > ex._tip_gap("f", (2.0, 1.0), view)

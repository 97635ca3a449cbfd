"""The body's shape from joint angles (control.shape, 5.9): pure functions on synthetic postures."""
import numpy as np
import pytest

from mhmap.control.fitting import AnchorCurve
from mhmap.control.shape import (back_corner_joints, bend_joints, corner_centre, corner_runs, follow_target,
                                 front_turn, rear_to_front)
from mhmap.control.side import Side


def _corner_phi(centre_from_tip: int, turn: float = np.pi / 2) -> np.ndarray:
    """A forward body (39 joints, tip = joint 38) with a corner of ``turn`` spread over 6 joints
    centred ``centre_from_tip`` joints from the tip."""
    phi = np.zeros(39)
    j = 38 - centre_from_tip
    phi[j - 3:j + 3] = turn / 6
    return phi


def test_follow_target_moves_the_wall_given_bend_towards_the_rear():
    for forward in (True, False):
        side = Side(39, forward)
        shape = np.zeros(39)
        shape[side.joints(3, 5)] = [0.3, 0.5, 0.3]       # a bend 3..5 joints from the tip
        shape[side.joints(25, 25)] = 0.7                 # beyond `upto`: ignored
        t = follow_target(shape, side, shift=2, upto=20)
        assert np.allclose(t[side.joints(5, 7)], [0.3, 0.5, 0.3])
        assert np.allclose(t[side.joints(0, 4)], 0.0)     # the head extends straight on
        assert np.allclose(np.delete(t, side.joints(5, 7)), 0.0)


def test_follow_target_skips_the_curled_lead():
    side = Side(39, True)
    shape = np.zeros(39)
    shape[side.joints(0, 7)] = 0.4          # a retry's curl
    shape[side.joints(8, 9)] = 0.6          # the bend the walls gave
    t = follow_target(shape, side, shift=2, upto=20, skip=8)
    assert np.allclose(t[side.joints(10, 11)], 0.6)
    assert np.allclose(np.delete(t, side.joints(10, 11)), 0.0)


def test_bend_joints_flags_a_corner_not_anchor_waves():
    """A 90° or 60° corner is a bend, the anchor sines of the gait are not (window 8 segments,
    0.7 rad), away from the body's ends where the windows are cut short."""
    side = Side(39, True)
    assert not bend_joints(np.zeros(39), 8, 0.7).any()
    for turn in (np.pi / 2, np.pi / 3, -np.pi / 2):
        phi = np.zeros(39)
        phi[15:21] = turn / 6
        got = np.nonzero(bend_joints(phi, 8, 0.7))[0]
        assert got.size and got.min() >= 13 and got.max() <= 22 and {16, 17, 18, 19} <= set(got)
    for amp in (0.08, 0.2, 0.25):
        ang, m, _ = side.chain(AnchorCurve((amp,) * 8, 0.7), 0, False, 0.15)
        phi = np.zeros(39)
        side.apply_chain(phi, 0, ang, False)
        assert m == 39 and not bend_joints(phi, 8, 0.7)[6:34].any()
    with pytest.raises(ValueError, match="window"):
        bend_joints(np.zeros(39), 0, 0.7)


def test_corner_runs_keep_only_runs_of_three():
    side = Side(39, True)
    f = np.zeros(39, bool)
    f[[5, 6]] = True            # a 2-joint crest
    f[20:25] = True             # a corner's run
    f[30] = True
    got = corner_runs(f, side)
    assert np.array_equal(np.nonzero(got)[0], np.arange(20, 25))
    assert not corner_runs(np.zeros(39, bool), side).any()


def test_corner_centre_finds_the_corner_from_the_angles():
    side = Side(39, True)
    for c in (12, 17, 20):
        got = corner_centre(_corner_phi(c), side, 8, 0.7, 8, 30)
        assert got is not None and abs(got - c) <= 1.5, (c, got)
    assert corner_centre(np.zeros(39), side, 8, 0.7, 8, 30) is None
    # beyond hi: None; a corner before lo (the head's own curl) is skipped
    assert corner_centre(_corner_phi(20), side, 8, 0.7, 8, 15) is None
    assert corner_centre(_corner_phi(6), side, 8, 0.7, 10, 30) is None
    # the same corner seen from the other end of the body (backward gait)
    back = Side(39, False)
    got = corner_centre(_corner_phi(38 - 17), back, 8, 0.7, 8, 30)
    assert got is not None and abs(got - 17) <= 1.5
    with pytest.raises(ValueError, match="lo"):
        corner_centre(np.zeros(39), side, 8, 0.7, 5, 2)


def test_corner_centre_centred_counts_a_corner_reaching_into_the_front_anchor():
    side = Side(39, True)
    phi = np.zeros(39)
    for k in range(7, 15):               # a corner on joints 7..14 from the front tip
        phi[side.joint(k)] = 0.2
    # the run begins before lo = 10: skipped by default, found by its centre with centred=True
    assert corner_centre(phi, side, 8, 0.7, 10, 35) is None
    c = corner_centre(phi, side, 8, 0.7, 10, 35, centred=True)
    assert c is not None and 10 <= c <= 14
    assert corner_centre(phi, side, 8, 0.7, 10, int(np.ceil(c)) - 1, centred=True) is None   # beyond hi
    assert corner_centre(np.zeros(39), side, 8, 0.7, 10, 35, centred=True) is None


def test_back_corner_joints_finds_the_corner_behind_the_merge():
    side = Side(39, True)
    got = back_corner_joints(_corner_phi(20), side, 9, 8, 0.7)
    t = set(int(x) for x in side.index_from_front[got])
    assert t and {18, 19, 20, 21} <= t and min(t) >= 11 and max(t) <= 38 - 4
    # none in a straight body; a corner next to the merge joint is not kept there
    assert not back_corner_joints(np.zeros(39), side, 9, 8, 0.7).any()
    near = back_corner_joints(_corner_phi(10), side, 9, 8, 0.7)
    assert near.any() and side.index_from_front[near].min() >= 11
    # the same corner seen from the other end (backward gait)
    back = Side(39, False)
    got_b = back_corner_joints(_corner_phi(38 - 20), back, 9, 8, 0.7)
    assert {18, 19, 20, 21} <= set(int(x) for x in back.index_from_front[got_b])
    try:
        back_corner_joints(np.zeros(39), side, 39, 8, 0.7)
    except ValueError as e:
        assert "merge" in str(e)
    else:
        raise AssertionError("back_corner_joints accepted a merge joint outside the body")


def test_front_turn_sums_the_front_joint_angles():
    """A wall-given bend adds up, an end wall's buckle (alternating angles) cancels; counted from
    the front tip in either direction."""
    f, b = Side(39, True), Side(39, False)
    phi = np.zeros(39)
    assert front_turn(phi, f, 9) == 0.0
    bend = phi.copy()
    bend[29:] = 0.11                                 # joints 0..9 from the head: a 1.1 rad turn
    assert abs(front_turn(bend, f, 9) - 1.1) < 1e-9
    assert abs(front_turn(-bend, f, 9) - 1.1) < 1e-9   # either way round
    assert front_turn(bend, b, 9) == 0.0             # backwards the front is the tail: straight
    buckle = phi.copy()
    buckle[29:] = 0.3 * np.array([1, -1] * 5)        # zig-zag against an end wall
    assert front_turn(buckle, f, 9) < 1e-9
    assert abs(front_turn(bend[::-1], b, 9) - 1.1) < 1e-9
    try:
        front_turn(np.zeros(10), f, 9)
    except ValueError as e:
        assert "10 joint angles" in str(e)
    else:
        raise AssertionError("front_turn accepted a wrong-size posture")


def test_rear_to_front_from_the_angles():
    for forward in (True, False):
        side = Side(39, forward)
        assert abs(rear_to_front(np.zeros(39), side, 9, 0.15) - 30 * 0.15) < 1e-9
        # a corner behind the merge joint brings the rear tip closer
        phi = _corner_phi(20) if forward else _corner_phi(38 - 20)
        assert rear_to_front(phi, side, 9, 0.15) < 30 * 0.15 - 0.5
    try:
        rear_to_front(np.zeros(38), Side(39, True), 9, 0.15)
    except ValueError as e:
        assert "38 joint angles" in str(e)
    else:
        raise AssertionError("rear_to_front accepted the wrong number of angles")

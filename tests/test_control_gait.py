"""The gait's logic against a tiny kinematic probe: angles move towards targets at a clamped
rate, and a joint cannot bend beyond ``wall`` rad (a stand-in for the pipe walls)."""
import numpy as np

from mhmap.control.driver import Driver
from mhmap.control.gait import FrontAnchor, FrontExtend, Side
from mhmap.control.params import GaitConfig
from mhmap.control.step import concertina_step, initial_anchor


class FakeProbe:
    def __init__(self, n=39, rate=0.02, wall=0.5):
        self.n_joints = n
        self.phi = np.zeros(n)
        self.alpha = np.zeros(n)
        self.rate, self.wall = rate, wall

    def read_angles(self):
        return self.phi.copy()

    def set_targets(self, alpha, max_torque=None):
        assert np.all(np.isfinite(alpha))
        self.alpha = np.asarray(alpha, float).copy()

    def step(self, n=1):
        for _ in range(n):
            self.phi += np.clip(self.alpha - self.phi, -self.rate, self.rate)
            self.phi = np.clip(self.phi, -self.wall, self.wall)


def test_side_numbering_is_reversible():
    f, b = Side(39, True), Side(39, False)
    assert f.joint(0) == 38 and b.joint(0) == 0
    assert list(f.joints(0, 2)) == [38, 37, 36]
    assert f.front_segment == 39 and b.front_segment == 0


def test_front_anchor_amplitude_search_finds_contact():
    probe = FakeProbe(wall=0.5)
    d = Driver(probe)
    fa = FrontAnchor(d, Side(39, True), GaitConfig(), jerk=False)
    status = d.run(fa, 20000)
    assert status == "ok"
    amp = fa.flags["amplitude"]
    assert 0.02 < amp < 0.6
    # front joints bent, rear untouched
    assert np.max(np.abs(probe.phi[30:])) > 0.1 and np.allclose(probe.phi[:20], 0.0)


def test_too_wide_pipe_fails_bounded():
    probe = FakeProbe(wall=3.0)        # never any joint error: no contact ever
    d = Driver(probe)
    cfg = GaitConfig(amp_limit=0.3, front_retries=1)
    fa = FrontAnchor(d, Side(39, True), cfg, jerk=False)
    assert d.run(fa, 30000) == "anchor_failed"


def test_full_step_runs_and_is_bounded_both_directions():
    for forward in (True, False):
        probe = FakeProbe(wall=0.6)
        d = Driver(probe)
        cfg = GaitConfig()
        assert initial_anchor(d, forward, cfg).status == "ok"
        res = concertina_step(d, forward, cfg)
        assert res.status in ("ok", "stalled", "anchor_failed", "slipped")
        assert res.ticks <= cfg.step_max_ticks + 2 * (cfg.rest_max + 10)
        assert set(res.stages) >= {"front_extend", "front_anchor"}


def test_front_extend_straightens_front_half():
    probe = FakeProbe(wall=1.0)
    probe.phi[:] = probe.alpha[:] = 0.3 * np.sin(np.arange(39))
    d = Driver(probe)
    fe = FrontExtend(d, Side(39, True), GaitConfig())
    d.run(fe, 5000)
    assert fe.done
    assert np.max(np.abs(probe.phi[38 - 15:])) < 0.01        # front straight
    assert np.allclose(probe.phi[:10], 0.3 * np.sin(np.arange(10)), atol=1e-3)   # back still anchored


class StuckFrontProbe(FakeProbe):
    """Joints from ``stuck_from`` up to the head cannot move: a tip held by an obstacle."""

    def __init__(self, stuck_from=30, **kw):
        super().__init__(**kw)
        self.stuck_from = stuck_from

    def step(self, n=1):
        frozen = self.phi[self.stuck_from:].copy()
        super().step(n)
        self.phi[self.stuck_from:] = frozen


def test_front_extend_declares_obstruction_when_the_tip_stops():
    probe = StuckFrontProbe(stuck_from=17, wall=1.0)
    probe.phi[17:] = probe.alpha[17:] = 0.3          # a curled front that cannot straighten
    d = Driver(probe)
    fe = FrontExtend(d, Side(39, True), GaitConfig())
    assert d.run(fe, 5000) == "stalled"
    assert fe.flags["obstructed"]


def test_front_extend_turned_aside_is_not_an_obstruction():
    """A tip that keeps moving (here: the head ends curled, as when a bend turns it) is not an
    obstruction even though it falls well short of the commanded straight extension."""
    probe = FakeProbe(wall=0.25)     # no joint can straighten past ±0.25 rad... but all keep moving
    probe.phi[:] = probe.alpha[:] = 0.0
    probe.phi[30:] = probe.alpha[30:] = 0.8
    probe.wall = 1.0
    d = Driver(probe)
    fe = FrontExtend(d, Side(39, True), GaitConfig(), bias=0.2)
    assert d.run(fe, 5000) == "ok"
    assert not fe.flags["obstructed"] and fe.flags["bias"] == 0.2
    assert np.allclose(probe.phi[31:], 0.2, atol=0.01)          # lead joints curled by the bias


def test_obstructed_step_retries_the_extension_both_ways_then_stalls():
    probe = StuckFrontProbe(stuck_from=17, wall=0.5)
    probe.phi[17:] = probe.alpha[17:] = 0.3          # a curled front held by an obstacle
    d = Driver(probe)
    # (the curled front is a corner to the tail catch-up, tested on its own below: off here)
    cfg = GaitConfig(extend_short_reach=None, catch_up=False)
    res = concertina_step(d, True, cfg)
    retries = res.stages.get("front_extend_retries", {})
    # progressively larger curls on one side, then on the other (all fail against the obstacle)
    assert set(retries) == {f"bias_{s * b:+.2f}" for s in (1, -1) for b in cfg.extend_retry_biases}
    assert res.status in ("stalled", "anchor_failed")
    # default: the front lies curled (a bend), so a short extension is tried last; it fails too
    probe = StuckFrontProbe(stuck_from=17, wall=0.5)
    probe.phi[17:] = probe.alpha[17:] = 0.3
    res = concertina_step(Driver(probe), True, GaitConfig(catch_up=False))
    assert "short" in res.stages["front_extend_retries"] and not res.stages["short"]
    assert res.status == "stalled"


def test_retry_biases_start_on_the_side_the_walls_deflected():
    from mhmap.control.step import retry_biases
    cfg = GaitConfig(extend_retry_biases=(0.2, 0.4, 0.8))
    assert retry_biases(cfg, -0.3) == [-0.2, -0.4, -0.8, 0.2, 0.4, 0.8]
    assert retry_biases(cfg, +0.1) == [0.2, 0.4, 0.8, -0.2, -0.4, -0.8]
    assert retry_biases(cfg, 0.0)[0] > 0


def test_retry_accepted_rules():
    from mhmap.control.step import retry_accepted
    cfg = GaitConfig(extend_retry_move=0.42)
    e_stop = 5.0
    base = {"status": "ok", "obstructed": False, "extension": [5.0, 4.8, 4.8], "tip_moved": 0.5, "lead_err_max": 0.03}
    assert retry_accepted(base, e_stop, cfg)                                   # head turned into free space
    assert not retry_accepted({**base, "tip_moved": 0.3}, e_stop, cfg)        # swung at an end wall
    assert not retry_accepted({**base, "lead_err_max": 1.0}, e_stop, cfg)     # curl squashed by a wall
    assert not retry_accepted({**base, "obstructed": True}, e_stop, cfg)
    assert retry_accepted({**base, "tip_moved": 0.0, "extension": [5.0, 5.2, 5.2]}, e_stop, cfg)  # gained distance
    assert not retry_accepted(base, e_stop, GaitConfig(extend_retry_move=None))   # no turn rule: gain only


def test_curl_joints_cap_the_total_turn():
    d = Driver(FakeProbe())
    cfg = GaitConfig(extend_lead=8, extend_retry_turn=1.6)
    side = Side(39, True)
    assert FrontExtend(d, side, cfg, bias=0.2).curl_joints() == 8
    assert FrontExtend(d, side, cfg, bias=-0.4).curl_joints() == 4
    t = FrontExtend(d, side, cfg, bias=0.8).target()
    assert np.allclose(t[37:], 0.8) and np.allclose(t[:37], 0.0)
    assert FrontExtend(d, side, GaitConfig(), bias=0.8).curl_joints() == 8   # default: whole lead


def test_front_anchor_keep_shape_adds_the_anchor_to_the_measured_front():
    probe = FakeProbe(wall=0.5)
    probe.phi[33:] = probe.alpha[33:] = 0.1          # a front bent by the walls
    d = Driver(probe)
    cfg = GaitConfig()
    fa = FrontAnchor(d, Side(39, True), cfg, jerk=False, keep_shape=True)
    assert d.run(fa, 20000) == "ok"
    k = fa.merge
    amp = fa.flags["amplitude"]
    plain = FrontAnchor(Driver(FakeProbe()), Side(39, True), cfg)._make(k)(amp)[0]
    js = Side(39, True).joints(0, k)
    base = np.zeros(39)
    base[33:] = 0.1
    assert np.allclose(fa.cmd[js], plain[js] + base[js], atol=1e-9)


def test_follow_target_moves_the_wall_given_bend_towards_the_rear():
    from mhmap.control.gait import follow_target
    for forward in (True, False):
        side = Side(39, forward)
        shape = np.zeros(39)
        shape[side.joints(3, 5)] = [0.3, 0.5, 0.3]       # a bend 3..5 joints from the tip
        shape[side.joints(25, 25)] = 0.7                 # beyond `upto`: ignored
        t = follow_target(shape, side, shift=2, upto=20)
        assert np.allclose(t[side.joints(5, 7)], [0.3, 0.5, 0.3])
        assert np.allclose(t[side.joints(0, 4)], 0.0)     # the head extends straight on
        assert np.allclose(np.delete(t, side.joints(5, 7)), 0.0)


def test_shape_following_extension_goes_to_the_followed_shape():
    probe = FakeProbe(wall=0.6)
    d = Driver(probe)
    side = Side(39, True)
    cfg = GaitConfig(extend_follow=True, extend_follow_shift=1)
    shape = np.zeros(39)
    shape[side.joints(4, 6)] = 0.2
    fe = FrontExtend(d, side, cfg, follow=shape)
    assert d.run(fe, 20000) == "ok"
    assert np.allclose(probe.phi[side.joints(5, 7)], 0.2, atol=0.02)
    assert np.allclose(probe.phi[side.joints(0, 3)], 0.0, atol=0.02)


def test_follow_target_skips_the_curled_lead():
    from mhmap.control.gait import follow_target
    side = Side(39, True)
    shape = np.zeros(39)
    shape[side.joints(0, 7)] = 0.4          # a retry's curl
    shape[side.joints(8, 9)] = 0.6          # the bend the walls gave
    t = follow_target(shape, side, shift=2, upto=20, skip=8)
    assert np.allclose(t[side.joints(10, 11)], 0.6)
    assert np.allclose(np.delete(t, side.joints(10, 11)), 0.0)


def _bent_front(n=39, lead=8, bend=0.15):
    phi = np.zeros(n)
    phi[n - lead:] = bend                      # the lead joints turned by the walls
    return phi


def test_hook_anchor_holds_the_wall_given_shape():
    """anchor_bent_hook: a bent front is held as measured, no anchor curve (amplitude 0)."""
    probe = FakeProbe(wall=1.0)
    probe.phi[:] = probe.alpha[:] = _bent_front()
    d = Driver(probe)
    fa = FrontAnchor(d, Side(39, True), GaitConfig(anchor_bent_hook=0.8, anchor_hook_curl=False), jerk=False,
                     keep_shape=True)
    assert d.run(fa, 5000) == "ok"
    assert fa.flags["hook"] and fa.flags["amplitude"] == 0.0
    assert abs(fa.flags["front_turn"] - 8 * 0.15) < 1e-9
    np.testing.assert_allclose(probe.phi, _bent_front(), atol=1e-9)


def test_hook_needs_the_turn_and_a_bent_front():
    probe = FakeProbe(wall=0.5)
    probe.phi[:] = probe.alpha[:] = _bent_front(bend=0.05)       # 0.4 rad < 0.8: ordinary anchor
    d = Driver(probe)
    fa = FrontAnchor(d, Side(39, True), GaitConfig(anchor_bent_hook=0.8, anchor_hook_curl=False), jerk=False,
                     keep_shape=True)
    assert d.run(fa, 20000) == "ok"
    assert "hook" not in fa.flags and fa.flags["amplitude"] > 0.02


def test_skip_anchor_keeps_the_lead_and_moves_the_merge_joint():
    """anchor_bent_skip: the lead keeps its measured shape, the curve goes on the next joints."""
    probe = FakeProbe(wall=0.5)
    probe.phi[:] = probe.alpha[:] = _bent_front()
    d = Driver(probe)
    cfg = GaitConfig(anchor_bent_skip=8, anchor_bent_hook=None)
    fa = FrontAnchor(d, Side(39, True), cfg, jerk=False, keep_shape=True, skip=8)
    assert d.run(fa, 20000) == "ok"
    assert fa.flags["merge"] == cfg.front_merge + 8
    np.testing.assert_allclose(probe.phi[39 - 8:], 0.15, atol=1e-6)       # lead as measured
    assert np.max(np.abs(probe.phi[39 - 8 - 10:39 - 8] )) > 0.05             # the anchor curve behind it


def test_amplitude_margin_is_added_to_the_contact_amplitude():
    amps = []
    for margin in (0.0, 0.03):
        probe = FakeProbe(wall=0.5)
        d = Driver(probe)
        fa = FrontAnchor(d, Side(39, True), GaitConfig(anchor_amp_margin=margin), jerk=False)
        assert d.run(fa, 20000) == "ok"
        amps.append(fa.flags["amplitude"])
    assert abs(amps[1] - amps[0] - 0.03) < 1e-9


class BlockingProbe(FakeProbe):
    """The front half stops moving ``after`` ticks into Front-Extend (a tip obstruction) and is
    released when the stage ends (see ``_block_front_extend``)."""

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.ticks, self.block_at, self.blocked = 0, None, False

    def step(self, n=1):
        for _ in range(n):
            self.ticks += 1
            if self.block_at is not None and self.ticks >= self.block_at:
                self.blocked = True
            keep = self.phi.copy()
            super().step(1)
            if self.blocked:
                self.phi[self.n_joints // 2:] = keep[self.n_joints // 2:]


def _block_front_extend(probe, driver, after):
    def cb(name, status):
        if name == "rest" and probe.block_at is None:
            probe.block_at = probe.ticks + after
        elif name == "front_extend":
            probe.blocked, probe.block_at = False, 10 ** 9     # released; not blocked again
    driver.stage_listeners.append(cb)


def _stepped(after, cfg):
    probe = BlockingProbe(wall=1.0)
    d = Driver(probe)
    assert initial_anchor(d, True, cfg).status == "ok"
    _block_front_extend(probe, d, after)
    return concertina_step(d, True, cfg)


def test_partial_step_anchors_what_was_extended():
    """partial_gain: an extension obstructed after it gained enough anchors instead of stalling."""
    base = GaitConfig(extend_retry_bias=0.0)
    stalled = _stepped(150, base)
    assert stalled.status == "stalled" and stalled.stages["front_extend"]["obstructed"]
    part = _stepped(150, GaitConfig(extend_retry_bias=0.0, partial_gain=0.2, partial_min_turn=None, extend_short_reach=None))
    assert part.status != "stalled" and part.stages["partial"]
    assert part.stages["partial_gain"] >= 0.2 and "front_anchor" in part.stages and "retract" not in part.stages
    # blocked from the start: no gain, still a stall
    early = _stepped(1, GaitConfig(extend_retry_bias=0.0, partial_gain=0.2, partial_min_turn=None, extend_short_reach=None))
    assert early.status == "stalled" and not early.stages["partial"]


def test_smoothed_front_target_cancels_waves_and_keeps_a_bend():
    """extend_smooth: anchor waves average out (a straight front), a bend of the body is kept
    (same total turn, spread over the window), both directions."""
    from mhmap.control.gait import smoothed_front_target
    n = 39
    for forward in (True, False):
        side = Side(n, forward)
        wave = 0.3 * np.sin(np.arange(n) * 2 * np.pi / 4.67)
        t = smoothed_front_target(wave, side, 0.15, 5, 20)
        assert np.max(np.abs(t[side.joints(0, 17)])) < 0.05
        np.testing.assert_allclose(t[side.joints(21, n - 1)], wave[side.joints(21, n - 1)])   # rear kept
        bend = np.zeros(n)
        bend[side.joints(12, 14)] = 0.5
        t = smoothed_front_target(bend, side, 0.15, 5, 20)
        front = t[side.joints(0, 20)]
        assert abs(np.sum(front) - 1.5) < 0.02 and np.max(front) < 0.45
        assert np.max(np.abs(t[side.joints(0, 8)])) < 1e-6            # straight beyond the bend


def _back_anchor_after(cfg, ticks=400):
    """BackAnchor (merge 9) from a posture whose rear joints the walls left bent; returns the
    driver after ``ticks`` ticks (the first back period's search is under way)."""
    from mhmap.control.gait import BackAnchor
    probe = FakeProbe(wall=0.5)
    probe.phi[:10] = 0.3                 # tail joints 0..9: bent, as Back-Extend left them
    probe.alpha = probe.phi.copy()
    d = Driver(probe)
    ba = BackAnchor(d, Side(39, True), cfg, merge=9, front_angle=0.0)
    for _ in range(ticks):
        d.tick(ba)
    return d


def test_back_anchor_keeps_the_tail_compliant_when_asked():
    cfg = GaitConfig(back_keep_tail=False)
    # off: the tail behind the first period is commanded straight at the high torque
    d = _back_anchor_after(cfg)
    assert np.allclose(d.alpha[:10], 0.0) and np.allclose(d.torque[:10], cfg.torque_high)
    # back_keep_tail (the default): it keeps the measured (wall-given) shape, compliant
    keep = GaitConfig()
    assert keep.back_keep_tail
    d = _back_anchor_after(keep)
    assert np.allclose(d.alpha[:10], 0.3) and np.allclose(d.torque[:10], keep.torque_compliant)
    # the joints of the period being formed run at the high torque in both cases
    assert np.allclose(d.torque[29], keep.torque_high) and np.max(np.abs(d.alpha[20:30])) > 0.01


class HeldJointProbe(FakeProbe):
    """One front joint is held at ``held`` rad by the walls (it cannot straighten)."""

    def __init__(self, joint, held, **k):
        super().__init__(**k)
        self.joint, self.held = joint, held
        self.phi[joint] = held

    def step(self, n=1):
        super().step(n)
        self.phi[self.joint] = self.held


def test_relative_contact_error_ignores_a_joint_the_walls_held_before_the_search():
    amps = {}
    for rel, probe in ((False, HeldJointProbe(joint=36, held=0.4, wall=0.5)),
                       (True, HeldJointProbe(joint=36, held=0.4, wall=0.5)), ("free", FakeProbe(wall=0.5))):
        d = Driver(probe)
        fa = FrontAnchor(d, Side(39, True), GaitConfig(anchor_rel_error=rel is True, anchor_narrow_margin=None),
                         jerk=False)
        assert d.run(fa, 20000) == "ok"
        amps[rel] = fa.flags["amplitude"]
    # raw error: the held joint's 0.4 rad flags "contact" before any amplitude -> no anchor
    assert amps[False] == 0.0
    # relative: the search goes on until the anchor curve meets the walls, as with no held joint
    assert amps["free"] > 0.04 and amps[True] == amps["free"]


def test_over_threshold_anchor_takes_the_smallest_amplitude_that_flagged_contact():
    amps = {}
    for over in (False, True):
        probe = FakeProbe(wall=0.5)
        d = Driver(probe)
        fa = FrontAnchor(d, Side(39, True), GaitConfig(anchor_over_threshold=over, anchor_narrow_margin=None),
                         jerk=False)
        assert d.run(fa, 20000) == "ok"
        amps[over] = (fa.flags["amplitude"], fa.last_a_max)
        if over:
            # the posture really is at that amplitude: some anchor joint is over the threshold
            anchor = Side(39, True).joints(0, fa.merge)
            assert np.max(np.abs(probe.phi[anchor] - d.alpha[anchor])) > 0.3 - 1e-9
    a_min, a_max = amps[False]
    assert amps[True][0] == a_max and a_min < a_max <= a_min + 0.04


def test_narrow_margin_only_below_its_contact_amplitude():
    def amp(wall, cfg):
        probe = FakeProbe(wall=wall)
        d = Driver(probe)
        fa = FrontAnchor(d, Side(39, True), cfg, jerk=False)
        assert d.run(fa, 20000) == "ok"
        return fa.flags["amplitude"]
    plain = {w: amp(w, GaitConfig(anchor_narrow_margin=None)) for w in (0.5, 1.0)}
    assert plain[0.5] < plain[1.0]                     # the stiffer wall limit gives contact earlier
    below = 0.5 * (plain[0.5] + plain[1.0])
    cfg = GaitConfig(anchor_narrow_margin=(below, 0.02))
    assert abs(amp(0.5, cfg) - (plain[0.5] + 0.02)) < 1e-9    # narrow: margin added
    assert amp(1.0, cfg) == plain[1.0]                          # wide: unchanged


def test_front_turn_sums_the_front_joint_angles():
    """front_turn: a wall-given bend adds up, an end wall's buckle (alternating angles) cancels;
    counted from the front tip in either direction."""
    from mhmap.control.step import front_turn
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


def test_partial_allowed_needs_the_gain_and_with_min_turn_a_turned_front():
    from mhmap.control.step import partial_allowed
    assert not partial_allowed(0.5, 2.0, GaitConfig(partial_gain=None))      # partial step off
    cfg = GaitConfig(partial_gain=0.1, partial_min_turn=None)
    assert partial_allowed(0.29, 0.17, cfg) and not partial_allowed(0.05, 2.0, cfg)
    cfg = GaitConfig(partial_gain=0.1, partial_min_turn=0.4)
    # the Bullet figures: dead end's wall 0.29 m / 0.17 rad (refused), L bend 0.31 m / 1.10 rad
    assert not partial_allowed(0.29, 0.17, cfg)
    assert partial_allowed(0.31, 1.10, cfg)
    assert not partial_allowed(0.05, 1.10, cfg)


def test_partial_step_refused_when_the_front_did_not_turn():
    """partial_min_turn: the same obstructed extension anchors when its front turned at least the
    minimum and stalls (retracts) when it turned less."""
    part = _stepped(150, GaitConfig(extend_retry_bias=0.0, partial_gain=0.2, partial_min_turn=None, extend_short_reach=None))
    turn = part.stages["partial_turn"]
    assert part.stages["partial"] and turn > 0.0
    ok = _stepped(150, GaitConfig(extend_retry_bias=0.0, partial_gain=0.2, partial_min_turn=0.9 * turn, extend_short_reach=None))
    assert ok.stages["partial"] and ok.status != "stalled"
    no = _stepped(150, GaitConfig(extend_retry_bias=0.0, partial_gain=0.2, partial_min_turn=1.1 * turn, extend_short_reach=None))
    assert no.status == "stalled" and not no.stages["partial"] and "retract" in no.stages
    assert abs(no.stages["partial_turn"] - turn) < 1e-9


def test_bend_joints_flags_a_corner_not_anchor_waves():
    """bend_joints: a 90° or 60° corner is a bend, the anchor sines of the gait are not (window 8
    segments, 0.7 rad), away from the body's ends where the windows are cut short."""
    from mhmap.control.fitting import AnchorCurve
    from mhmap.control.gait import bend_joints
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
    try:
        bend_joints(np.zeros(39), 0, 0.7)
    except ValueError as e:
        assert "window" in str(e)
    else:
        raise AssertionError("bend_joints accepted a zero window")


def test_bend_keeping_extension_keeps_the_corner_and_straightens_the_rest():
    """extend_bend_turn: Front-Extend keeps the measured angles of the joints in a bend (behind the
    lead) at the given torque and straightens the other front joints."""
    probe = FakeProbe(wall=1.0)
    phi = np.zeros(39)
    phi[23:29] = (np.pi / 2) / 6            # a corner 10-15 joints from the head
    phi[34:] = 0.3                          # a curled head
    probe.phi[:] = probe.alpha[:] = phi
    d = Driver(probe)
    fe = FrontExtend(d, Side(39, True), GaitConfig(extend_bend_turn=0.7, extend_bend_torque=5.0))
    d.run(fe, 5000)
    assert fe.flags["bend_kept"] > 0
    np.testing.assert_allclose(probe.phi[24:28], phi[24:28], atol=0.03)       # corner kept
    assert np.max(np.abs(probe.phi[31:])) < 0.03                              # lead straightened
    assert np.isclose(fe.trq[25], 5.0)
    plain = FakeProbe(wall=1.0)
    plain.phi[:] = plain.alpha[:] = phi
    d2 = Driver(plain)
    d2.run(FrontExtend(d2, Side(39, True), GaitConfig()), 5000)
    assert np.max(np.abs(plain.phi[20:])) < 0.03                              # default: all straight


def test_short_extension_straightens_only_up_to_its_reach():
    """FrontExtend(reach=12): the joints up to ~12 from the tip straighten, the corner behind
    them keeps its angles (extend_short_reach)."""
    probe = FakeProbe(wall=1.0)
    phi = np.zeros(39)
    phi[20:26] = (np.pi / 2) / 6            # a corner 13-18 joints from the head
    phi[30:] = 0.2 * np.array([1, -1] * 4 + [1])   # an anchor wave ahead of it
    probe.phi[:] = probe.alpha[:] = phi
    d = Driver(probe)
    fe = FrontExtend(d, Side(39, True), GaitConfig(), reach=12)
    assert d.run(fe, 5000) == "ok"
    assert np.max(np.abs(probe.phi[30:])) < 0.03                              # ahead: straight
    np.testing.assert_allclose(probe.phi[20:23], phi[20:23], atol=0.01)       # corner kept (sigmoid tail)
    full = FakeProbe(wall=1.0)
    full.phi[:] = full.alpha[:] = phi
    d2 = Driver(full)
    d2.run(FrontExtend(d2, Side(39, True), GaitConfig()), 5000)
    assert np.max(np.abs(full.phi[21:])) < 0.02                               # default reach 20: all


def test_short_extension_accepted_only_when_it_gained_unobstructed():
    from mhmap.control.step import short_accepted
    cfg = GaitConfig(extend_retry_gain=0.15)
    good = {"status": "ok", "obstructed": False, "extension": [3.44, 3.82, 4.42]}      # L_left step 9
    assert short_accepted(good, cfg)
    assert not short_accepted({**good, "obstructed": True}, cfg)
    assert not short_accepted({**good, "extension": [4.435, 4.435, 4.593]}, cfg)     # dead end wall
    assert not short_accepted({**good, "extension": [3.97, 3.90, 3.95]}, cfg)        # went back
    assert not short_accepted({**good, "status": "stalled"}, cfg)


def test_short_extension_rest_rule_is_a_partial_step_of_a_bent_front():
    from mhmap.control.step import short_accepted
    cfg = GaitConfig(extend_short_accept="rest", partial_gain=0.1)
    r = {"status": "ok", "obstructed": True, "extension": [4.71, 4.709, 5.186]}          # L_left step 2
    assert short_accepted(r, cfg, e_rest=4.395) and not short_accepted(r, cfg, e_rest=4.65)
    for bad, msg in ((GaitConfig(extend_short_accept="rest"), "e_rest"), (GaitConfig(extend_short_accept="x"), "'gain' or 'rest'")):
        try:
            short_accepted(r, bad)
        except ValueError as e:
            assert msg in str(e)
        else:
            raise AssertionError("short_accepted accepted a bad configuration")


def _corner_phi(centre_from_tip: int, turn: float = np.pi / 2) -> np.ndarray:
    """A forward body (39 joints, tip = joint 38) with a corner of ``turn`` spread over 6 joints
    centred ``centre_from_tip`` joints from the tip."""
    phi = np.zeros(39)
    j = 38 - centre_from_tip
    phi[j - 3:j + 3] = turn / 6
    return phi


def test_corner_runs_keep_only_runs_of_three():
    from mhmap.control.gait import corner_runs
    side = Side(39, True)
    f = np.zeros(39, bool)
    f[[5, 6]] = True            # a 2-joint crest
    f[20:25] = True             # a corner's run
    f[30] = True
    got = corner_runs(f, side)
    assert np.array_equal(np.nonzero(got)[0], np.arange(20, 25))
    assert not corner_runs(np.zeros(39, bool), side).any()


def test_corner_centre_finds_the_corner_from_the_angles():
    from mhmap.control.gait import corner_centre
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
    try:
        corner_centre(np.zeros(39), side, 8, 0.7, 5, 2)
    except ValueError as e:
        assert "lo" in str(e)
    else:
        raise AssertionError("corner_centre accepted hi < lo")


def test_corner_reach_stops_the_slide_before_the_corner():
    from mhmap.control.step import corner_reach
    side = Side(39, True)
    cfg = GaitConfig(extend_corner_turn=0.7)
    assert corner_reach(_corner_phi(17), side, GaitConfig()) is None          # off by default
    r = corner_reach(_corner_phi(17), side, cfg)
    assert r is not None and 13.0 <= r <= 16.0
    assert corner_reach(np.zeros(39), side, cfg) is None                       # straight pipe
    assert corner_reach(_corner_phi(30), side, cfg) is None                    # corner far behind
    # a corner whose run begins before extend_corner_min is skipped like the head's own curl
    assert corner_reach(_corner_phi(12), side, cfg) is None
    r = corner_reach(_corner_phi(15), side, cfg)
    assert r is not None and r >= float(cfg.extend_corner_min)


def test_back_extend_keeps_the_corner_with_back_bend_turn():
    """back_bend_turn: Back-Extend keeps the measured corner angles behind the merge joint and
    straightens the other back joints; off by default (everything behind the merge to 0)."""
    from mhmap.control.gait import BackExtend
    phi = _corner_phi(20)
    phi[2:8] = 0.25                          # a wave-ish bend near the tail end, not a corner run
    for cfg, kept in ((GaitConfig(back_bend_turn=0.7), True), (GaitConfig(), False)):
        probe = FakeProbe(wall=2.0)
        probe.phi[:] = probe.alpha[:] = phi
        d = Driver(probe)
        be = BackExtend(d, Side(39, True), cfg, merge=9, front_angle=0.0)
        d.run(be, 20000)
        if kept:
            assert be.flags["back_kept"] > 0
            np.testing.assert_allclose(probe.phi[17:20], phi[17:20], atol=0.03)
            assert np.max(np.abs(probe.phi[:4])) < 0.03          # the tail end straightened
        else:
            assert "back_kept" not in be.flags and not be.kept.any()
            assert np.max(np.abs(probe.phi[:28])) < 0.03


def test_weak_contact_ratio_compares_front_and_back_amplitudes():
    from mhmap.control.step import weak_contact_ratio
    assert weak_contact_ratio({"amplitude": 0.05}, [0.2, 0.1]) == 0.25
    assert weak_contact_ratio({"amplitude": 0.2}, [0.2, 0.19]) == 1.0
    # undefined: a hook anchor's amplitude is a curl in rad; no back period with an amplitude
    assert weak_contact_ratio({"amplitude": 0.05, "hook": True}, [0.2]) is None
    assert weak_contact_ratio({"amplitude": 0.05}, [0.0, 0.0]) is None
    assert weak_contact_ratio({"amplitude": 0.05}, None) is None
    assert weak_contact_ratio({}, [0.2]) is None


def test_weak_front_anchor_flags_the_step_slipped():
    """The same kinematic step is "ok" at the default ratio (front and back anchors meet the
    same walls) and "slipped" when the threshold lies above the ratio it logged."""
    results = []
    for ratio in (GaitConfig().slip_weak_anchor, 5.0):
        probe = FakeProbe(wall=0.6)
        d = Driver(probe)
        cfg = GaitConfig(slip_weak_anchor=ratio)
        assert initial_anchor(d, True, cfg).status == "ok"
        results.append(concertina_step(d, True, cfg))
    ok, flagged = results
    r = ok.stages["front_anchor_weak_ratio"]
    assert r is not None and r >= GaitConfig().slip_weak_anchor
    assert ok.status == "ok"
    assert flagged.stages["front_anchor_weak_ratio"] == r and r < 5.0
    assert flagged.status == "slipped"


def test_period_start_amp_only_before_the_corner():
    from mhmap.control.gait import period_start_amp
    assert period_start_amp(9, 0.1, 20.5) == 0.1          # first joint in front of the corner
    assert period_start_amp(21, 0.1, 20.5) == 0.0         # behind it
    assert period_start_amp(9, 0.1, None) == 0.0          # no corner given
    assert period_start_amp(9, 0.0, 20.5) == 0.0
    try:
        period_start_amp(9, -0.1, 20.5)
    except ValueError as e:
        assert "min_amp" in str(e)
    else:
        raise AssertionError("period_start_amp accepted a negative amplitude")


def test_back_anchor_min_amp_forces_the_periods_before_the_corner():
    """A BackAnchor period whose search flags contact at once (a joint the walls hold) keeps 0 m;
    with min_amp it starts there, and only the periods before ``min_amp_before``."""
    from mhmap.control.gait import BackAnchor
    out = {}
    for m, before in ((0.0, 14), (0.12, 14), (0.12, 9)):
        probe = HeldJointProbe(joint=27, held=0.45, wall=0.5)     # 11 joints from the tip
        d = Driver(probe)
        ba = BackAnchor(d, Side(39, True), GaitConfig(), merge=9, front_angle=0.0, min_amp=m, min_amp_before=before)
        assert d.run(ba, 60000) == "ok"
        out[(m, before)] = ba.amps
    assert out[(0.0, 14)][0] == 0.0 and out[(0.12, 14)][0] >= 0.12
    # the first period starts at the merge joint (9): not before 9, so not forced
    assert out[(0.12, 9)] == out[(0.0, 14)]


def test_catch_up_corner_needs_a_corner_behind_the_front_anchor():
    from mhmap.control.step import catch_up_corner
    side = Side(39, True)
    cfg = GaitConfig()
    got = catch_up_corner(_corner_phi(20), side, cfg)
    assert got is not None and abs(got - 20) <= 1.5
    assert catch_up_corner(np.zeros(39), side, cfg) is None          # straight at an end wall
    assert catch_up_corner(_corner_phi(5), side, cfg) is None        # the head's own curl
    assert catch_up_corner(None, side, cfg) is None
    back = Side(39, False)
    got = catch_up_corner(_corner_phi(38 - 20), back, cfg)
    assert got is not None and abs(got - 20) <= 1.5


def test_rear_to_front_from_the_angles():
    from mhmap.control.step import rear_to_front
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


class CornerBlockingProbe(BlockingProbe):
    """BlockingProbe whose joints ``corner`` the walls hold at ``angle`` each (a body round a
    corner), or none."""

    def __init__(self, corner, angle, **k):
        super().__init__(**k)
        self.corner, self.angle = np.asarray(corner, int), angle
        self.phi[self.corner] = angle

    def step(self, n=1):
        for _ in range(n):
            super().step(1)
            self.phi[self.corner] = self.angle


def _caught_up(cfg, corner):
    probe = CornerBlockingProbe(corner, np.pi / 12, wall=1.0)
    d = Driver(probe)
    assert initial_anchor(d, True, cfg).status == "ok"
    _block_front_extend(probe, d, 1)
    return concertina_step(d, True, cfg)


def test_catch_up_runs_the_back_half_only_round_a_corner():
    """catch_up: an obstructed extension with the body round a corner (joints 15..20, 18..23
    from the tip) runs Front-Anchor, Back-Extend, Back-Anchor instead of retracting and ending;
    a straight body (an end wall) still only stalls; with catch_up off, a plain stall."""
    base = dict(extend_retry_bias=0.0, partial_gain=None, extend_short_reach=None)
    corner = np.arange(15, 21)
    off = _caught_up(GaitConfig(catch_up=False, **base), corner)
    assert off.status == "stalled" and "catch_up" not in off.stages and "back_anchor" not in off.stages
    on = _caught_up(GaitConfig(catch_up=True, **base), corner)
    cu = on.stages["catch_up"]
    assert abs(cu["corner"] - 20.5) <= 1.5
    for s in ("retract", "front_anchor", "back_extend", "back_anchor"):
        assert s in on.stages, s
    d0, d1 = cu["rear_to_front"]
    assert on.status == ("ok" if d0 - d1 >= GaitConfig().catch_up_gain else "stalled")
    straight = _caught_up(GaitConfig(catch_up=True, **base), np.array([], int))
    assert straight.status == "stalled" and "catch_up" not in straight.stages
    assert "back_anchor" not in straight.stages


def test_back_corner_joints_finds_the_corner_behind_the_merge():
    from mhmap.control.gait import back_corner_joints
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


class HeldJointsProbe(FakeProbe):
    """Joints the walls hold at fixed angles (a corner the body lies round)."""

    def __init__(self, held: dict, **k):
        super().__init__(**k)
        self.held = dict(held)
        for j, a in self.held.items():
            self.phi[j] = a

    def step(self, n=1):
        super().step(n)
        for j, a in self.held.items():
            self.phi[j] = a


def test_back_anchor_corner_splice_adds_the_measured_corner_to_the_curve():
    """back_corner_turn: the corner the walls hold (3 joints at 0.5 rad, 20-22 from the tip, as
    Back-Extend left it) is added to the back curve (splice, 5.8) on the corner joints only; off
    by default (the curve alone, straight through the corner)."""
    from mhmap.control.gait import BackAnchor
    side = Side(39, True)
    held = {38 - t: 0.5 for t in (20, 21, 22)}
    made = {}
    for turn in (None, 0.7):
        probe = HeldJointsProbe(held, wall=0.55)
        probe.alpha = probe.phi.copy()
        d = Driver(probe)
        ba = BackAnchor(d, side, GaitConfig(back_corner_turn=turn), merge=9, front_angle=0.0)
        for _ in range(5):                 # run() has read the posture Back-Extend left
            d.tick(ba)
        ba.amps = [0.09, 0.11]             # two periods formed; the third lies over the corner
        made[turn] = (ba._make(ba.amps)(0.04)[0], ba)
    diff = made[0.7][0] - made[None][0]
    corner = [38 - t for t in (20, 21, 22)]
    np.testing.assert_allclose(diff[corner], 0.5, atol=1e-9)
    rest = np.setdiff1d(np.arange(39), corner)
    np.testing.assert_allclose(diff[rest], 0.0, atol=1e-9)
    assert set(made[0.7][1].flags["back_corner"]) >= {20, 21, 22}
    assert "back_corner" not in made[None][1].flags


def test_corner_centre_centred_counts_a_corner_reaching_into_the_front_anchor():
    from mhmap.control.gait import corner_centre
    side = Side(39, True)
    phi = np.zeros(39)
    for k in range(7, 15):               # a corner on joints 7..14 from the front tip
        phi[side.joint(k)] = 0.2
    # the run begins before lo = 10: skipped by default, found by its centre with centred=True
    assert corner_centre(phi, side, 8, 0.7, 10, 35) is None
    c = corner_centre(phi, side, 8, 0.7, 10, 35, centred=True)
    assert c is not None and 10 <= c <= 14
    assert corner_centre(phi, side, 8, 0.7, 10, int(np.ceil(c)) - 1, centred=True) is None   # beyond hi
    # a straight body has no corner either way
    assert corner_centre(np.zeros(39), side, 8, 0.7, 10, 35, centred=True) is None

"""The recoveries of an obstructed Front-Extend and the endings of a stalled step
(control.recovery), one class at a time against a scripted step, then whole steps on kinematic
probes; and the slip signs (control.slip)."""
from types import SimpleNamespace

import numpy as np
import pytest

from mhmap.config import RobotConfig
from mhmap.control.driver import Driver
from mhmap.config.gait import GaitConfig
from mhmap.control.recovery import (ENDINGS, RECOVERIES, CatchUp, CurlRetries, PartialStep, Retreat, ShortExtension,
                                    StraightRetry, catch_up_corner, partial_allowed, retry_accepted, retry_biases,
                                    short_accepted)
from mhmap.control.side import Side
from mhmap.control.slip import weak_contact_ratio
from mhmap.control.step import concertina_step, initial_anchor
from mhmap.control.testing import BlockingProbe, FakeProbe, block_front_extend
from mhmap.control.testing import gait_with as gait


def _corner_phi(centre_from_tip: int, turn: float = np.pi / 2) -> np.ndarray:
    phi = np.zeros(39)
    j = 38 - centre_from_tip
    phi[j - 3:j + 3] = turn / 6
    return phi


class ScriptedStep:
    """Stands in for control.step.Step: Front-Extend retries answer from ``results`` (status,
    stage log) in order, stages are recorded by name, ``on_back_half`` may change the posture."""

    def __init__(self, cfg=GaitConfig(), results=(), follow=None, phi=None, first=None, on_back_half=None):
        self.cfg, self.side = cfg, Side(39, True)
        self.d = SimpleNamespace(phi=np.zeros(39) if phi is None else np.asarray(phi, float),
                                 robot=RobotConfig(), front_shape="kept", alpha=np.zeros(39), torque=np.zeros(39))
        self.log, self.follow, self.results, self.calls = {}, follow, list(results), []
        self.first = first or {"extension": [4.0, 4.1, 4.6], "lead_err_sum": -0.1}
        self.rest_phi, self.rest_cmd = self.d.phi.copy(), np.zeros(39)
        self.accepted_bias, self.partial, self.short = 0.0, False, False
        self.on_back_half = on_back_half

    def retry(self, key, **kw):
        self.calls.append((key, kw))
        st, r = self.results.pop(0)
        return st, dict(r, status=st)

    def out_of_time(self):
        return False

    def run(self, stage, budget=None, log=None):
        self.calls.append((stage.name, {}))
        return "ok"

    def rest(self):
        self.calls.append(("rest", {}))
        return "ok"

    def front_anchor(self, keep_shape):
        self.calls.append(("front_anchor", {"keep_shape": keep_shape}))
        return SimpleNamespace(merge=9, front_angle=0.0), "ok"

    def back_half(self, fa, min_amp=0.0, min_amp_before=None):
        self.calls.append(("back_half", {"min_amp": min_amp, "before": min_amp_before}))
        if self.on_back_half:
            self.d.phi = self.on_back_half(self.d.phi)
        return "ok"


OK = {"obstructed": False, "extension": [4.1, 4.4, 4.6], "tip_moved": 0.1, "lead_err_max": 0.5}
STUCK = {"obstructed": True, "extension": [4.1, 4.1, 4.6], "tip_moved": 0.0, "lead_err_max": 0.5}


def test_the_order_of_the_recoveries_and_endings():
    assert [r.name for r in RECOVERIES] == ["straight", "curl", "partial", "short"]
    assert [e.name for e in ENDINGS] == ["catch_up", "retreat"]


def test_straight_retry_only_for_a_followed_shape_and_drops_it_when_it_gets_through():
    s = ScriptedStep()
    assert not StraightRetry().attempt(s) and not s.calls
    s = ScriptedStep(follow=np.ones(39), results=[("ok", OK)])
    assert StraightRetry().attempt(s) and s.follow is None and s.calls == [("straight", {})]
    s = ScriptedStep(follow=np.ones(39), results=[("stalled", STUCK)])
    assert not StraightRetry().attempt(s) and s.follow is not None


def test_curl_retries_both_sides_until_one_is_accepted():
    cfg = gait(recovery=dict(curl_biases=(0.2, 0.4)))
    s = ScriptedStep(cfg, results=[("stalled", STUCK), ("ok", OK)])       # the 2nd one gains 0.3 m
    assert CurlRetries().attempt(s) and s.accepted_bias == -0.4
    assert [k for k, _ in s.calls] == ["bias_-0.20", "bias_-0.40"]        # the deflected side first
    # an unobstructed retry that gained nothing and did not turn is no recovery
    s = ScriptedStep(cfg, results=[("ok", {**OK, "extension": [4.1, 4.1, 4.6]})] * 4)
    assert not CurlRetries().attempt(s) and len(s.calls) == 4 and s.accepted_bias == 0.0
    s = ScriptedStep(gait(recovery=dict(curl_biases=())))
    assert not CurlRetries().attempt(s) and not s.calls


def test_curl_retries_curl_the_followed_shape_with_curl_on_follow():
    shape = np.ones(39)
    for on, expect in ((True, shape), (False, None)):
        s = ScriptedStep(gait(recovery=dict(curl_on_follow=on)), results=[("ok", OK)], follow=shape)
        assert CurlRetries().attempt(s)
        assert s.calls[0][1]["follow"] is expect


def test_retry_biases_start_on_the_side_the_walls_deflected():
    cfg = gait(recovery=dict(curl_biases=(0.2, 0.4, 0.8)))
    assert retry_biases(cfg, -0.3) == [-0.2, -0.4, -0.8, 0.2, 0.4, 0.8]
    assert retry_biases(cfg, +0.1) == [0.2, 0.4, 0.8, -0.2, -0.4, -0.8]
    assert retry_biases(cfg, 0.0)[0] > 0


def test_retry_accepted_rules():
    cfg = GaitConfig()
    e_stop = 5.0
    base = {"status": "ok", "obstructed": False, "extension": [5.0, 4.8, 4.8], "tip_moved": 0.5, "lead_err_max": 0.03}
    assert retry_accepted(base, e_stop, cfg)                                   # head turned into free space
    assert not retry_accepted({**base, "tip_moved": 0.3}, e_stop, cfg)        # swung at an end wall
    assert not retry_accepted({**base, "lead_err_max": 1.0}, e_stop, cfg)     # curl squashed by a wall
    assert not retry_accepted({**base, "lead_err_max": 0.2}, e_stop, gait(recovery=dict(curl_shape_err=0.1)))
    assert not retry_accepted({**base, "obstructed": True}, e_stop, cfg)
    assert retry_accepted({**base, "tip_moved": 0.0, "extension": [5.0, 5.2, 5.2]}, e_stop, cfg)  # gained distance
    assert not retry_accepted({**base, "tip_moved": 0.0, "extension": [5.0, 5.2, 5.2]}, e_stop,
                              gait(recovery=dict(curl_gain=0.3)))
    assert not retry_accepted(base, e_stop, gait(recovery=dict(curl_move=None)))   # no turn rule: gain only


def test_partial_allowed_needs_the_gain_and_with_min_turn_a_turned_front():
    assert not partial_allowed(0.5, 2.0, gait(recovery=dict(partial_gain=None)))      # partial step off
    cfg = gait(recovery=dict(partial_gain=0.1, partial_min_turn=None))
    assert partial_allowed(0.29, 0.17, cfg) and not partial_allowed(0.05, 2.0, cfg)
    cfg = gait(recovery=dict(partial_gain=0.1, partial_min_turn=0.4))
    # the Bullet figures: dead end's wall 0.29 m / 0.17 rad (refused), L bend 0.31 m / 1.10 rad
    assert not partial_allowed(0.29, 0.17, cfg)
    assert partial_allowed(0.31, 1.10, cfg)
    assert not partial_allowed(0.05, 1.10, cfg)


def test_partial_step_logs_its_gain_and_turn():
    straight = ScriptedStep(first={"extension": [5.0, 5.0, 5.5]})       # zeros: tip 5.85 m from the rear
    assert not PartialStep().attempt(straight)                          # gained, but not turned
    assert straight.log["partial_gain"] == round(39 * 0.15 + 0.15 - 5.0, 4) and straight.log["partial_turn"] == 0.0
    turned = ScriptedStep(gait(recovery=dict(partial_min_turn=None)), first={"extension": [5.0, 5.0, 5.5]})
    assert PartialStep().attempt(turned) and turned.partial
    off = ScriptedStep(gait(recovery=dict(partial_gain=None)))
    assert not PartialStep().attempt(off) and "partial_gain" not in off.log


def test_short_extension_only_for_a_bent_front_and_only_when_it_gained():
    flat = ScriptedStep()
    assert not ShortExtension().attempt(flat) and flat.log["short_turn"] == 0.0 and not flat.calls
    bent = np.zeros(39)
    bent[30:] = 0.12                                  # ~1.1 rad over the front
    s = ScriptedStep(results=[("ok", OK)], phi=bent)
    assert ShortExtension().attempt(s) and s.short and s.calls == [("short", {"reach": 12.0})]
    s = ScriptedStep(results=[("ok", {**OK, "extension": [4.4, 4.45, 4.6]})], phi=bent)
    assert not ShortExtension().attempt(s) and not s.short
    assert not ShortExtension().attempt(ScriptedStep(gait(recovery=dict(short_min_turn=2.0)), phi=bent))
    assert not ShortExtension().attempt(ScriptedStep(gait(recovery=dict(short_reach=None)), phi=bent))


def test_short_extension_accepted_only_when_it_gained_unobstructed():
    cfg = GaitConfig()
    good = {"status": "ok", "obstructed": False, "extension": [3.44, 3.82, 4.42]}      # L_left step 9
    assert short_accepted(good, cfg)
    assert not short_accepted({**good, "obstructed": True}, cfg)
    assert not short_accepted({**good, "extension": [4.435, 4.435, 4.593]}, cfg)     # dead end wall
    assert not short_accepted({**good, "extension": [3.97, 3.90, 3.95]}, cfg)        # went back
    assert not short_accepted({**good, "status": "stalled"}, cfg)


def test_catch_up_corner_needs_a_corner_behind_the_front_anchor():
    side = Side(39, True)
    cfg = GaitConfig()
    got = catch_up_corner(_corner_phi(20), side, cfg)
    assert got is not None and abs(got - 20) <= 1.5
    assert catch_up_corner(np.zeros(39), side, cfg) is None          # straight at an end wall
    assert catch_up_corner(_corner_phi(5), side, cfg) is None        # the head's own curl
    assert catch_up_corner(None, side, cfg) is None
    assert catch_up_corner(_corner_phi(20), side, gait(recovery=dict(catch_up_turn=2.0))) is None
    back = Side(39, False)
    got = catch_up_corner(_corner_phi(38 - 20), back, cfg)
    assert got is not None and abs(got - 20) <= 1.5


def test_catch_up_corner_window_and_overlap():
    side = Side(39, True)
    # a gentle bend (1.2 rad over 16 joints) is a corner only to a window as long as it
    gentle = np.zeros(39)
    gentle[38 - 28:38 - 12] = 1.2 / 16
    assert catch_up_corner(gentle, side, GaitConfig()) is None
    assert abs(catch_up_corner(gentle, side, gait(recovery=dict(corner_window=12))) - 20.5) < 1e-9
    # a corner run that begins inside the front anchor (merge 9) and is centred beyond it
    phi = np.zeros(39)
    for k in range(7, 15):
        phi[side.joint(k)] = 0.2
    assert catch_up_corner(phi, side, GaitConfig()) is not None
    assert catch_up_corner(phi, side, gait(recovery=dict(catch_up_overlap=False))) is None


def test_catch_up_ending_runs_the_back_half_and_judges_the_rear_tip():
    # the back half pulled the rear tip towards the front anchor: the corner tightened
    s = ScriptedStep(phi=_corner_phi(20), on_back_half=lambda phi: _corner_phi(20, turn=np.pi * 0.8))
    assert CatchUp().end(s) == "ok"
    assert [k for k, _ in s.calls] == ["retract", "front_anchor", "back_half", "rest"]
    assert s.calls[2][1]["min_amp"] == 0.1 and abs(s.calls[2][1]["before"] - 20) <= 1.5
    d0, d1 = s.log["catch_up"]["rear_to_front"]
    assert d0 - d1 >= GaitConfig().recovery.catch_up_gain and s.d.front_shape is None
    # the rear tip did not come closer (by catch_up_gain): stalled; no retract when asked
    s = ScriptedStep(gait(recovery=dict(catch_up_retract=False, catch_up_gain=10.0, catch_up_min_amp=0.05)),
                     phi=_corner_phi(20))
    assert CatchUp().end(s) == "stalled"
    assert [k for k, _ in s.calls] == ["front_anchor", "back_half", "rest"] and s.calls[1][1]["min_amp"] == 0.05
    # no corner, or off: the ending does not apply
    assert CatchUp().end(ScriptedStep()) is None
    assert CatchUp().end(ScriptedStep(gait(recovery=dict(catch_up=False)), phi=_corner_phi(20))) is None


def test_retreat_retracts_to_the_rest_posture_and_stalls():
    s = ScriptedStep()
    assert Retreat().end(s) == "stalled" and [k for k, _ in s.calls] == ["retract", "rest"]


def _stepped(after, cfg, probe=None):
    probe = BlockingProbe(wall=1.0) if probe is None else probe
    d = Driver(probe)
    assert initial_anchor(d, True, cfg).status == "ok"
    block_front_extend(probe, d, after)
    return concertina_step(d, True, cfg)


PARTIAL = dict(curl_biases=(), partial_gain=0.2, partial_min_turn=None, short_reach=None)


@pytest.mark.slow
def test_partial_step_anchors_what_was_extended():
    stalled = _stepped(150, gait(recovery=dict(curl_biases=())))
    assert stalled.status == "stalled" and stalled.stages["front_extend"]["obstructed"]
    part = _stepped(150, gait(recovery=PARTIAL))
    assert part.status != "stalled" and part.stages["partial"]
    assert part.stages["partial_gain"] >= 0.2 and "front_anchor" in part.stages and "retract" not in part.stages
    # after a recovery the front anchor keeps the wall-given shape (keep_bent_front, bent_skip)
    assert part.stages["front_anchor"]["keep_shape"] and part.stages["front_anchor"]["skip"] == 0
    skip = _stepped(150, gait(recovery=PARTIAL, anchor=dict(bent_skip=4, bent_hook=None)))
    assert skip.stages["front_anchor"]["skip"] == 4
    plain = _stepped(150, gait(recovery=PARTIAL, anchor=dict(keep_bent_front=False)))
    assert plain.stages["partial"] and not plain.stages["front_anchor"]["keep_shape"]
    # blocked from the start: no gain, still a stall
    early = _stepped(1, gait(recovery=PARTIAL))
    assert early.status == "stalled" and not early.stages["partial"]


@pytest.mark.slow
def test_partial_step_refused_when_the_front_did_not_turn():
    part = _stepped(150, gait(recovery=PARTIAL))
    turn = part.stages["partial_turn"]
    assert part.stages["partial"] and turn > 0.0
    ok = _stepped(150, gait(recovery={**PARTIAL, "partial_min_turn": 0.9 * turn}))
    assert ok.stages["partial"] and ok.status != "stalled"
    no = _stepped(150, gait(recovery={**PARTIAL, "partial_min_turn": 1.1 * turn}))
    assert no.status == "stalled" and not no.stages["partial"] and "retract" in no.stages
    assert abs(no.stages["partial_turn"] - turn) < 1e-9


@pytest.mark.slow
def test_catch_up_runs_the_back_half_only_round_a_corner():
    """An obstructed extension with the body round a corner (joints 15..20, 18..23 from the tip)
    runs Front-Anchor, Back-Extend, Back-Anchor instead of retracting and ending; a straight body
    (an end wall) still only stalls; with catch_up off, a plain stall."""
    base = dict(curl_biases=(), partial_gain=None, short_reach=None)
    corner = np.arange(15, 21)

    def probe(c):
        return BlockingProbe(corner=c, angle=np.pi / 12, wall=1.0)
    off = _stepped(1, gait(recovery=dict(catch_up=False, **base)), probe(corner))
    assert off.status == "stalled" and "catch_up" not in off.stages and "back_anchor" not in off.stages
    on = _stepped(1, gait(recovery=base), probe(corner))
    cu = on.stages["catch_up"]
    assert abs(cu["corner"] - 20.5) <= 1.5
    for s in ("retract", "front_anchor", "back_extend", "back_anchor"):
        assert s in on.stages, s
    d0, d1 = cu["rear_to_front"]
    assert on.status == ("ok" if d0 - d1 >= GaitConfig().recovery.catch_up_gain else "stalled")
    straight = _stepped(1, gait(recovery=base), probe(np.array([], int)))
    assert straight.status == "stalled" and "catch_up" not in straight.stages
    assert "back_anchor" not in straight.stages


def test_weak_contact_ratio_compares_front_and_back_amplitudes():
    assert weak_contact_ratio({"amplitude": 0.05}, [0.2, 0.1]) == 0.25
    assert weak_contact_ratio({"amplitude": 0.2}, [0.2, 0.19]) == 1.0
    # undefined: a hook anchor's amplitude is a curl in rad; no back period with an amplitude
    assert weak_contact_ratio({"amplitude": 0.05, "hook": True}, [0.2]) is None
    assert weak_contact_ratio({"amplitude": 0.05}, [0.0, 0.0]) is None
    assert weak_contact_ratio({"amplitude": 0.05}, None) is None
    assert weak_contact_ratio({}, [0.2]) is None


@pytest.mark.slow
def test_weak_front_anchor_flags_the_step_slipped():
    """The same kinematic step is "ok" at the default ratio (front and back anchors meet the
    same walls) and "slipped" when the threshold lies above the ratio it logged."""
    results = []
    for ratio in (GaitConfig().slip.weak_anchor, 5.0):
        d = Driver(FakeProbe(wall=0.6))
        cfg = gait(slip=dict(weak_anchor=ratio))
        assert initial_anchor(d, True, cfg).status == "ok"
        results.append(concertina_step(d, True, cfg))
    ok, flagged = results
    r = ok.stages["front_anchor_weak_ratio"]
    assert r is not None and r >= GaitConfig().slip.weak_anchor
    assert ok.status == "ok" and "front_anchor_deform" in ok.stages and "reference_spread" in ok.stages
    assert flagged.stages["front_anchor_weak_ratio"] == r and r < 5.0
    assert flagged.status == "slipped"

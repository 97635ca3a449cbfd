"""Front-Anchor, Back-Extend and Back-Anchor (5.11.2-4, Algorithm 5) against tiny kinematic probes."""
import numpy as np
import pytest

from mhmap.control.anchors import BackAnchor, BackExtend, FrontAnchor, period_start_amp
from mhmap.control.driver import Driver
from mhmap.config.gait import GaitConfig
from mhmap.control.side import Side
from mhmap.control.testing import FakeProbe, HeldJointsProbe
from mhmap.control.testing import gait_with as gait


def _anchor(probe, cfg, **kw):
    d = Driver(probe)
    fa = FrontAnchor(d, Side(39, True), cfg, **kw)
    return d.run(fa, 20000), fa, d


def test_front_anchor_amplitude_search_finds_contact():
    probe = FakeProbe(wall=0.5)
    status, fa, _ = _anchor(probe, GaitConfig())
    assert status == "ok"
    assert 0.02 < fa.flags["amplitude"] < 0.6
    # front joints bent, rear untouched
    assert np.max(np.abs(probe.phi[30:])) > 0.1 and np.allclose(probe.phi[:20], 0.0)


def test_amplitude_search_settings_bound_the_search():
    """Algorithm 5's settings (anchor.contact_error, amp_step, amp_min_step, amp_tol): a coarser
    search brackets the contact amplitude more loosely; a contact threshold the walls never
    reach finds no contact at all."""
    fine = _anchor(FakeProbe(wall=0.8), GaitConfig())[1]
    coarse = _anchor(FakeProbe(wall=0.8), gait(anchor=dict(amp_step=0.16, amp_min_step=0.08, amp_tol=0.05)))[1]
    assert fine.flags["amplitudes"] == [0.15] and coarse.flags["amplitudes"] == [0.08]
    numb = FrontAnchor(Driver(FakeProbe(wall=0.5)), Side(39, True),
                       gait(anchor=dict(contact_error=10.0, amp_limit=0.3, front_retries=0)))
    assert numb.d.run(numb, 30000) == "anchor_failed" and numb.flags["last_failure"] == "too_wide"


def test_too_wide_pipe_fails_bounded():
    probe = FakeProbe(wall=3.0)        # never any joint error: no contact ever
    d = Driver(probe)
    fa = FrontAnchor(d, Side(39, True), gait(anchor=dict(amp_limit=0.3, front_retries=1)))
    assert d.run(fa, 30000) == "anchor_failed"
    assert fa.flags["attempts"] == 2 and fa.flags["last_failure"] == "too_wide"


def test_front_period_and_periods_shape_the_anchor():
    """front_merge, front_period and front_periods: the same amplitude on a longer curve bends
    the anchor's joints less; a curve too long for its merge joint is "short"."""
    d = Driver(FakeProbe())
    side = Side(39, True)
    base = FrontAnchor(d, side, GaitConfig())._make(9)(0.15)
    longer = FrontAnchor(d, side, gait(anchor=dict(front_period=1.0)))._make(9)(0.15)
    assert base[1] and longer[1]
    js = side.joints(0, 9)
    assert np.max(np.abs(longer[0][js])) < np.max(np.abs(base[0][js]))
    assert not FrontAnchor(d, side, gait(anchor=dict(front_periods=3.0)))._make(9)(0.15)[1]
    assert FrontAnchor(d, side, gait(anchor=dict(front_merge=13))).merge0 == 13


def test_front_anchor_keep_shape_adds_the_anchor_to_the_measured_front():
    probe = FakeProbe(wall=0.5)
    probe.phi[33:] = probe.alpha[33:] = 0.1          # a front bent by the walls
    status, fa, _ = _anchor(probe, GaitConfig(), keep_shape=True)
    assert status == "ok"
    k, amp = fa.merge, fa.flags["amplitude"]
    plain = FrontAnchor(Driver(FakeProbe()), Side(39, True), GaitConfig())._make(k)(amp)[0]
    js = Side(39, True).joints(0, k)
    base = np.zeros(39)
    base[33:] = 0.1
    assert np.allclose(fa.cmd[js], plain[js] + base[js], atol=1e-9)


def _bent_front(n=39, lead=8, bend=0.15):
    phi = np.zeros(n)
    phi[n - lead:] = bend                      # the lead joints turned by the walls
    return phi


def test_hook_anchor_holds_the_wall_given_shape():
    """bent_hook: a bent front is held as measured, no anchor curve (amplitude 0 without the curl)."""
    probe = FakeProbe(wall=1.0)
    probe.phi[:] = probe.alpha[:] = _bent_front()
    status, fa, _ = _anchor(probe, gait(anchor=dict(bent_hook=0.8, hook_curl=False)), keep_shape=True)
    assert status == "ok"
    assert fa.flags["hook"] and fa.flags["amplitude"] == 0.0
    assert abs(fa.flags["front_turn"] - 8 * 0.15) < 1e-9
    np.testing.assert_allclose(probe.phi, _bent_front(), atol=1e-9)


def test_hook_curl_tightens_the_hook_until_contact():
    """hook_curl (default): Algorithm 5 on the extra curl per joint until a joint meets the wall."""
    probe = FakeProbe(wall=0.3)
    probe.phi[:] = probe.alpha[:] = _bent_front()
    status, fa, _ = _anchor(probe, GaitConfig(), keep_shape=True)
    assert status == "ok" and fa.flags["hook"]
    # bent 0.15 rad, the wall at 0.3: contact once the extra curl leaves > 0.3 rad of joint error
    assert 0.4 < fa.flags["amplitude"] < 0.6
    assert np.all(fa.cmd[31:] > 0.15 + 0.4)


def test_hook_needs_the_turn_and_a_bent_front():
    probe = FakeProbe(wall=0.5)
    probe.phi[:] = probe.alpha[:] = _bent_front(bend=0.05)       # 0.4 rad < 0.8: ordinary anchor
    status, fa, _ = _anchor(probe, gait(anchor=dict(bent_hook=0.8, hook_curl=False)), keep_shape=True)
    assert status == "ok"
    assert "hook" not in fa.flags and fa.flags["amplitude"] > 0.02


def test_skip_anchor_keeps_the_lead_and_moves_the_merge_joint():
    """bent_skip: the lead keeps its measured shape, the curve goes on the next joints."""
    probe = FakeProbe(wall=0.5)
    probe.phi[:] = probe.alpha[:] = _bent_front()
    cfg = gait(anchor=dict(bent_skip=8, bent_hook=None))
    status, fa, _ = _anchor(probe, cfg, keep_shape=True, skip=cfg.anchor.bent_skip)
    assert status == "ok"
    assert fa.flags["merge"] == cfg.anchor.front_merge + 8
    np.testing.assert_allclose(probe.phi[39 - 8:], 0.15, atol=1e-6)       # lead as measured
    assert np.max(np.abs(probe.phi[39 - 8 - 10:39 - 8])) > 0.05            # the anchor curve behind it


def test_amplitude_margin_and_scale_apply_to_the_contact_amplitude():
    amps = {}
    for key, kw in (("plain", {}), ("margin", dict(amp_margin=0.03)), ("scale", dict(amp_scale=0.5))):
        status, fa, _ = _anchor(FakeProbe(wall=0.5), gait(anchor=dict(narrow_margin=None, **kw)))
        assert status == "ok"
        amps[key] = fa.flags["amplitude"]
    assert abs(amps["margin"] - amps["plain"] - 0.03) < 1e-9
    assert abs(amps["scale"] - 0.5 * amps["plain"]) < 1e-9


def test_contact_amplitude_narrow_margin_and_wide_scale():
    fa = FrontAnchor(Driver(FakeProbe()), Side(39, True), GaitConfig())
    assert abs(fa.contact_amplitude(0.14) - 0.16) < 1e-12          # narrow pipe: +0.02
    assert fa.contact_amplitude(0.20) == 0.20                       # 0.4 m worlds: untouched
    assert abs(fa.contact_amplitude(0.29) - 0.29 * 1.2) < 1e-12     # wide pipe: x 1.2
    off = FrontAnchor(Driver(FakeProbe()), Side(39, True), gait(anchor=dict(narrow_margin=None, wide_scale=None)))
    assert [off.contact_amplitude(a) for a in (0.14, 0.29)] == [0.14, 0.29]


def test_narrow_margin_only_below_its_contact_amplitude():
    def amp(wall, cfg):
        status, fa, _ = _anchor(FakeProbe(wall=wall), cfg)
        assert status == "ok"
        return fa.flags["amplitude"]
    plain = {w: amp(w, gait(anchor=dict(narrow_margin=None))) for w in (0.5, 1.0)}
    assert plain[0.5] < plain[1.0]                     # the stiffer wall limit gives contact earlier
    below = 0.5 * (plain[0.5] + plain[1.0])
    cfg = gait(anchor=dict(narrow_margin=(below, 0.02)))
    assert abs(amp(0.5, cfg) - (plain[0.5] + 0.02)) < 1e-9    # narrow: margin added
    assert amp(1.0, cfg) == plain[1.0]                          # wide: unchanged


def test_relative_contact_error_ignores_a_joint_the_walls_held_before_the_search():
    amps = {}
    for rel, probe in ((False, HeldJointsProbe({36: 0.4}, wall=0.5)), (True, HeldJointsProbe({36: 0.4}, wall=0.5)),
                       ("free", FakeProbe(wall=0.5))):
        status, fa, _ = _anchor(probe, gait(anchor=dict(rel_error=rel is True, narrow_margin=None)))
        assert status == "ok"
        amps[rel] = fa.flags["amplitude"]
    # raw error: the held joint's 0.4 rad flags "contact" before any amplitude -> no anchor
    assert amps[False] == 0.0
    # relative: the search goes on until the anchor curve meets the walls, as with no held joint
    assert amps["free"] > 0.04 and amps[True] == amps["free"]


def test_back_extend_straightens_the_back_compliantly():
    probe = FakeProbe(wall=2.0)
    probe.phi[:] = probe.alpha[:] = 0.2
    d = Driver(probe)
    cfg = gait(torque=dict(compliant=1.5))
    be = BackExtend(d, Side(39, True), cfg, merge=9, front_angle=0.1)
    d.run(be, 20000)
    assert np.max(np.abs(probe.phi[:28])) < 0.03 and abs(probe.phi[29] - 0.1) < 0.03
    assert np.allclose(d.torque[:29], 1.5) and np.allclose(d.torque[29:], cfg.torque.high)


def _back_anchor_after(cfg, ticks=400):
    """BackAnchor (merge 9) from a posture whose rear joints the walls left bent; returns the
    driver after ``ticks`` ticks (the first back period's search is under way)."""
    probe = FakeProbe(wall=0.5)
    probe.phi[:10] = 0.3                 # tail joints 0..9: bent, as Back-Extend left them
    probe.alpha = probe.phi.copy()
    d = Driver(probe)
    ba = BackAnchor(d, Side(39, True), cfg, merge=9, front_angle=0.0)
    for _ in range(ticks):
        d.tick(ba)
    return d


def test_back_anchor_keeps_the_tail_compliant_when_asked():
    cfg = gait(anchor=dict(back_keep_tail=False))
    # off: the tail behind the first period is commanded straight at the high torque
    d = _back_anchor_after(cfg)
    assert np.allclose(d.alpha[:10], 0.0) and np.allclose(d.torque[:10], cfg.torque.high)
    # back_keep_tail (the default): it keeps the measured (wall-given) shape, compliant
    keep = GaitConfig()
    assert keep.anchor.back_keep_tail
    d = _back_anchor_after(keep)
    assert np.allclose(d.alpha[:10], 0.3) and np.allclose(d.torque[:10], keep.torque.compliant)
    # the joints of the period being formed run at the high torque in both cases
    assert np.allclose(d.torque[29], keep.torque.high) and np.max(np.abs(d.alpha[20:30])) > 0.01


@pytest.mark.slow
def test_back_period_sets_how_many_back_anchors_fit():
    counts = {}
    for period in (0.7, 1.2):
        d = Driver(FakeProbe(wall=0.5))
        ba = BackAnchor(d, Side(39, True), gait(anchor=dict(back_period=period)), merge=9, front_angle=0.0)
        assert d.run(ba, 60000) == "ok"
        counts[period] = len(ba.amps)
    assert counts[1.2] < counts[0.7]


def test_period_start_amp_only_before_the_corner():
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


@pytest.mark.slow
def test_back_anchor_min_amp_forces_the_periods_before_the_corner():
    """A BackAnchor period whose search flags contact at once (a joint the walls hold) keeps 0 m;
    with min_amp it starts there, and only the periods before ``min_amp_before``."""
    out = {}
    for m, before in ((0.0, 14), (0.12, 14), (0.12, 9)):
        probe = HeldJointsProbe({27: 0.45}, wall=0.5)     # 11 joints from the tip
        d = Driver(probe)
        ba = BackAnchor(d, Side(39, True), GaitConfig(), merge=9, front_angle=0.0, min_amp=m, min_amp_before=before)
        assert d.run(ba, 60000) == "ok"
        out[(m, before)] = ba.amps
    assert out[(0.0, 14)][0] == 0.0 and out[(0.12, 14)][0] >= 0.12
    # the first period starts at the merge joint (9): not before 9, so not forced
    assert out[(0.12, 9)] == out[(0.0, 14)]


def test_back_anchor_corner_splice_adds_the_measured_corner_to_the_curve():
    """back_corner_turn: the corner the walls hold (3 joints at 0.5 rad, 20-22 from the tip, as
    Back-Extend left it) is added to the back curve (splice, 5.8) on the corner joints only; off
    by default (the curve alone, straight through the corner)."""
    side = Side(39, True)
    held = {38 - t: 0.5 for t in (20, 21, 22)}
    made = {}
    for turn in (None, 0.7):
        probe = HeldJointsProbe(held, wall=0.55)
        probe.alpha = probe.phi.copy()
        d = Driver(probe)
        ba = BackAnchor(d, side, gait(anchor=dict(back_corner_turn=turn)), merge=9, front_angle=0.0)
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

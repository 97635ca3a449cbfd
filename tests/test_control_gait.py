"""The gait's stages and whole steps against tiny kinematic probes (mhmap.control.testing), and
the shape of GaitConfig."""
import dataclasses

import numpy as np
import pytest

from mhmap.control.driver import Driver
from mhmap.control.front_extend import FrontExtend, followed_shape
from mhmap.config.gait import ExtendConfig, GaitConfig, RecoveryConfig, SettleConfig, TorqueConfig
from mhmap.control.side import Side
from mhmap.control.stage import Rest, Stage
from mhmap.control.step import concertina_step, initial_anchor
from mhmap.control.testing import FakeProbe, StuckFrontProbe
from mhmap.control.testing import gait_with as gait


def test_gait_config_is_a_tree_of_plain_frozen_sections():
    g = GaitConfig()
    assert [f.name for f in dataclasses.fields(g)] == ["torque", "settle", "extend", "recovery", "anchor", "sweep", "slip"]
    for f in dataclasses.fields(g):
        sec = getattr(g, f.name)
        assert dataclasses.is_dataclass(sec) and sec.__dataclass_params__.frozen
        for v in dataclasses.asdict(sec).values():
            assert v is None or isinstance(v, (bool, int, float, tuple)), (f.name, v)
    d = dataclasses.asdict(g)
    back = GaitConfig(**{k: type(getattr(g, k))(**{n: tuple(x) if isinstance(x, list) else x for n, x in v.items()})
                         for k, v in d.items()})
    assert back == g and hash(back) == hash(g)


def test_side_numbering_is_reversible():
    f, b = Side(39, True), Side(39, False)
    assert f.joint(0) == 38 and b.joint(0) == 0
    assert list(f.joints(0, 2)) == [38, 37, 36]
    assert f.front_segment == 39 and b.front_segment == 0


@pytest.mark.slow
def test_full_step_runs_and_is_bounded_both_directions():
    for forward in (True, False):
        probe = FakeProbe(wall=0.6)
        d = Driver(probe)
        cfg = GaitConfig()
        assert initial_anchor(d, forward, cfg).status == "ok"
        res = concertina_step(d, forward, cfg)
        assert res.status in ("ok", "stalled", "anchor_failed", "slipped")
        assert res.ticks <= cfg.settle.step_max_ticks + 2 * (cfg.settle.rest_max + 10)
        assert set(res.stages) >= {"front_extend", "front_anchor"}


@pytest.mark.slow
def test_step_max_ticks_bounds_a_step():
    probe = FakeProbe(wall=0.6)
    d = Driver(probe)
    assert initial_anchor(d, True, GaitConfig()).status == "ok"
    cfg = gait(settle=dict(step_max_ticks=1500))
    res = concertina_step(d, True, cfg)
    assert res.status == "stalled"
    assert res.ticks <= 1500 + 3 * (cfg.settle.rest_max + 10)


class JitterProbe(FakeProbe):
    """Never stable: every joint trembles (σ 0.1 rad, seeded)."""

    def __init__(self, **k):
        super().__init__(**k)
        self.rng = np.random.default_rng(0)

    def read_angles(self):
        return self.phi + self.rng.normal(0.0, 0.1, self.n_joints)


class Settler(Stage):
    name = "settler"

    def run(self):
        yield from self.settle()
        return "ok"


def test_settle_and_rest_are_bounded_by_settle_max_and_rest_max():
    cfg = gait(settle=dict(settle_max=40, rest_max=70))
    d = Driver(JitterProbe(wall=1.0), gait=cfg)
    t0 = d.ticks
    d.run(Settler(d, Side(39, True), cfg), 1000)
    assert d.ticks - t0 == 41                       # settle_max yields, then the stage ends
    r = Rest(d, Side(39, True), cfg)
    t0 = d.ticks
    d.run(r, 1000)
    assert d.ticks - t0 == 71 and r.flags["stable"] is False


def test_moves_last_transition_steps_or_longer_at_max_rate():
    d = Driver(FakeProbe())
    st = Stage(d, Side(39, True), gait(settle=dict(transition_steps=7, max_rate=0.1, amp_transition_steps=3)))
    assert st.steps_for(np.full(39, 0.5)) == 7
    assert st.steps_for(np.full(39, 2.0)) == 20                         # 2 rad at 0.1 rad/tick
    assert st.steps_for(np.full(39, 0.1), st.cfg.settle.amp_transition_steps) == 3
    assert Stage(d, Side(39, True), GaitConfig()).steps_for(np.full(39, 2.0)) == 200


def test_reference_stability_uses_its_own_variance_threshold():
    d = Driver(FakeProbe(), gait=gait(settle=dict(ref_var_threshold=3e-3)))
    assert d.ref_stab.cfg.var_threshold == 3e-3 and d.stab.cfg.var_threshold != 3e-3


def test_front_extend_straightens_front_half():
    probe = FakeProbe(wall=1.0)
    probe.phi[:] = probe.alpha[:] = 0.3 * np.sin(np.arange(39))
    d = Driver(probe)
    fe = FrontExtend(d, Side(39, True), GaitConfig())
    d.run(fe, 5000)
    assert fe.done
    assert np.max(np.abs(probe.phi[38 - 15:])) < 0.01        # front straight
    assert np.allclose(probe.phi[:10], 0.3 * np.sin(np.arange(10)), atol=1e-3)   # back still anchored


def test_front_extend_torques_come_from_the_config():
    """extend.lead joints at extend.lead_torque, the other extending joints at extend.torque,
    the anchored rear at torque.high."""
    probe = FakeProbe(wall=1.0)
    d = Driver(probe)
    cfg = GaitConfig(torque=TorqueConfig(high=50.0), extend=ExtendConfig(torque=10.0, lead=5, lead_torque=2.0))
    fe = FrontExtend(d, Side(39, True), cfg)
    for _ in range(5):
        d.tick(fe)
    assert np.allclose(d.torque[34:], 2.0) and np.allclose(d.torque[25:34], 10.0) and np.allclose(d.torque[:10], 50.0)


def test_the_slide_runs_from_c_from_to_c_to_in_slide_steps():
    """slide_c_to limits the joints straightened; slide_c_from and slide_steps its duration."""
    def extend(**kw):
        probe = FakeProbe(wall=1.0)
        probe.phi[:] = probe.alpha[:] = 0.2
        d = Driver(probe)
        d.run(FrontExtend(d, Side(39, True), gait(extend=kw)), 20000)
        return probe.phi, d.ticks
    phi, t = extend()
    phi12, _ = extend(slide_c_to=12.0)
    assert np.max(np.abs(phi[38 - 17:])) < 0.02 and np.allclose(phi12[38 - 25:38 - 16], 0.2, atol=0.02)
    assert extend(slide_c_from=14.0)[1] < t and extend(slide_steps=20)[1] < t


def test_front_extend_declares_obstruction_when_the_tip_stops():
    probe = StuckFrontProbe(stuck_from=17, wall=1.0)
    probe.phi[17:] = probe.alpha[17:] = 0.3          # a curled front that cannot straighten
    d = Driver(probe)
    fe = FrontExtend(d, Side(39, True), GaitConfig())
    assert d.run(fe, 5000) == "stalled"
    assert fe.flags["obstructed"]


def test_obstruction_window_eps_and_gap():
    """obst_window ticks without obst_eps of gain while lagging by more than obst_gap."""
    def run(**kw):
        probe = StuckFrontProbe(stuck_from=17, wall=1.0)
        probe.phi[17:] = probe.alpha[17:] = 0.3
        d = Driver(probe)
        fe = FrontExtend(d, Side(39, True), gait(extend=kw))
        return d.run(fe, 20000), d.ticks
    st, t = run()
    assert st == "stalled"
    st_w, t_w = run(obst_window=300)
    assert st_w == "stalled" and t_w > t
    assert run(obst_gap=10.0)[0] == "ok"             # never lagging that much
    assert run(obst_eps=-1.0)[0] == "ok"             # any gain counts as progress


def test_front_extend_turned_aside_is_not_an_obstruction():
    """A tip that keeps moving (here: the head ends curled, as when a bend turns it) is not an
    obstruction even though it falls well short of the commanded straight extension."""
    probe = FakeProbe(wall=0.25)
    probe.phi[:] = probe.alpha[:] = 0.0
    probe.phi[30:] = probe.alpha[30:] = 0.8
    probe.wall = 1.0
    d = Driver(probe)
    fe = FrontExtend(d, Side(39, True), GaitConfig(), bias=0.2)
    assert d.run(fe, 5000) == "ok"
    assert not fe.flags["obstructed"] and fe.flags["bias"] == 0.2
    assert np.allclose(probe.phi[31:], 0.2, atol=0.01)          # lead joints curled by the bias


def test_curl_turn_limits_the_curled_joints():
    d = Driver(FakeProbe())
    side = Side(39, True)
    cfg = gait(extend=dict(lead=8), recovery=dict(curl_turn=1.6))
    assert [FrontExtend(d, side, cfg, bias=b).curl_joints() for b in (0.2, 0.4, 0.8, 3.0)] == [8, 4, 2, 1]
    assert FrontExtend(d, side, GaitConfig(), bias=0.8).curl_joints() == 8   # default: whole lead


def test_shape_following_extension_goes_to_the_followed_shape():
    probe = FakeProbe(wall=0.6)
    d = Driver(probe)
    side = Side(39, True)
    cfg = gait(extend=dict(follow_shift=1))
    shape = np.zeros(39)
    shape[side.joints(4, 6)] = 0.2
    fe = FrontExtend(d, side, cfg, follow=shape)
    assert d.run(fe, 20000) == "ok"
    assert np.allclose(probe.phi[side.joints(5, 7)], 0.2, atol=0.02)
    assert np.allclose(probe.phi[side.joints(0, 3)], 0.0, atol=0.02)
    # follow_from: the joints nearest the tip of the kept shape are not followed
    fe = FrontExtend(d, side, gait(extend=dict(follow_shift=1, follow_from=5)), follow=shape)
    t = fe.target()
    assert np.allclose(t[side.joints(6, 7)], 0.2) and np.allclose(t[side.joints(0, 5)], 0.0)


def test_followed_shape_needs_the_option_the_direction_and_a_bend():
    d = Driver(FakeProbe())
    side = Side(39, True)
    shape = np.zeros(39)
    shape[side.joints(10, 12)] = 0.1
    d.front_shape = (True, shape)
    assert np.array_equal(followed_shape(d, True, GaitConfig()), shape)
    assert followed_shape(d, False, GaitConfig()) is None                         # other direction
    assert followed_shape(d, True, gait(extend=dict(follow=False))) is None         # off
    assert followed_shape(d, True, gait(extend=dict(follow_min=0.2))) is None       # bends too little
    assert followed_shape(d, True, gait(extend=dict(follow_upto=9))) is None        # the bend lies beyond
    d.front_shape = None
    assert followed_shape(d, True, GaitConfig()) is None


def test_obstructed_step_retries_the_extension_both_ways_then_stalls():
    probe = StuckFrontProbe(stuck_from=17, wall=0.5)
    probe.phi[17:] = probe.alpha[17:] = 0.3          # a curled front held by an obstacle
    d = Driver(probe)
    # (the curled front is a corner to the tail catch-up, tested on its own: off here)
    cfg = gait(recovery=dict(short_reach=None, catch_up=False))
    res = concertina_step(d, True, cfg)
    retries = res.stages.get("front_extend_retries", {})
    assert set(retries) == {f"bias_{s * b:+.2f}" for s in (1, -1) for b in cfg.recovery.curl_biases}
    assert res.status in ("stalled", "anchor_failed")
    # default: the front lies curled (a bend), so a short extension is tried last; it fails too
    probe = StuckFrontProbe(stuck_from=17, wall=0.5)
    probe.phi[17:] = probe.alpha[17:] = 0.3
    res = concertina_step(Driver(probe), True, gait(recovery=dict(catch_up=False)))
    assert "short" in res.stages["front_extend_retries"] and not res.stages["short"]
    assert res.status == "stalled" and "retract" in res.stages
    # no curls at all: RecoveryConfig(curl_biases=())
    probe = StuckFrontProbe(stuck_from=17, wall=0.5)
    probe.phi[17:] = probe.alpha[17:] = 0.3
    res = concertina_step(Driver(probe), True, GaitConfig(recovery=RecoveryConfig(curl_biases=(), short_reach=None,
                                                                                  catch_up=False)))
    assert "front_extend_retries" not in res.stages and res.status == "stalled"


@pytest.mark.slow
def test_initial_anchor_forms_both_anchors():
    d = Driver(FakeProbe(wall=0.5))
    res = initial_anchor(d, True, GaitConfig())
    assert res.status == "ok" and list(res.stages) == ["front_anchor", "back_anchor", "rest"]
    assert res.ticks <= GaitConfig().settle.step_max_ticks
    assert SettleConfig().step_max_ticks == GaitConfig().settle.step_max_ticks


def test_every_gait_option_is_named_by_a_control_test():
    """Issue 16: each remaining GaitConfig option has a test that exercises it. A mechanical
    guard: every option's name appears in the control tests (a new option without a test fails)."""
    import pathlib
    import re
    src = "\n".join(p.read_text() for p in pathlib.Path(__file__).parent.glob("test_control_*.py"))
    g = GaitConfig()
    names = [f"{s.name}.{f.name}" for s in dataclasses.fields(g) for f in dataclasses.fields(getattr(g, s.name))]
    assert len(names) >= 60
    assert [n for n in names if not re.search(r"\b%s\b" % n.split(".")[1], src)] == []

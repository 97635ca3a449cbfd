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

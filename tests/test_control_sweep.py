"""PokeWalls / Curl (5.13) against a tiny kinematic probe: the sweep's configuration."""
import numpy as np

from mhmap.control.driver import Driver
from mhmap.config.gait import GaitConfig, SweepConfig
from mhmap.control.side import Side
from mhmap.control.sweep import PokeWalls
from mhmap.control.testing import FakeProbe
from mhmap.control.testing import gait_with as gait


def _sweep(cfg, wall=0.4):
    d = Driver(FakeProbe(wall=wall))
    pw = PokeWalls(d, Side(39, True), cfg)
    t0 = d.ticks
    assert d.run(pw, 60000) == "ok"
    return pw, d.ticks - t0, d


def test_tops_go_up_and_back_down():
    d = Driver(FakeProbe())
    assert PokeWalls(d, Side(39, True), GaitConfig()).tops() == [6, 8, 10, 8, 6]
    assert PokeWalls(d, Side(39, True), gait(sweep=dict(top_from=4, top_to=12, top_step=4))).tops() == [4, 8, 12, 8, 4]


def test_a_snapshot_per_curl_angle_and_the_tip_contact_test():
    pw, ticks, d = _sweep(GaitConfig())
    angles = SweepConfig().curl_angles_deg
    assert pw.flags["snapshots"] == 5 * len(angles) and len(pw.contacts) == 5 * 2
    assert np.allclose(d.alpha, 0.0)                                 # back to the rest posture
    short, _, _ = _sweep(gait(sweep=dict(curl_angles_deg=(0.0, 25.0, 30.0, 0.0))))
    assert short.flags["snapshots"] == 5 * 4 and len(short.contacts) == 5
    # the wall at 0.4 rad stops the 25° (0.44 rad) and 30° curls alike: contact, unless eps is 0
    assert all(pw.contacts)
    none, _, _ = _sweep(gait(sweep=dict(contact_eps=0.0)))
    assert not any(none.contacts)
    free, _, _ = _sweep(GaitConfig(), wall=3.0)
    assert not any(free.contacts)


def test_curl_steps_set_the_duration_of_each_curl():
    _, ticks, _ = _sweep(GaitConfig())
    _, longer, _ = _sweep(gait(sweep=dict(steps=80)))
    assert longer > ticks

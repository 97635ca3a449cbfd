import numpy as np
import pytest

from mhmap.control.behaviour import (HoldPosition, HoldSlideTransition, HoldTransition, Output, compliance_merge,
                                     convergence_merge, precedence_merge, splice_merge)
from mhmap.control.stability import StabilityMonitor, segment_prescriptive_stable
from mhmap.config import StabilityConfig


def test_hold_transition_linear_100_steps():
    s, t = np.zeros(3), np.array([1.0, np.nan, -2.0])
    h = HoldTransition(s, t)
    outs = [h.step().alpha for _ in range(100)]
    assert not np.isnan(outs[0]).any()
    assert outs[0] == pytest.approx([0.01, 0.0, -0.02])
    assert outs[49] == pytest.approx([0.5, 0.0, -1.0])
    assert h.done and outs[-1] == pytest.approx([1.0, 0.0, -2.0])
    assert h.step().alpha == pytest.approx([1.0, 0.0, -2.0])
    assert list(h.step().bits) == [True, False, True]


def test_precedence_merge_first_non_null():
    a = Output.of([np.nan, 1.0, np.nan], bits=[0, 1, 0])
    b = Output.of([2.0, 3.0, np.nan], torque=[5, 5, 5])
    m = precedence_merge([a, b])
    assert m.alpha[:2] == pytest.approx([2.0, 1.0]) and np.isnan(m.alpha[2])
    assert list(m.bits) == [False, True, False]
    assert m.torque == pytest.approx([5, 5, 5])


def test_splice_merge_adds_at_splice_joint():
    a = Output.of([1.0, 2.0, 0.3, 9.0])
    b = Output.of([8.0, 8.0, 0.2, 4.0])
    m = splice_merge(a, b, 2)
    assert m.alpha == pytest.approx([1.0, 2.0, 0.5, 4.0])


def test_convergence_merge_limits_and_midpoint():
    a, b = np.zeros(40), np.ones(40)
    i = np.arange(40)
    assert convergence_merge(a, b, i, 60.0) == pytest.approx(np.ones(40), abs=1e-6)
    assert convergence_merge(a, b, i, -60.0) == pytest.approx(np.zeros(40), abs=1e-6)
    m = convergence_merge(a, b, i, 10.0)
    assert m[10] == pytest.approx(0.5) and m[0] > 0.99 and m[30] < 0.01


def test_hold_slide_transition_reaches_final_convergence():
    a, b = np.full(39, 0.5), np.zeros(39)
    i = np.arange(39)
    hst = HoldSlideTransition(a, b, i, 8, 20, steps=5)
    for _ in range(1000):
        out = hst.step()
        if hst.done:
            break
    assert hst.done
    assert out.alpha == pytest.approx(convergence_merge(a, b, i, 20))
    assert out.bits[:20].all()


def test_compliance_merge_and_hold_position():
    out = compliance_merge(HoldPosition(np.zeros(5), torque=75.0).step(), [1, 2], 0.0)
    assert out.torque == pytest.approx([75, 0, 0, 75, 75])
    assert not out.bits.any()


def test_stability_window_variance_and_hold():
    mon = StabilityMonitor(2, StabilityConfig(window=20, var_threshold=0.001, hold_time=0.05))
    rng = np.random.default_rng(0)
    for k in range(30):
        mon.update([0.0, rng.normal(0, 0.2)])
    assert mon.variance()[0] == 0.0 and mon.variance()[1] > 0.001
    st = mon.joint_stable()
    assert st[0] and not st[1]
    # a steady joint needs the window full and S_t of low variance
    mon2 = StabilityMonitor(1)
    for k in range(20 + 3):
        mon2.update([1.0])
    assert not mon2.joint_stable()[0]
    for k in range(2):
        mon2.update([1.0])
    assert mon2.joint_stable()[0]


def test_segment_prescriptive_mask():
    m = segment_prescriptive_stable(np.array([0, 1, 0, 0], bool))
    assert list(m) == [True, False, False, True, True]


def test_segment_local_stability_by_cumulative_sum_equals_the_slice_loop():
    """Local stability (5.10) is read every control tick; the cumulative-sum windows must give
    exactly the segment-by-segment slices of the reference, for any joint count and radius."""
    from mhmap.control.stability import _windows_all, segment_local_stable_ref
    rng = np.random.default_rng(7)
    for _ in range(500):
        n, r = int(rng.integers(1, 45)), int(rng.integers(0, 6))
        js = rng.random(n) < rng.random()
        assert np.array_equal(_windows_all(js, r), segment_local_stable_ref(js, r)), (n, r, js)
    mon = StabilityMonitor(39)
    mon.prime(np.zeros(39))
    mon.stable_for[[0, 17, 38]] = 0                   # three joints not yet stable
    got = mon.segment_local_stable(radius=1)
    assert np.array_equal(got, segment_local_stable_ref(mon.joint_stable(), 1))
    assert not got[:3].any() and got[3] and not got[16:20].any() and got[20] and not got[37:].any()


def test_window_variance_kernel_gives_numpys_bits():
    """The stability window's variance (eq. 5.8) runs every tick for two monitors; the numba
    kernel must equal numpy's ``buf[:k].var(axis=0)`` exactly, so stability decisions do not move."""
    from mhmap.control.stability import window_variance
    rng = np.random.default_rng(11)
    for _ in range(300):
        k = int(rng.integers(1, 21))
        buf = rng.normal(0.0, rng.uniform(1e-4, 1.0), (20, 39)) + rng.normal(0.0, 1.0, 39)
        assert np.array_equal(window_variance(buf, k), buf[:k].var(axis=0))
    mon = StabilityMonitor(39)
    for t in range(7):
        mon.update(np.full(39, 0.01 * t))
    assert np.array_equal(mon.variance(), mon.buf[:7].var(axis=0))

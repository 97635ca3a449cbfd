"""The benchmarks run end to end on small sizes and print their ratios (their figures are read
by people, not asserted: no timed asserts)."""
from types import SimpleNamespace

import pytest

KERNELS = ("match_pairs", "closest_indices", "closest_within", "closest_sample", "min_distance",
           "gicp_cost", "gn_normal", "gn_minimize")


def test_bench_kernels_prints_every_kernel_and_the_rooflines(capsys):
    from mhmap.bench.kernels import main
    assert main(SimpleNamespace(quick=True, seconds=1.0)) == 0
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if line.split() and line.split()[0] in KERNELS]
    assert sorted({r[0] for r in rows}) == sorted(KERNELS) and len(rows) == 2 * len(KERNELS)
    assert all(r[-1].endswith("x") and float(r[-1][:-1]) > 0 for r in rows)
    for name in ("closest_indices", "min_distance", "closest_within", "match_pairs"):
        assert f"roofline: {name}" in out
    assert "call floor:" in out


@pytest.mark.slow
def test_bench_filter_prints_the_worker_ratio(capsys):
    from mhmap.bench.filter import main
    assert main(SimpleNamespace(quick=True)) == 0
    out = capsys.readouterr().out
    assert "2 workers vs 1 (speed-up): 10: x" in out and "40: x" in out
    assert "the machine's 2-thread ceiling" in out and "update speed-up / ceiling: 10: " in out
    assert "2 workers vs 1, the fastest repetition of each (the machine at its best): 10: x" in out
    assert "profile of one 40 x 11 update" in out


def test_gait_bench_times_the_physics_and_puts_pybullet_back():
    """The gait bench's split of a tick: a wrapper counts and times stepSimulation while it is
    active and restores pybullet's own function afterwards; the control kernels report their
    reference's time beside theirs."""
    import pybullet
    from sim.bench.gait import _PhysicsTimer, control_kernels
    orig = pybullet.stepSimulation
    cid = pybullet.connect(pybullet.DIRECT)
    try:
        with _PhysicsTimer() as t:
            for _ in range(5):
                pybullet.stepSimulation(physicsClientId=cid)
        assert t.calls == 5 and t.seconds > 0
    finally:
        pybullet.disconnect(cid)
    assert pybullet.stepSimulation is orig
    rows = control_kernels(reps=20)
    assert [r[0] for r in rows] == ["segment local stability, 39 joints", "anchor-curve crossing, one angle"]
    assert all(new > 0 and ref > 0 for _, new, ref in rows)

"""The back-off-before-dead-end policy (control.backoff.StallBackoff): pure logic, no physics."""
import pytest

from mhmap.control.backoff import StallBackoff


def run(policy, statuses, poses=None, plan="f"):
    """Feed step statuses (one per planned step); returns the actions taken."""
    taken = []
    for i, st in enumerate(statuses):
        a = policy.action(plan)
        taken.append(a)
        pose = (0.0, 0.0, 0.0) if poses is None else poses[i]
        stages = {"catch_up": {}} if st == "catch_up" else {}
        policy.record(plan, a, "stalled" if st == "catch_up" else st, stages, pose)
    return "".join(taken)


def test_off_keeps_the_plan():
    assert run(StallBackoff(None), ["stalled"] * 6) == "ffffff"


def test_backs_off_after_consecutive_stalls_at_most_max_here_times():
    p = StallBackoff(2, max_here=2)
    # stall, stall -> back; re-approach stalls twice -> back; then the stall is taken as final
    got = run(p, ["stalled", "stalled", "ok", "stalled", "stalled", "ok", "stalled", "stalled", "stalled", "stalled"])
    assert got == "ffbffbffff"
    # a backward plan backs off forwards
    assert run(StallBackoff(1, max_here=1), ["stalled", "ok", "stalled"], plan="b") == "bfb"


def test_ok_steps_and_catch_ups_break_the_run_of_stalls():
    assert run(StallBackoff(2), ["stalled", "ok", "stalled", "catch_up", "stalled", "ok"]) == "ffffff"


def test_moving_on_resets_the_back_offs_of_a_place():
    p = StallBackoff(1, max_here=1, reset=1.0)
    poses = [(0, 0, 0), (-0.5, 0, 0), (0, 0, 0), (2.0, 0, 0), (2.0, 0, 0), (1.5, 0, 0)]
    # first place: one back-off, then its stall is final; 2 m further on a new place backs off again
    assert run(p, ["stalled", "ok", "stalled", "ok", "stalled", "ok"], poses) == "fbfffb"


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="after"):
        StallBackoff(0)
    with pytest.raises(ValueError, match="reset"):
        StallBackoff(2, reset=0.0)
    with pytest.raises(ValueError, match="planned action"):
        StallBackoff(2).action("x")


def test_from_gait_reads_the_recovery_section():
    from mhmap.config.gait import GaitConfig, RecoveryConfig
    p = StallBackoff.from_gait(GaitConfig())
    assert (p.after, p.max_here, p.reset) == (2, 2, 1.0)
    p = StallBackoff.from_gait(GaitConfig(recovery=RecoveryConfig(backoff=1, backoff_max=3, backoff_reset=0.5)))
    assert (p.after, p.max_here, p.reset) == (1, 3, 0.5)
    assert run(p, ["stalled", "ok"] * 4) == "fbfbfbff"
    assert StallBackoff.from_gait(GaitConfig(recovery=RecoveryConfig(backoff=None))).after is None

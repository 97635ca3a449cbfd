"""The odometer's σ per step class (mhmap.motion.step_sigma) and how the mapper reads it."""
from types import SimpleNamespace

import pytest

from mhmap.config import MhmapConfig, StepSigmaConfig
from mhmap.mapping.motion_noise import fit_gain, node_filter, node_params
from mhmap.motion.step_sigma import class_sigma, step_class

FREE = {"rest": {"status": "ok"}, "front_extend": {"status": "ok", "obstructed": False}, "short": False,
        "partial": False, "front_anchor": {"status": "ok"}}


@pytest.mark.parametrize("status,stages,expected", [
    ("ok", FREE, "ok"),
    ("ok", {**FREE, "front_extend": {"status": "stalled", "obstructed": True}}, "recovered"),
    ("ok", {**FREE, "partial": True}, "recovered"),
    ("ok", {**FREE, "short": True}, "recovered"),
    ("ok", {**FREE, "front_extend_retries": {"curl": {"status": "ok"}}}, "recovered"),
    ("ok", {**FREE, "catch_up": {"status": "ok"}}, "recovered"),
    ("slipped", FREE, "slipped"),
    ("stalled", {"front_extend": {"status": "stalled"}}, "stalled"),
    ("anchor_failed", {}, "anchor_failed"),
    ("timeout", {}, "stalled"),                      # an unknown status is a step that did not happen
])
def test_a_step_is_classed_by_what_the_gait_knows_of_it(status, stages, expected):
    assert step_class(status, stages) == expected


def test_a_free_step_after_a_recovered_or_slipped_one_is_classed_apart():
    assert step_class("ok", FREE, "recovered") == "after_recovery"
    assert step_class("ok", FREE, "slipped") == "after_recovery"
    assert step_class("ok", FREE, "ok") == "ok" and step_class("ok", FREE, None) == "ok"
    assert step_class("ok", {**FREE, "partial": True}, "recovered") == "recovered"


def test_the_walks_first_free_step_after_the_initial_anchor_is_classed_apart():
    assert step_class("ok", FREE, None, first=True) == "first"
    # what went wrong with it says more than its being first
    assert step_class("ok", {**FREE, "partial": True}, None, first=True) == "recovered"
    assert step_class("slipped", FREE, None, first=True) == "slipped"
    s_first, s_ok = class_sigma("first"), class_sigma("ok")
    assert s_first[0] > 3 * s_ok[0] and s_first[2] > 2 * s_ok[2] and s_first[1] >= s_ok[1]


def test_the_sigma_of_a_class_comes_from_the_configuration():
    cfg = StepSigmaConfig(recovered=(0.3, 0.2, 0.25))
    assert class_sigma("ok", cfg).tolist() == list(StepSigmaConfig().ok)
    assert class_sigma("recovered", cfg).tolist() == [0.3, 0.2, 0.25]
    with pytest.raises(ValueError, match="step class"):
        class_sigma("wobbly", cfg)


def test_a_recovered_step_widens_the_mappers_heading_gate_and_trusts_the_fit_more():
    cfg = MhmapConfig()
    loc = cfg.mapping.localize

    def rec(sigma):
        return SimpleNamespace(node=1, extra={"motion_sigma": list(sigma)})     # what the mapper reads of a record
    ok, rc = rec(StepSigmaConfig().ok), rec(StepSigmaConfig().recovered)
    assert node_params(rc, cfg, loc).motion_gate_theta > node_params(ok, cfg, loc).motion_gate_theta > loc.motion_gate_theta
    assert fit_gain(rc, cfg) > fit_gain(ok, cfg) > 0.5
    # the position terms follow a flagged step only (σx above 3 nominal σx)
    assert node_params(ok, cfg, loc).motion_gate == loc.motion_gate
    assert node_params(rc, cfg, loc).motion_gate == pytest.approx(loc.motion_gate * 0.27 / 0.03)
    assert node_filter(rc, cfg).icp_prior_sigma_arc == pytest.approx(cfg.filter.icp_prior_sigma_arc * 9.0)
    three = rec((0.09, 0.03, 0.06))                                              # synthetic motion noise x3
    assert node_params(three, cfg, loc).motion_gate == loc.motion_gate
    assert node_filter(three, cfg).icp_prior_sigma_arc == cfg.filter.icp_prior_sigma_arc

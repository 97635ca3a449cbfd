"""Curve ICP (section 6.2.2): full (x, y, θ) and (u, θ) along a host (6.2.1)."""
import math

import numpy as np
import pytest

from mhmap.config import ICPConfig
from mhmap.geometry.curves import Curve, resample_polyline
from mhmap.geometry.poses import compose, inverse, transform_points, wrap_angle
from mhmap.mapping.icp import (ICPError, host_frame, icp_full, icp_utheta, pose_from_utheta,
                               reference_point, utheta_from_pose)


def wavy(length=3.0, n=100, amp=0.5, k=1.5):
    t = np.linspace(0.0, length, 4 * n)
    return Curve(np.column_stack([t, amp * np.sin(k * t)]), spline=False, samples=n)


def test_full_recovers_known_offset_of_curve_on_itself():
    c = wavy()
    true = np.array([0.1, 0.1, 0.1])
    src = transform_points(inverse(true), c.points)      # src placed at `true` lies on c
    r = icp_full(c, src, (0.0, 0.0, 0.0))
    assert r.converged
    np.testing.assert_allclose(r.pose, true, atol=2e-3)
    assert r.n_matches >= 95
    assert r.cost < 1e-3


def test_full_with_noise_and_partial_overlap():
    rng = np.random.default_rng(7)
    host = wavy(length=5.0, n=200)
    part = resample_polyline(host.points[(host.dist > 1.0) & (host.dist < 3.0)], 80)
    part = part + rng.normal(0.0, 0.005, part.shape)
    true = np.array([1.8, 0.3, -0.4])
    src = transform_points(inverse(true), part)
    r = icp_full(host, src, compose(true, [0.08, -0.06, 0.08]))
    assert r.converged
    np.testing.assert_allclose(r.pose[:2], true[:2], atol=0.03)
    assert abs(wrap_angle(r.pose[2] - true[2])) < 0.02


def _partial(host, a0, a1, n=100):
    seg = resample_polyline(host.points[(host.dist >= a0) & (host.dist <= a1)], n)
    frame = host.point_at(0.5 * (a0 + a1))               # source frame at the segment middle
    return transform_points(inverse(frame), seg), frame


def test_utheta_partial_overlap_on_longer_host():
    host = Curve(np.column_stack([np.linspace(0, 6, 400), 0.6 * np.sin(1.1 * np.linspace(0, 6, 400))]),
                 spline=False, samples=240)
    src, frame = _partial(host, 2.0, 4.5)
    guess = compose(frame, [0.25, -0.1, 0.15])
    r = icp_utheta(host, src, guess)
    assert r.converged and r.arc is not None
    assert r.arc == pytest.approx(3.25, abs=0.02)
    assert abs(r.dtheta) < 0.01
    np.testing.assert_allclose(r.pose[:2], frame[:2], atol=0.02)
    assert abs(wrap_angle(r.pose[2] - frame[2])) < 0.01


def test_utheta_from_arc_start_and_extension_past_host_end():
    # the source covers the last 1.5 m of the host and runs 0.6 m straight past its end
    host = wavy(length=4.0, n=160, amp=0.4, k=1.7)
    ext = np.array([host_frame(host, a)[:2] for a in np.linspace(host.length - 1.5, host.length + 0.6, 100)])
    frame = host_frame(host, host.length - 0.45)
    src = transform_points(inverse(frame), ext)
    r = icp_utheta(host, src, arc0=host.length - 0.7, dtheta0=0.1)
    assert r.converged
    assert r.arc == pytest.approx(host.length - 0.45, abs=0.02)
    np.testing.assert_allclose(r.pose[:2], frame[:2], atol=0.02)
    assert abs(wrap_angle(r.pose[2] - frame[2])) < 0.02


def test_pose_utheta_round_trip():
    host = wavy()
    _, ref = reference_point(transform_points([0.3, 0.1, 0.2], wavy(1.0, 40).points))
    pose = pose_from_utheta(host, 1.3, 0.2, ref)
    arc, dth = utheta_from_pose(host, pose, ref)
    assert arc == pytest.approx(1.3, abs=host.length / 99)
    assert dth == pytest.approx(0.2, abs=0.05)


def test_no_overlap_reports_no_matches():
    c = wavy()
    r = icp_full(c, c.points + 50.0, (0.0, 0.0, 0.0))
    assert r.n_matches == 0 and math.isinf(r.cost) and not r.converged


def test_directed_config_refuses_reversed_curve():
    c = wavy()
    rev = c.points[::-1].copy()
    assert icp_full(c, rev, (0, 0, 0), ICPConfig(directed_tangents=True)).n_matches == 0
    assert icp_full(c, rev, (0, 0, 0)).n_matches >= 95


def test_bad_input_is_refused():
    with pytest.raises(ICPError, match="source"):
        icp_full(wavy(), np.zeros((5, 3)), (0, 0, 0))
    with pytest.raises(ICPError, match="init_pose"):
        icp_full(wavy(), wavy().points, (0, 0))
    with pytest.raises(ICPError, match="init_pose or arc0"):
        icp_utheta(wavy(), wavy().points)


# ---------------------------------------------------------------- naive / axis baselines (6.2, 6.3)

def _synthetic_nodes(seed=0, n=12, true_step=0.4):
    """Front/back node pairs along a wavy pipe centreline; true step 0.4 m (the naive guess is 0.5)."""
    from mhmap.mapping.naive import NodeCurve
    t = np.linspace(0, 12, 2400)
    centre = Curve(np.column_stack([t, 0.6 * np.sin(1.3 * t)]), spline=False, samples=1200)
    rng = np.random.default_rng(seed)
    nodes, truth, s = [], [], 2.0
    for k in range(n):
        if k % 2 == 0 and k > 0:
            s += true_step
        fr = centre.point_at(s) + rng.normal(0.0, [0.02, 0.02, 0.05])
        sweep = "front" if k % 2 == 0 else "back"
        lo, hi = (-1.0, 1.6) if sweep == "front" else (-1.6, 1.0)
        seg = resample_polyline(centre.points[(centre.dist >= s + lo) & (centre.dist <= s + hi)], 80)
        curve = transform_points(inverse(fr), seg) + rng.normal(0.0, 0.003, (80, 2))
        nodes.append(NodeCurve("f" if (k % 2 == 0 and k > 0) else "0", sweep, curve))
        truth.append(fr)
    return nodes, np.array(truth)


def _placed_axis(poses, nodes, join: float = 0.2) -> np.ndarray:
    """Stand-in map axis from the placed curves alone (the shipped AxisMapper uses the skeleton
    of the placed hulls): node 0's curve, extended at either end by later curves passing within
    ``join`` of that end."""
    from mhmap.mapping.icp import curve_arrays
    chain = transform_points(poses[0], curve_arrays(nodes[0].curve)[0])
    for p, n in zip(poses[1:], nodes[1:]):
        c = transform_points(p, curve_arrays(n.curve)[0])
        d = np.hypot(*(c - chain[-1]).T)
        i = int(np.argmin(d))
        if d[i] < join and i < len(c) - 1:
            chain = np.vstack([chain, c[i + 1:]])
        d = np.hypot(*(c - chain[0]).T)
        i = int(np.argmin(d))
        if d[i] < join and i > 0:
            chain = np.vstack([c[:i], chain])
    return chain


def test_naive_and_axis_baselines_track_a_featured_pipe():
    """Algorithms 7 and 8 node by node (naive_pose / axis_pose, which NaiveMapper / AxisMapper run)."""
    from mhmap.geometry.poses import relative
    from mhmap.mapping.axis import axis_pose
    from mhmap.mapping.naive import naive_pose
    nodes, truth = _synthetic_nodes()
    naive, axis, parents = [truth[0]], [truth[0]], [-1]
    for k in range(1, len(nodes)):
        x, _, j = naive_pose(nodes, naive, k)
        naive.append(x)
        parents.append(j)
        axis.append(axis_pose(nodes, axis, k, _placed_axis(axis, nodes[:k]))[0])
    naive, axis = np.array(naive), np.array(axis)
    assert parents[:5] == [-1, 0, 0, 2, 2]                # in-place to k-1, step to the last same-sweep node
    e_naive = np.hypot(*(naive[:, :2] - truth[:, :2]).T)
    e_axis = np.hypot(*(axis[:, :2] - truth[:, :2]).T)
    assert e_naive.max() < 0.3                            # drifts along the pipe (6.2.4) but stays on it
    assert e_axis.mean() < 0.1
    for k in range(1, len(nodes), 2):                     # in-place constraints are tight
        rel_t = relative(truth[k - 1], truth[k])
        rel_e = relative(naive[k - 1], naive[k])
        assert np.hypot(*(rel_t - rel_e)[:2]) < 0.04
    with pytest.raises(ICPError, match="node 3 needs nodes 0..2 placed"):
        naive_pose(nodes, naive[:2], 3)


# ---------------------------------------------------------------- Gauss-Newton (default) vs Nelder-Mead

@pytest.mark.parametrize("true", [(0.1, 0.1, 0.1), (-0.12, 0.05, -0.15)])
def test_gn_and_nm_recover_known_offset_full(true):
    c = wavy()
    true = np.array(true)
    src = transform_points(inverse(true), c.points)
    res = {m: icp_full(c, src, (0.0, 0.0, 0.0), method=m) for m in ("gn", "gn_ref", "nm")}
    for m, r in res.items():
        assert r.converged, m
        np.testing.assert_allclose(r.pose, true, atol=2e-3, err_msg=m)
    np.testing.assert_allclose(res["gn"].pose, res["nm"].pose, atol=5e-4)
    np.testing.assert_allclose(res["gn"].pose, res["gn_ref"].pose, atol=1e-9)
    assert res["gn"].cost == pytest.approx(res["nm"].cost, rel=0.05, abs=1e-4)


def test_gn_and_nm_agree_utheta_partial_overlap_on_longer_host():
    host = Curve(np.column_stack([np.linspace(0, 6, 400), 0.6 * np.sin(1.1 * np.linspace(0, 6, 400))]),
                 spline=False, samples=240)
    src, frame = _partial(host, 2.0, 4.5)
    guess = compose(frame, [0.2, 0.08, -0.12])
    res = {m: icp_utheta(host, src, guess, method=m) for m in ("gn", "gn_ref", "nm")}
    for m, r in res.items():
        assert r.converged, m
        assert r.arc == pytest.approx(3.25, abs=0.02), m
        np.testing.assert_allclose(r.pose[:2], frame[:2], atol=0.02, err_msg=m)
        assert abs(wrap_angle(r.pose[2] - frame[2])) < 0.01, m
    assert res["gn"].arc == pytest.approx(res["nm"].arc, abs=2e-3)
    assert res["gn"].dtheta == pytest.approx(res["nm"].dtheta, abs=2e-3)
    assert res["gn"].arc == pytest.approx(res["gn_ref"].arc, abs=1e-9)
    assert res["gn"].n_matches == res["nm"].n_matches


def test_gn_and_nm_agree_on_extension_past_host_end():
    host = wavy(length=4.0, n=160, amp=0.4, k=1.7)
    ext = np.array([host_frame(host, a)[:2] for a in np.linspace(host.length - 1.5, host.length + 0.6, 100)])
    frame = host_frame(host, host.length - 0.45)
    src = transform_points(inverse(frame), ext)
    gn = icp_utheta(host, src, arc0=host.length - 0.7, dtheta0=0.1)
    nm = icp_utheta(host, src, arc0=host.length - 0.7, dtheta0=0.1, method="nm")
    assert gn.converged and nm.converged
    assert gn.arc == pytest.approx(host.length - 0.45, abs=0.02)
    assert gn.arc == pytest.approx(nm.arc, abs=5e-3)
    np.testing.assert_allclose(gn.pose[:2], nm.pose[:2], atol=5e-3)


def test_utheta_many_equals_single_calls():
    from mhmap.mapping.icp import icp_utheta_many
    host = Curve(np.column_stack([np.linspace(0, 6, 400), 0.6 * np.sin(1.1 * np.linspace(0, 6, 400))]),
                 spline=False, samples=240)
    src, frame = _partial(host, 2.0, 4.5)
    starts = np.array([[3.0, 0.1], [3.4, -0.1], [3.25, 0.0]])
    many = icp_utheta_many(host, src, starts)
    for (u, th), r in zip(starts, many):
        one = icp_utheta(host, src, arc0=u, dtheta0=th)
        np.testing.assert_array_equal(r.pose, one.pose)
        assert (r.arc, r.dtheta, r.iterations, r.converged, r.n_matches) == \
               (one.arc, one.dtheta, one.iterations, one.converged, one.n_matches)
    poses = [compose(frame, d) for d in ([0.1, 0.05, 0.1], [-0.2, 0.0, -0.05])]
    by_pose = icp_utheta_many(host, src, np.array(poses))
    for p, r in zip(poses, by_pose):
        np.testing.assert_array_equal(r.pose, icp_utheta(host, src, p).pose)
    with pytest.raises(ICPError, match="inits"):
        icp_utheta_many(host, src, np.zeros((2, 4)))


def test_unknown_method_is_refused():
    with pytest.raises(ICPError, match="method"):
        icp_full(wavy(), wavy().points, (0, 0, 0), method="lbfgs")


def test_gn_stops_on_a_match_cycle_where_nm_runs_to_max_iter():
    """Noisy source in (u, θ): the match set toggles between two sets (cost alternates by more
    than cost_tol); GN detects the exact 2-cycle and stops, at NM's answer to 0.1 mm."""
    t = np.linspace(0.0, 6.0, 1200)
    host = Curve(np.column_stack([t, 0.5 * np.sin(1.3 * t)]), spline=False, samples=200)
    src, frame = _partial(host, 1.5, 4.5, 100)
    src = src + np.random.default_rng(0).normal(0.0, 0.005, src.shape)
    guess = compose(frame, [0.1, -0.1, 0.1])
    gn = icp_utheta(host, src, guess)
    nm = icp_utheta(host, src, guess, method="nm")
    assert not nm.converged and nm.iterations == ICPConfig().max_iter
    assert not gn.converged and gn.iterations < 15
    np.testing.assert_allclose(gn.pose[:2], nm.pose[:2], atol=1e-4)
    assert np.hypot(*(gn.pose[:2] - frame[:2])) < 0.02
    ref = icp_utheta(host, src, guess, method="gn_ref")
    assert ref.iterations == gn.iterations
    np.testing.assert_allclose(ref.pose, gn.pose, atol=1e-9)


def test_motion_prior_holds_arc_in_featureless_pipe_and_keeps_heading():
    """8.6 motion prior: on a straight featureless host the (u, θ) fit is free along the pipe;
    with the prior it stays near the predicted arc, while the heading is still set by the data.
    Without prior_sigma the result is the plain fit (default off)."""
    rng = np.random.default_rng(11)
    xs = np.linspace(0.0, 6.0, 121)
    host = Curve(np.column_stack([xs, 0.003 * rng.standard_normal(len(xs))]), spline=False, samples=121)
    src = np.column_stack([np.linspace(-2.0, 2.0, 81), np.zeros(81)])      # frame origin = its middle
    true_heading = 0.02
    start = (3.5, true_heading + 0.03)         # prediction: 0.5 m off along, heading off by 0.03
    plain = icp_utheta(host, src, arc0=start[0], dtheta0=start[1])
    assert plain.dtheta == pytest.approx(icp_utheta(host, src, arc0=start[0], dtheta0=start[1],
                                                    prior_sigma=None).dtheta, abs=0)
    with_prior = icp_utheta(host, src, arc0=start[0], dtheta0=start[1], prior=(3.0, start[1]),
                            prior_sigma=(0.05, 0.04))
    # pulled to the prior's arc (the fixed-match along-pipe term of each iteration slows it)
    assert abs(with_prior.arc - 3.0) < 0.06 < abs(plain.arc - 3.0)
    # heading: the host is straight (heading ≈ 0), so the data pull dtheta to ≈ 0, not the prior's 0.05
    assert abs(with_prior.dtheta) < 0.01
    gn = icp_utheta(host, src, arc0=start[0], dtheta0=start[1], prior=(3.0, start[1]), prior_sigma=(0.05, 0.04),
                    method="gn_ref")
    np.testing.assert_allclose(gn.pose, with_prior.pose, atol=1e-9)
    full = icp_full(host, src, (3.4, 0.05, 0.04), prior=(3.0, 0.0, 0.04), prior_sigma=(0.05, 0.05, 0.04))
    assert abs(full.pose[0] - 3.0) < 0.06 and abs(full.pose[1]) < 0.01 and abs(full.pose[2]) < 0.01
    with pytest.raises(ICPError, match="prior_sigma"):
        icp_utheta(host, src, arc0=3.0, prior_sigma=(0.05,))
    with pytest.raises(ICPError, match="prior_sigma"):
        icp_utheta(host, src, arc0=3.0, prior_sigma=(0.05, 0.04), method="nm")

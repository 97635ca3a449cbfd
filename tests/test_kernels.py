"""numba kernels of curve registration agree with their numpy references (seeded random curves)."""
import math

import numpy as np
import pytest

from mhmap.geometry.curves import resample_polyline, tangent_angles
from mhmap.mapping import kernels as K
from mhmap.mapping import kernels_ref as R


def random_curve(rng, n, step=0.05):
    heading = np.cumsum(rng.normal(0.0, 0.25, n))
    pts = np.cumsum(step * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0)
    return resample_polyline(pts, n)


def pair(rng, na, nb):
    a = random_curve(rng, na)
    b = resample_polyline(a[rng.integers(0, na // 3):], nb) + rng.normal(0.0, 0.04, (nb, 2))
    return a, tangent_angles(a), b, tangent_angles(b)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("period", [math.pi, 2 * math.pi])
def test_match_pairs_equal(seed, period):
    rng = np.random.default_rng(seed)
    a, aa, b, ab = pair(rng, 60 + 10 * seed, 80)
    if seed % 2:                          # reversed B: only the undirected gate matches it
        b, ab = b[::-1].copy(), tangent_angles(b[::-1])
    got = K.match_pairs(a, aa, b, ab, 0.2, math.pi / 4, period)
    ref = R.match_pairs(a, aa, b, ab, 0.2, math.pi / 4, period)
    assert got.dtype == np.int64 and got.shape[1] == 2
    np.testing.assert_array_equal(got, ref)
    if period == math.pi:
        assert len(got) > 20              # a real overlap was matched
    # no duplicate pairs
    assert len({tuple(p) for p in got}) == len(got)
    # gates hold
    d = np.hypot(*(a[got[:, 0]] - b[got[:, 1]]).T)
    assert np.all(d <= 0.2)
    dang = np.abs(R.wrap_period(aa[got[:, 0]] - ab[got[:, 1]], period))
    assert np.all(dang <= math.pi / 4)


@pytest.mark.parametrize("seed", range(8))
def test_match_pairs_on_grid_equal_match_pairs(seed):
    """The one-pass grid matching gives match_pairs' pairs: random overlaps, points on a lattice
    (equal distances: the ties go to the lowest index both ways), a source with non-finite
    points, a source far from the host and an empty source."""
    rng = np.random.default_rng(seed)
    a, aa, b, ab = pair(rng, 60 + 10 * seed, 80)
    cases = [(a, aa, b, ab)]
    lat = np.round(a / 0.05) * 0.05                       # lattice: many equal distances
    blat = np.round(b / 0.05) * 0.05
    cases.append((lat, tangent_angles(a), blat, tangent_angles(b)))
    bn = b.copy()
    bn[rng.integers(0, len(b), 5)] = np.nan
    cases.append((a, aa, bn, ab))
    cases.append((a, aa, b + 50.0, ab))
    cases.append((a, aa, np.zeros((0, 2)), np.zeros(0)))
    for ha, hang, s, sang in cases:
        for period in (math.pi, 2 * math.pi):
            grid = K.host_grid(ha, 0.2)
            got = K.match_pairs_on_grid(ha, hang, grid, s, sang, 0.2, math.pi / 4, period)
            ref = K.match_pairs(ha, hang, s, sang, 0.2, math.pi / 4, period)
            np.testing.assert_array_equal(got, ref)
    assert len(K.match_pairs_on_grid(a, aa, K.host_grid(a, 0.2), b, ab, 0.2, math.pi / 4, math.pi)) > 20


def test_directed_gate_rejects_reversed_curve():
    rng = np.random.default_rng(11)
    a = random_curve(rng, 80)
    r = a[::-1].copy()
    assert len(K.match_pairs(a, tangent_angles(a), r, tangent_angles(r), 0.2, math.pi / 4, 2 * math.pi)) == 0
    assert len(K.match_pairs(a, tangent_angles(a), r, tangent_angles(r), 0.2, math.pi / 4, math.pi)) >= 80


def test_no_match_far_apart():
    rng = np.random.default_rng(3)
    a, aa, b, ab = pair(rng, 40, 40)
    b = b + 100.0
    got = K.match_pairs(a, aa, b, ab, 0.2, math.pi / 4, math.pi)
    ref = R.match_pairs(a, aa, b, ab, 0.2, math.pi / 4, math.pi)
    assert got.shape == ref.shape == (0, 2)
    assert K.gicp_cost(a, aa, b, ab, np.zeros(3), got, 0.05, 0.001) == 0.0
    assert R.gicp_cost(a, aa, b, ab, np.zeros(3), ref, 0.05, 0.001) == 0.0


@pytest.mark.parametrize("seed", range(6))
def test_closest_indices_equal(seed):
    rng = np.random.default_rng(100 + seed)
    a, _, b, _ = pair(rng, 50, 70)
    gi, gd = K.closest_indices(a, b)
    ri, rd = R.closest_indices(a, b)
    np.testing.assert_array_equal(gi, ri)
    np.testing.assert_allclose(gd, rd, rtol=1e-12, atol=1e-15)
    brute = np.min(np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1]), axis=1)
    np.testing.assert_allclose(gd, brute, rtol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_gicp_cost_equal(seed):
    rng = np.random.default_rng(200 + seed)
    a, aa, b, ab = pair(rng, 70, 60)
    pose = rng.normal(0.0, [0.1, 0.1, 0.2])
    pairs = K.match_pairs(a, aa, b, ab, 0.2, math.pi / 4, math.pi)
    got = K.gicp_cost(a, aa, b, ab, pose, pairs, 0.05, 0.001)
    ref = R.gicp_cost(a, aa, b, ab, pose, pairs, 0.05, 0.001)
    assert got > 0.0
    assert got == pytest.approx(ref, rel=1e-10)


def test_gicp_cost_one_pair_by_hand():
    # one pair: a at origin with tangent 0, b at (0, 0.1) tangent 0, identity pose:
    # M = 2 diag(0.05, 0.001), d = (0, -0.1) -> cost = 0.01 / 0.002 = 5
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([[0.0, 0.1], [1.0, 0.1]])
    z = np.zeros(2)
    pairs = np.array([[0, 0]])
    assert K.gicp_cost(a, z, b, z, np.zeros(3), pairs, 0.05, 0.001) == pytest.approx(5.0)
    assert R.gicp_cost(a, z, b, z, np.zeros(3), pairs, 0.05, 0.001) == pytest.approx(5.0)
    # the same offset along the tangent costs 50x less
    b2 = np.array([[0.1, 0.0], [1.1, 0.0]])
    assert K.gicp_cost(a, z, b2, z, np.zeros(3), pairs, 0.05, 0.001) == pytest.approx(0.1)


def test_tangent_covariance_is_rotated_diag():
    c = R.tangent_covariances(np.array([math.pi / 2]), 0.05, 0.001)[0]
    np.testing.assert_allclose(c, [[0.001, 0.0], [0.0, 0.05]], atol=1e-15)


# ---------------------------------------------------------------- Gauss-Newton / LM step of eq. 6.5

def _host(rng, n=120):
    from mhmap.geometry.curves import Curve
    return Curve(random_curve(rng, n), spline=False, samples=n)


def _gn_case(seed):
    rng = np.random.default_rng(300 + seed)
    a, aa, b, ab = pair(rng, 90, 60)
    pose = rng.normal(0.0, [0.03, 0.03, 0.05])
    pairs = K.interior_pairs(K.match_pairs(a, aa, b, ab, 0.2, math.pi / 4, math.pi), len(a), len(b))
    return rng, a, aa, b, ab, pose, pairs


@pytest.mark.parametrize("seed", range(4))
def test_gicp_weights_equal_and_consistent_with_cost(seed):
    _, a, aa, b, ab, pose, pairs = _gn_case(seed)
    w = K.gicp_weights(aa, ab, pose[2], pairs, 0.05, 0.001)
    np.testing.assert_allclose(w, R.gicp_weights(aa, ab, pose[2], pairs, 0.05, 0.001), rtol=1e-10)
    # weights taken at the pose's own θ reproduce eq. 6.5 exactly
    assert K.weighted_cost(a, b, pose, pairs, w) == pytest.approx(
        K.gicp_cost(a, aa, b, ab, pose, pairs, 0.05, 0.001), rel=1e-10)
    assert R.weighted_cost(a, b, pose, pairs, w) == pytest.approx(K.weighted_cost(a, b, pose, pairs, w), rel=1e-10)


def _fd_jac(f, p, h=1e-6):
    cols = []
    for q in range(len(p)):
        e = np.zeros(len(p))
        e[q] = h
        cols.append((f(p + e) - f(p - e)) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("seed", range(4))
def test_host_pose_jac_matches_pose_from_utheta_and_finite_differences(seed):
    from mhmap.mapping.icp import pose_from_utheta
    from mhmap.geometry.poses import inverse
    rng = np.random.default_rng(400 + seed)
    host = _host(rng)
    unwrapped = np.unwrap(host.angles)
    ref = np.array([0.1, -0.05, 0.3])
    inv_ref = inverse(ref)
    for u in (-0.4, 0.013, 0.37 * host.length, host.length - 0.02, host.length + 0.5):
        p = np.array([u, rng.normal(0.0, 0.2)])
        pose, jac = K.host_pose_jac(host.points, host.dist, unwrapped, inv_ref, p)
        rp, rj = R.host_pose_jac(host.points, host.dist, unwrapped, inv_ref, p)
        np.testing.assert_allclose(pose, rp, atol=1e-12)
        np.testing.assert_allclose(jac, rj, atol=1e-12)
        np.testing.assert_allclose(pose, pose_from_utheta(host, u, p[1], ref, unwrapped), atol=1e-12)
        fd = _fd_jac(lambda q: K.host_pose_jac(host.points, host.dist, unwrapped, inv_ref, q)[0], p)
        np.testing.assert_allclose(jac, fd, atol=1e-5)


@pytest.mark.parametrize("seed", range(4))
def test_gn_normal_equal_and_analytic(seed):
    _, a, aa, b, ab, pose, pairs = _gn_case(seed)
    w = K.gicp_weights(aa, ab, pose[2], pairs, 0.05, 0.001)
    H, g, c = K.gn_normal(a, b, pose, np.eye(3), pairs, w)
    rH, rg, rc = R.gn_normal(a, b, pose, np.eye(3), pairs, w)
    np.testing.assert_allclose(H, rH, rtol=1e-10, atol=1e-8)
    np.testing.assert_allclose(g, rg, rtol=1e-10, atol=1e-8)
    assert c == pytest.approx(rc, rel=1e-10)
    # gradient of the fixed-weight cost is 2 g; GN Hessian 2 H (exact in x, y: the cost is quadratic there)
    grad = _fd_jac(lambda p: np.array(K.weighted_cost(a, b, p, pairs, w)), pose)
    np.testing.assert_allclose(2 * g, grad, rtol=1e-5, atol=1e-4)
    hess_xy = _fd_jac(lambda p: K.gn_normal(a, b, p, np.eye(3), pairs, w)[1], pose)
    np.testing.assert_allclose(H[:2, :2], hess_xy[:2, :2], rtol=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_solve_small_equals_numpy(seed):
    rng = np.random.default_rng(500 + seed)
    for n in (2, 3):
        A = rng.normal(size=(n, n)) + n * np.eye(n)
        r = rng.normal(size=n)
        np.testing.assert_allclose(K.solve_small(A, r), np.linalg.solve(A, r), rtol=1e-12)
    assert np.all(np.isnan(K.solve_small(np.zeros((2, 2)), np.ones(2))))


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("mode", [0, 1])
def test_gn_minimize_step_equals_reference(seed, mode):
    """One ICP iteration's LM minimization (matches and weights fixed): kernel == numpy twin,
    and it lowers the fixed-weight cost."""
    from mhmap.geometry.poses import inverse
    rng = np.random.default_rng(600 + seed)
    host = _host(rng, 150)
    a, aa = host.points, host.angles
    unwrapped = np.unwrap(aa)
    seg = resample_polyline(a[30:110], 60)
    ref_pt = np.array([*seg[30], aa[70]])              # source frame, near host sample 70
    b = np.column_stack([np.cos(-ref_pt[2]) * (seg[:, 0] - ref_pt[0]) - np.sin(-ref_pt[2]) * (seg[:, 1] - ref_pt[1]),
                         np.sin(-ref_pt[2]) * (seg[:, 0] - ref_pt[0]) + np.cos(-ref_pt[2]) * (seg[:, 1] - ref_pt[1])])
    ab = tangent_angles(b)
    inv_ref = inverse(np.array([0.0, 0.0, 0.0]))      # (u, θ) places the source frame itself
    if mode == 0:
        p0 = np.array([ref_pt[0], ref_pt[1], ref_pt[2]]) + rng.normal(0.0, [0.05, 0.05, 0.05])
    else:
        p0 = np.array([host.dist[70] + rng.normal(0.0, 0.1), rng.normal(0.0, 0.05)])
    pose0, _ = K.params_pose_jac(mode, p0, a, host.dist, unwrapped, inv_ref)
    c, s = math.cos(pose0[2]), math.sin(pose0[2])
    tb = np.column_stack([pose0[0] + c * b[:, 0] - s * b[:, 1], pose0[1] + s * b[:, 0] + c * b[:, 1]])
    pairs = K.interior_pairs(K.match_pairs(a, aa, tb, ab + pose0[2], 0.2, math.pi / 4, math.pi), len(a), len(b))
    assert len(pairs) > 30
    w = K.gicp_weights(aa, ab, pose0[2], pairs, 0.05, 0.001)
    kp, kc = K.gn_minimize(a, b, p0, mode, a, host.dist, unwrapped, inv_ref, pairs, w, 1e-4)
    rp, rc = R.gn_minimize(a, b, p0, mode, a, host.dist, unwrapped, inv_ref, pairs, w, 1e-4)
    np.testing.assert_allclose(kp, rp, atol=1e-9)
    assert kc == pytest.approx(rc, rel=1e-8, abs=1e-10)
    assert kc < K.weighted_cost(a, b, pose0, pairs, w)
    # the full loops agree too
    args = (mode, host.dist, unwrapped, inv_ref, 0.2, math.pi / 4, math.pi, 0.05, 0.001, 50, 1e-4)
    kl = K.icp_gn(a, aa, b, ab, p0, *args)
    rl = R.icp_gn(a, aa, b, ab, p0, *args)
    np.testing.assert_allclose(kl[0], rl[0], atol=1e-9)
    assert kl[1:] == rl[1:]
    # and the batched entry equals single calls
    many = K.icp_gn_many(a, aa, b, ab, np.stack([p0, p0 * 1.01]), *args)
    np.testing.assert_allclose(many[0][0], kl[0], atol=0)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("mode", [0, 1])
def test_prior_kernels_equal_reference_and_zero_prior_is_plain(seed, mode):
    """The MAP motion prior (8.6) in the LM/ICP kernels: kernel == numpy twin with a prior, the
    prior's normal-equation terms match finite differences, and zero weights give the plain loop."""
    rng = np.random.default_rng(700 + seed)
    host = _host(rng, 150)
    a, aa = host.points, host.angles
    unwrapped = np.unwrap(aa)
    b = resample_polyline(a[30:110], 60) - a[70]
    ab = tangent_angles(b)
    inv_ref = np.zeros(3)
    if mode == 0:
        p0 = np.array([a[70, 0], a[70, 1], 0.0]) + rng.normal(0.0, [0.05, 0.05, 0.05])
        pw = np.array([1 / 0.05 ** 2, 1 / 0.05 ** 2, 1 / 0.03 ** 2])
    else:
        p0 = np.array([host.dist[70] + rng.normal(0.0, 0.1), rng.normal(0.0, 0.05)])
        pw = np.array([1 / 0.05 ** 2, 1 / 0.03 ** 2])
    centre = p0 + rng.normal(0.0, 0.02, p0.shape)
    # prior terms: cost, gradient (g is half the gradient) and Hessian diagonal
    H, g = np.zeros((len(p0), len(p0))), np.zeros(len(p0))
    c = K.add_prior(p0, centre, pw, H, g)
    Hr, gr = np.zeros_like(H), np.zeros_like(g)
    assert R.add_prior(p0, centre, pw, Hr, gr) == pytest.approx(c, rel=1e-12)
    np.testing.assert_allclose(g, gr, rtol=1e-12)
    np.testing.assert_allclose(H, np.diag(pw))
    fd = _fd_jac(lambda p: np.array(K.prior_cost(p, centre, pw)), p0)
    np.testing.assert_allclose(0.5 * fd.reshape(-1), g, rtol=1e-5, atol=1e-6)
    args = (mode, host.dist, unwrapped, inv_ref, 0.2, math.pi / 4, math.pi, 0.05, 0.001, 50, 1e-4)
    kl = K.icp_gn_prior(a, aa, b, ab, p0, *args, centre, pw)
    rl = R.icp_gn_prior(a, aa, b, ab, p0, *args, centre, pw)
    np.testing.assert_allclose(kl[0], rl[0], atol=1e-9)
    assert kl[1:] == rl[1:]
    many = K.icp_gn_many_prior(a, aa, b, ab, np.stack([p0, p0 * 1.01]), *args, centre, pw)
    np.testing.assert_allclose(many[0][0], kl[0], atol=0)
    z = np.zeros_like(pw)
    np.testing.assert_allclose(K.icp_gn_prior(a, aa, b, ab, p0, *args, centre, z)[0], K.icp_gn(a, aa, b, ab, p0, *args)[0],
                               atol=0)


@pytest.mark.parametrize("seed", range(3))
def test_icp_full_prior_is_the_loop_then_the_placed_cost(seed):
    """kernels.icp_full_prior (one call: the full-pose loop, θ wrapped, the eq. 6.5 cost at the
    result on the same host bucketing) equals the loop followed by placed_cost, and its numpy twin."""
    rng = np.random.default_rng(900 + seed)
    host = _host(rng, 150)
    a, aa = host.points, host.angles
    b = resample_polyline(a[30:110], 60) - a[70]
    ab = tangent_angles(b)
    p0 = np.array([a[70, 0], a[70, 1], 2 * math.pi * (seed - 1)]) + rng.normal(0.0, [0.05, 0.05, 0.05])
    pw = np.array([1 / 0.05 ** 2, 1 / 0.05 ** 2, 1 / 0.03 ** 2]) * (seed != 2)      # seed 2: no prior
    gate = (0.2, math.pi / 4, math.pi)
    pose, it, conv, cost, n = K.icp_full_prior(a, aa, b, ab, p0, *gate, 0.05, 0.001, 50, 1e-4, p0, pw)
    p, it2, conv2 = K.icp_gn_prior(a, aa, b, ab, p0, 0, np.empty(0), np.empty(0), np.zeros(3), *gate, 0.05, 0.001,
                                   50, 1e-4, p0, pw)
    assert (it, conv) == (it2, conv2) and -math.pi < pose[2] <= math.pi
    np.testing.assert_allclose(pose[:2], p[:2], atol=0)
    assert math.cos(pose[2]) == pytest.approx(math.cos(p[2]), abs=1e-12)
    c2, n2 = K.placed_cost(a, aa, b, ab, pose, *gate, 0.05, 0.001)
    assert (cost, n) == (c2, n2) and n > 0
    ref = R.icp_full_prior(a, aa, b, ab, p0, *gate, 0.05, 0.001, 50, 1e-4, p0, pw)
    np.testing.assert_allclose(ref[0], pose, atol=1e-9)
    assert ref[1:3] == (it, conv) and ref[3] == pytest.approx(cost, rel=1e-9) and ref[4] == n


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 127, 128, 129, 255, 256, 1000, 4099])
def test_pairwise_sum_is_numpys_sum_bit_for_bit(n):
    x = np.random.default_rng(n).normal(size=n) * 10.0 ** np.random.default_rng(n + 1).integers(-3, 4, n)
    assert K.pairwise_sum(x) == x.sum()


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("period", [math.pi, 2 * math.pi])
def test_overlap_metrics_equal_reference(seed, period):
    rng = np.random.default_rng(seed)
    for t in range(20):
        a, aa, b, ab = pair(rng, int(rng.integers(10, 200)), int(rng.integers(10, 150)))
        pose = rng.normal(0.0, [0.1, 0.1, 0.15]) if t % 4 else np.zeros(3)
        args = (a, aa, b, ab, pose, 0.2, math.pi / 4, period, 0.2, 0.0025, 0.0004)
        k, r = K.overlap_metrics(*args), R.overlap_metrics(*args)
        assert k[0] == r[0] and k[1] == r[1] and k[2] == r[2] and k[4] == r[4]   # bit for bit
        assert k[3] == pytest.approx(r[3], rel=1e-12, abs=1e-12)                 # cost: summed in another order
        assert 0.0 <= k[4] <= 1.0


@pytest.mark.parametrize("seed", range(6))
def test_overlap_metrics_on_grid_equal_overlap_metrics(seed):
    """The bucketed-host form gives overlap_metrics' five values to the bit: random overlaps
    either curve the shorter, points on a lattice (ties), a contiguity gate narrower than the
    cell, and a gate wider than it (the fallback)."""
    from mhmap.mapping.kernels.overlap import _arc
    rng = np.random.default_rng(300 + seed)
    for t in range(16):
        a, aa, b, ab = pair(rng, int(rng.integers(10, 200)), int(rng.integers(10, 150)))
        if t % 5 == 4:
            a, b = np.round(a / 0.05) * 0.05, np.round(b / 0.05) * 0.05
        pose = rng.normal(0.0, [0.1, 0.1, 0.15]) if t % 4 else np.zeros(3)
        for gate in (0.2, 0.12, 0.35):
            args = (pose, 0.2, math.pi / 4, math.pi, gate, 0.0025, 0.0004)
            got = K.overlap_metrics_on_grid(a, aa, K.host_grid(a, 0.2), _arc(a), b, ab, *args)
            assert got == K.overlap_metrics(a, aa, b, ab, *args)


@pytest.mark.parametrize("seed", range(8))
def test_divergence_code_equals_reference_and_compute_divergence(seed):
    from mhmap.config import DivergenceConfig, ICPConfig
    from mhmap.mapping.divergence import compute_divergence, divergence_kind
    from mhmap.mapping.icp import tangent_period
    rng = np.random.default_rng(seed)
    div, icp = DivergenceConfig(), ICPConfig()
    seen = set()
    for t in range(60):
        host = random_curve(rng, int(rng.integers(5, 200)))
        start = host[rng.integers(0, len(host))]
        curve = start + random_curve(rng, int(rng.integers(3, 120))) * (1.0 + 0.5 * (t % 3))
        pose = rng.normal(0.0, [0.3, 0.3, 0.3])
        kind = compute_divergence(host, curve, pose, div, icp).kind
        assert divergence_kind(host, curve, pose, div, icp) == kind
        code = R.divergence_code(host, tangent_angles(host), curve, tangent_angles(curve), pose, div.div_dist,
                                 div.div_ang, tangent_period(icp), -1.0)
        assert ("contained", "extending", "diverging")[code] == kind
        seen.add(kind)
    assert len(seen) >= 2          # the sample exercises more than one outcome


@pytest.mark.parametrize("seed", range(6))
def test_branch_scores_equal_reference_and_the_whole_host_score(seed):
    """The kernel's scores are its numpy twin's bit for bit, and the host cut to the box about
    the placed child scores as the whole host does (compare + branch_score, the 8.15 score)."""
    from mhmap.config import DivergenceConfig, ICPConfig
    from mhmap.filter.branches import branch_score
    from mhmap.geometry.poses import transform_points
    from mhmap.mapping.overlap import compare
    rng = np.random.default_rng(seed)
    host = random_curve(rng, 300) * 3.0           # a long parent, the child near one part of it
    child = resample_polyline(host[100:140], 60) + rng.normal(0.0, 0.03, (60, 2))
    child = child - child[0]                         # in its own frame, the branch point at 0
    frames = [np.array([*host[100 + 3 * k] + rng.normal(0.0, 0.05, 2), rng.normal(0.0, 0.1)])
              for k in range(12)]
    frames.append(np.array([1e3, 1e3, 0.0]))        # far from the host: no host point near
    placements = np.array([[f[0], f[1], np.cos(f[2]), np.sin(f[2])] for f in frames])
    args = (host, tangent_angles(host), child, placements, 0.2, math.pi / 4, math.pi)
    got, ref = K.branch_scores(*args), R.branch_scores(*args)
    assert np.array_equal(got, ref) and got[-1] == 0.0 and (got[:-1] > 0).sum() >= 6
    icp = ICPConfig(match_dist=0.2, angle_gate=math.pi / 4, directed_tangents=False)
    whole = [branch_score((ov := compare(host, transform_points(f, child), (0.0, 0.0, 0.0), icp,
                                         DivergenceConfig())).n_matches, ov.overlap_mean, 0.2) for f in frames]
    assert np.array_equal(got, np.array(whole))


@pytest.mark.parametrize("n", [2, 3, 4, 57])
def test_tangent_angles_are_np_gradients_bit_for_bit(n):
    p = np.random.default_rng(n).normal(size=(n, 2)) * 100.0
    g = np.gradient(p, axis=0)
    assert np.array_equal(tangent_angles(p), np.arctan2(g[:, 1], g[:, 0]))
    with pytest.raises(ValueError):
        tangent_angles(p[:1])


def test_closest_indices_distances_are_a_kd_trees():
    """localize._same reads its crops' closest distances from the brute-force kernel: the very
    values of scipy's k-d tree (the dedupe of 8.10.2 unchanged to the bit)."""
    from scipy.spatial import cKDTree
    rng = np.random.default_rng(5)
    for _ in range(200):
        n, m = rng.integers(3, 120, 2)
        a = np.cumsum(rng.normal(0.0, 0.05, (n, 2)), axis=0) + rng.normal(0.0, 10.0, 2)
        b = a[rng.integers(0, n, m)] + rng.normal(0.0, 0.03, (m, 2))
        assert np.array_equal(K.closest_indices(a, b)[1], cKDTree(b).query(a)[0])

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

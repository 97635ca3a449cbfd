"""Overlap metrics (6.2.1, 8.10.5, 8.11) and divergence classification (7.1, Figure 7.3; 7.2.3)."""
import math

import numpy as np
import pytest

from mhmap.config import DivergenceConfig
from mhmap.geometry.curves import resample_polyline
from mhmap.geometry.poses import inverse, transform_points
from mhmap.mapping.divergence import (CONTAINED, DIVERGING, EXTENDING, compute_divergence, default_terminals,
                                      point_soup_divergence)
from mhmap.geometry.runs import leading_run, longest_run, true_runs
from mhmap.mapping.overlap import compare

HOST = resample_polyline([[0.0, 0.0], [5.0, 0.0]], 101)          # straight host, 5 cm spacing


def poly(*pts, n=80):
    return resample_polyline(np.array(pts, float), n)


# the three overlap events of Figure 7.3, plus the reverse-ordered diverging curve
CONTAINED_C = poly([1.0, 0.02], [3.0, -0.02])
EXTENDING_C = poly([3.0, 0.0], [6.5, 0.0])
DIVERGING_C = poly([1.0, 0.0], [2.5, 0.0], [2.5, 1.5])             # turns off at a side junction at x = 2.5


def test_longest_run():
    assert longest_run([0, 1, 1, 0, 1, 1, 1, 0]) == 3
    assert longest_run([0, 0]) == 0
    assert longest_run([1, 1, 1]) == 3
    assert true_runs([1, 0, 1, 1]) == [(0, 1), (2, 4)] and true_runs([]) == []
    assert leading_run([1, 1, 0, 1]) == 2 and leading_run([0, 1]) == 0


def test_compare_identical_curve():
    m = compare(HOST, HOST, (0.0, 0.0, 0.0))
    assert m.n_matches == len(HOST)
    assert m.overlap_sum == pytest.approx(0.0, abs=1e-12)
    assert m.contig_frac == 1.0
    assert m.ang_diff == pytest.approx(0.0, abs=1e-12)
    assert m.is_overlapped


def test_compare_partial_overlap_uses_shorter_curve():
    frame = np.array([2.0, 0.0, 0.0])
    b = transform_points(inverse(frame), CONTAINED_C)               # b in its own frame
    m = compare(HOST, b, frame)
    assert m.contig_frac == 1.0                                     # the short curve lies wholly on the host
    assert 0.0 < m.overlap_mean <= 0.03
    assert m.ang_diff < 0.05


def test_compare_diverging_curve_has_low_contiguity_and_offset_grows_sum():
    m = compare(HOST, DIVERGING_C)
    assert 0.35 < m.contig_frac < 0.65                               # ~half of it runs up the side branch
    near = compare(HOST, HOST, (0.0, 0.05, 0.0))
    far = compare(HOST, HOST, (0.0, 0.15, 0.0))
    assert near.n_matches == far.n_matches == len(HOST)
    assert far.overlap_sum == pytest.approx(3 * near.overlap_sum, rel=1e-9)
    assert far.cost > near.cost > 0


def test_compare_no_overlap():
    m = compare(HOST, HOST, (0.0, 3.0, 0.0))
    assert m.n_matches == 0 and not m.is_overlapped
    assert math.isinf(m.overlap_mean) and math.isinf(m.ang_diff) and m.contig_frac == 0.0


def test_crossing_curve_is_not_overlapped():
    cross = poly([2.5, -1.0], [2.5, 1.0])                            # crosses the host at 90 degrees
    assert compare(HOST, cross).n_matches == 0


def test_compare_bad_pose():
    with pytest.raises(ValueError, match="pose"):
        compare(HOST, HOST, (0.0, np.nan, 0.0))


# ---------------------------------------------------------------- divergence, Figure 7.3

def test_contained():
    d = compute_divergence(HOST, CONTAINED_C)
    assert d.kind == CONTAINED and not d.points and not d.extending_tips
    assert not d.far.any()


def test_curve_ending_at_host_end_is_contained():
    d = compute_divergence(HOST, poly([3.0, 0.0], [5.0, 0.0]))
    assert d.kind == CONTAINED


def test_extending():
    d = compute_divergence(HOST, EXTENDING_C)
    assert d.kind == EXTENDING and d.is_extension
    assert d.extending_tips == ("end",)
    assert d.tip_dist[1] == pytest.approx(1.5, abs=1e-9)
    # extending backwards off the other end, curve reversed
    d2 = compute_divergence(HOST, poly([2.0, 0.0], [-1.0, 0.0]))
    assert d2.kind == EXTENDING and d2.extending_tips == ("end",)


def test_running_off_the_end_round_a_bend_is_extending():
    d = compute_divergence(HOST, poly([3.5, 0.0], [5.2, 0.0], [5.2, 1.5]))
    assert d.kind == EXTENDING


@pytest.mark.parametrize("reverse", [False, True])
def test_diverging(reverse):
    c = DIVERGING_C[::-1].copy() if reverse else DIVERGING_C
    d = compute_divergence(HOST, c)
    assert d.kind == DIVERGING and d.is_divergence
    (p,) = d.points
    assert p.tip == ("start" if reverse else "end")
    assert p.host_arc == pytest.approx(2.5, abs=0.15)                # where the branch leaves the host
    assert p.xy[0] == pytest.approx(2.5, abs=0.15)
    assert d.tip_angle[0 if reverse else 1] == pytest.approx(math.pi / 2, abs=0.1)
    assert d.far.sum() > 10


def test_diverging_uses_pose():
    frame = np.array([1.0, 0.0, 0.3])
    local = transform_points(inverse(frame), DIVERGING_C)
    assert compute_divergence(HOST, local, frame).kind == DIVERGING
    assert compute_divergence(HOST, transform_points(inverse(frame), CONTAINED_C), frame).kind == CONTAINED


def test_shallow_branch_below_div_ang_is_not_diverging():
    # leaves at 20 degrees (< DIV_ANG = 30 degrees)
    a = math.radians(20)
    c = poly([1.0, 0.0], [2.0, 0.0], [2.0 + 2 * math.cos(a), 2 * math.sin(a)])
    assert compute_divergence(HOST, c).kind == CONTAINED
    assert compute_divergence(HOST, c, cfg=DivergenceConfig(div_ang=math.radians(15))).kind == DIVERGING


# ---------------------------------------------------------------- point soup, 7.2.3

BRANCH = poly([2.5, 0.0], [2.5, 3.0], n=61)                           # a child skeleton: T junction at x = 2.5


def test_point_soup_three_cases_on_one_skeleton():
    assert point_soup_divergence(CONTAINED_C, [HOST]).kind == CONTAINED
    assert point_soup_divergence(EXTENDING_C, [HOST]).kind == EXTENDING
    d = point_soup_divergence(DIVERGING_C, [HOST])
    assert d.kind == DIVERGING
    assert d.points[0].xy[0] == pytest.approx(2.5, abs=0.15)
    np.testing.assert_array_equal(d.far, d.dist > 0.3)
    assert np.all(DIVERGING_C[d.far][:, 1] > 0.3)


def test_point_soup_with_branch_skeleton():
    skels = [HOST, BRANCH]
    terms = default_terminals(skels, 0.2)
    # the branch start touches the host: terminals are the host ends and the branch top only
    assert len(terms) == 3
    assert any(np.allclose(t, [2.5, 3.0]) for t in terms)
    d = point_soup_divergence(DIVERGING_C, skels)                    # now explained by the branch
    assert d.kind == CONTAINED and not d.far.any()
    up = point_soup_divergence(poly([2.5, 1.0], [2.5, 4.0]), skels)  # runs past the branch's terminal
    assert up.kind == EXTENDING
    other = point_soup_divergence(poly([1.0, 0.0], [3.5, 0.0], [3.5, -1.5]), skels)
    assert other.kind == DIVERGING and other.points[0].skeleton == 0


def test_point_soup_bad_input():
    with pytest.raises(ValueError, match="no skeletons"):
        point_soup_divergence(CONTAINED_C, [])

"""Exact caches and vectorized steps of the skeleton map (issue 17): same results as the plain
computation they replace."""
import math

import networkx as nx
import numpy as np
import pytest
from shapely.geometry import box

from mhmap.geometry.curves import ExactCurve
from mhmap.geometry.curves import Curve, tangent_angles
from mhmap.mapping.icp import curve_arrays, host_frame, unwrapped_angles
from mhmap.mapping.skeleton import pixel_tree
from mhmap.mapping.skeleton_map import SkeletonMap


def _pixel_tree_loop(img, origin, cell):
    """The per-pixel loop pixel_tree replaced (reference for its graph and edge order)."""
    from skimage.morphology import skeletonize
    sk = skeletonize(img.astype(bool))
    rr, cc = np.nonzero(sk)
    index = {(r, c): k for k, (r, c) in enumerate(zip(rr, cc))}
    g = nx.Graph()
    for k, (r, c) in enumerate(zip(rr, cc)):
        g.add_node(k, xy=origin + cell * np.array([c, r], float))
    for (r, c), k in index.items():
        for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
            m = index.get((r + dr, c + dc))
            if m is not None:
                g.add_edge(k, m, weight=math.hypot(dr, dc) * cell)
    if not nx.is_connected(g):
        g = g.subgraph(max(nx.connected_components(g), key=len)).copy()
    return nx.minimum_spanning_tree(g)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pixel_tree_equals_loop(seed):
    rng = np.random.default_rng(seed)
    img = np.zeros((60, 80), np.uint8)
    for _ in range(4):   # a few overlapping bars: junctions, diagonals, pixel ties
        r, c = rng.integers(3, 50), rng.integers(3, 70)
        img[r:r + rng.integers(4, 9), c:min(c + rng.integers(10, 40), 77)] = 1
        img[r:min(r + rng.integers(10, 40), 57), c:c + rng.integers(4, 9)] = 1
    origin, cell = np.array([-1.23, 0.45]), 0.05
    a, b = pixel_tree(img, origin, cell), _pixel_tree_loop(img, origin, cell)
    assert list(a.nodes) == list(b.nodes)
    assert list(a.edges(data="weight")) == list(b.edges(data="weight"))
    for n in a.nodes:
        assert np.array_equal(a.nodes[n]["xy"], b.nodes[n]["xy"])


def test_node_curve_gives_the_arrays_of_a_point_array():
    rng = np.random.default_rng(3)
    pts = np.cumsum(rng.normal(0, 0.05, (40, 2)), axis=0)
    p0, a0 = curve_arrays(pts)
    p1, a1 = curve_arrays(ExactCurve(pts))
    assert np.array_equal(p0, p1) and np.array_equal(a0, a1)
    assert np.array_equal(a1, tangent_angles(pts))


def test_unwrapped_angles_cached_and_equal():
    t = np.linspace(0, 4 * np.pi, 200)
    c = Curve(np.column_stack([np.cos(t) * (1 + 0.1 * t), np.sin(t) * (1 + 0.1 * t)]), spline=False, samples=200)
    u = unwrapped_angles(c)
    assert np.array_equal(u, np.unwrap(c.angles))
    assert unwrapped_angles(c) is u
    for arc in (-0.3, 0.0, 1.7, c.length, c.length + 0.4):
        assert np.array_equal(host_frame(c, arc), host_frame(c, arc, np.unwrap(c.angles)))


def _grown_map():
    m = SkeletonMap()
    for k in range(6):
        pose = np.array([0.3 * k, 0.0, 0.0])
        curve = np.column_stack([np.linspace(-1.5, 1.5, 61), np.zeros(61)])
        m.add_pose(k, pose, curve, box(-1.6, -0.2, 1.6, 0.2))
    return m


def test_geometry_caches_survive_membership_and_match_a_fresh_map():
    m = _grown_map()
    sp = m.global_splices()
    m.set_node_pose(3, m.node_pose(3) + np.array([0.0, 0.01, 0.0]))   # node pose only: geometry unchanged
    assert m.global_splices() is sp
    c = m.copy()
    assert c.global_splices() is sp
    fresh = SkeletonMap()
    fresh.skeletons, fresh.nodes, fresh.owner, fresh.next_id = dict(m.skeletons), dict(m.nodes), dict(m.owner), m.next_id
    for a, b in zip(sp, fresh.global_splices()):
        assert np.array_equal(a, b)
    c.regenerate()                     # members moved: new geometry, caches dropped
    assert c.global_splices() is not sp


def test_regenerate_from_cache_equals_regenerate_from_scratch():
    m = _grown_map()
    m.regenerate()
    g0 = m.skeletons[0].geometry
    other = SkeletonMap()             # no shared cache
    other.skeletons, other.nodes, other.owner, other.next_id = dict(m.skeletons), dict(m.nodes), dict(m.owner), m.next_id
    other.regenerate()
    g1 = other.skeletons[0].geometry
    assert len(g0.edges) == len(g1.edges)
    for (i, j, p), (i2, j2, p2) in zip(g0.edges, g1.edges):
        assert (i, j) == (i2, j2) and np.array_equal(p, p2)
    m.regenerate()                     # same members at the same poses: the cached geometry
    assert m.skeletons[0].geometry is g0


def test_global_splices_equal_pairwise_dijkstra():
    """One single-source Dijkstra per terminal gives the paths of the pairwise calls."""
    import itertools
    from scipy.spatial import cKDTree
    from mhmap.mapping.skeleton import smooth_polyline
    m = SkeletonMap()
    line = np.column_stack([np.linspace(-1.5, 1.5, 61), np.zeros(61)])
    for k in range(5):   # a straight pipe, then a side arm and a second one across it (terminals > 3)
        m.add_pose(k, np.array([0.4 * k, 0.0, 0.0]), line, box(-1.6, -0.2, 1.6, 0.2))
    m.add_pose(5, np.array([0.8, 1.3, math.pi / 2]), line, box(-1.6, -0.2, 1.6, 0.2))
    m.add_pose(6, np.array([1.2, -1.3, math.pi / 2]), line, box(-1.6, -0.2, 1.6, 0.2))
    m.regenerate()
    g, P = m.merged_graph()
    terms = m.global_terminals()
    assert len(terms) >= 3
    tree = cKDTree(P)
    tidx = [int(tree.query(t)[1]) for t in terms]
    ref = []
    for a, b in itertools.combinations(range(len(tidx)), 2):
        try:
            path = nx.dijkstra_path(g, tidx[a], tidx[b])
        except nx.NetworkXNoPath:
            continue
        if len(path) >= 2:
            pl = smooth_polyline(P[path], m.params.skeleton.spacing, m.params.skeleton.smooth)
            if len(pl) >= 3:
                ref.append(pl)
    got = m.global_splices()
    assert len(got) == len(ref) >= 3
    assert all(np.array_equal(a, b) for a, b in zip(got, ref))


def test_copies_share_node_data_geometry_and_hull_caches():
    """A hypothesis' map copy holds references to the same node curves, hulls and skeleton
    geometry (the population stores each map once per hypothesis, and its data once)."""
    m = _grown_map()
    m.regenerate()
    c = m.copy()
    assert all(c.nodes[k] is m.nodes[k] for k in m.nodes)
    assert all(c.skeletons[s].geometry is m.skeletons[s].geometry for s in m.skeletons)
    assert c._shared is m._shared
    b = m.with_branch(0, np.array([0.0, 0.0, 0.0])) if m.skeletons[0].parent is not None else m.copy()
    assert b._shared is m._shared


@pytest.mark.parametrize("kind", ["ties", "curves", "spread"])
def test_grid_gated_matching_equals_brute_force(kind):
    """The cell-bucketed gated closest point equals the brute-force one (same index, ties to
    the lowest index), also with grid-aligned points, far-apart curves and non-finite points."""
    from mhmap.mapping import kernels as K
    from mhmap.mapping import kernels_ref as R
    rng = np.random.default_rng({"ties": 0, "curves": 1, "spread": 2}[kind])
    for t in range(300):
        n, m = int(rng.integers(2, 120)), int(rng.integers(2, 120))
        if kind == "ties":
            a, b = rng.integers(-15, 15, (n, 2)) * 0.05, rng.integers(-15, 15, (m, 2)) * 0.05
        elif kind == "curves":
            h = np.cumsum(rng.normal(0, 0.3, n))
            a = np.cumsum(0.05 * np.column_stack([np.cos(h), np.sin(h)]), 0)
            b = a[rng.integers(0, n, m)] + rng.normal(0, 0.1, (m, 2))
        else:
            a, b = rng.uniform(-1, 1, (n, 2)) * rng.uniform(0.1, 30), rng.uniform(-1, 1, (m, 2)) * rng.uniform(0.1, 30)
        if t % 50 == 7:
            a[0, 0] = np.nan
        aa, ab = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, m)
        md = float(rng.choice([0.2, 0.05, 0.1, 1.0]))
        for per in (np.pi, 2 * np.pi):
            assert np.array_equal(K._gated(a, aa, b, ab, md, np.pi / 4, per),
                                  K._gated_brute(a, aa, b, ab, md, np.pi / 4, per))
        if kind == "curves" and not np.isnan(a).any():   # (the numpy twin gates d² <= D², not d <= D)
            assert np.array_equal(K.match_pairs(a, aa, b, ab, md, np.pi / 4, np.pi),
                                  R.match_pairs(a, aa, b, ab, md, np.pi / 4, np.pi))


@pytest.mark.parametrize("loops", [False, True])
def test_path_finder_equals_dijkstra_path(loops):
    """Tree graphs (breadth-first paths) and graphs with loops (single-source Dijkstra) give
    the paths of nx.dijkstra_path, and None where it finds none."""
    from mhmap.mapping.map_graph import _path_finder
    rng = np.random.default_rng(4 if loops else 5)
    for _ in range(40):
        n = int(rng.integers(5, 80))
        g = nx.Graph()
        for v in range(1, n):          # a random forest over points 0..n+2 (some left isolated)
            if rng.uniform() < 0.9:
                g.add_edge(v, int(rng.integers(0, v)), weight=float(rng.choice([0.05, 0.0707, rng.uniform(0.01, 0.2)])))
        if loops:
            for _ in range(3):
                a, b = (int(v) for v in rng.integers(0, n, 2))
                if a != b:
                    g.add_edge(a, b, weight=float(rng.uniform(0.01, 0.2)))
        nodes = sorted(g.nodes)
        src = [int(v) for v in rng.choice(nodes, size=min(6, len(nodes)), replace=True)]
        find = _path_finder(g, n + 3, src)
        for i in range(len(src)):
            for j in range(i + 1, len(src)):
                try:
                    ref = nx.dijkstra_path(g, src[i], src[j])
                except nx.NetworkXNoPath:
                    ref = None
                assert find(i, j) == ref


@pytest.mark.parametrize("seed", [0, 1])
def test_closest_within_equals_reference_and_contiguity_unchanged(seed):
    from mhmap.config import DivergenceConfig, ICPConfig
    from mhmap.mapping import kernels as K
    from mhmap.mapping import kernels_ref as R
    from mhmap.geometry.runs import longest_run
    from mhmap.mapping.icp import tangent_period
    rng = np.random.default_rng(seed)
    icp, div = ICPConfig(), DivergenceConfig()
    for t in range(200):
        n, m = int(rng.integers(2, 150)), int(rng.integers(2, 300))
        h = np.cumsum(rng.normal(0, 0.2, m))
        o = np.cumsum(0.05 * np.column_stack([np.cos(h), np.sin(h)]), 0)
        s = o[rng.integers(0, m, n)] + rng.normal(0, 0.15, (n, 2)) if t % 2 else rng.integers(-20, 20, (n, 2)) * 0.05
        for md in (0.2, 0.05, 0.5):
            i1, d1 = K.closest_within(s, o, md)
            i2, d2 = R.closest_within(s, o, md)
            assert np.array_equal(i1, i2) and np.array_equal(d1, d2)
        a_s, a_o = tangent_angles(s), tangent_angles(o)
        idx, dist = K.closest_indices(s, o)      # contiguity as it was computed before
        ok = (dist <= div.contig_gate) & (np.abs(R.wrap_period(a_s - a_o[idx], tangent_period(icp))) <= icp.angle_gate)
        ref = longest_run(ok) / len(s)
        args = (icp.match_dist, icp.angle_gate, tangent_period(icp), div.contig_gate, icp.cov_along, icp.cov_across)
        other = K.overlap_metrics(o, a_o, s, a_s, np.zeros(3), *args)[4]
        own = K.overlap_metrics(s, a_s, o, a_o, np.zeros(3), *args)[4]
        assert own == other
        if np.sum(np.hypot(*np.diff(s, axis=0).T)) <= np.sum(np.hypot(*np.diff(o, axis=0).T)):
            assert own == ref


def test_splice_curve_closest_and_distance_equal_numpy():
    from mhmap.filter.curves import SpliceCurve
    from mhmap.filter.splice_frames import splice_distance
    from mhmap.mapping import kernels as K
    from mhmap.mapping import kernels_ref as R
    rng = np.random.default_rng(7)
    for t in range(100):
        n = int(rng.integers(2, 300))
        pts = np.cumsum(rng.normal(0, 0.05, (n, 2)), axis=0) if t % 3 else rng.integers(-5, 5, (n, 2)) * 0.05
        if np.ptp(pts, axis=0).max() == 0:
            continue
        sc = SpliceCurve(pts)
        for xy in rng.normal(0, 1, (10, 2)).tolist() + [[0.0, 0.0], [0.05, 0.1]]:
            plain = Curve.closest(sc, xy)
            fast = sc.closest(xy)
            assert plain[0] == fast[0] and plain[1] == fast[1] and np.array_equal(plain[2], fast[2])
            assert splice_distance(sc, xy) == float(np.min(np.hypot(*(sc.points - np.asarray(xy)).T)))
            assert K.closest_sample(sc.points, *xy) == R.closest_sample(sc.points, *xy)
            assert K.min_distance(sc.points, *xy) == R.min_distance(sc.points, *xy)
    nan = np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 1.0]])
    assert K.closest_sample(nan, 1.0, 1.0) == R.closest_sample(nan, 1.0, 1.0) == 1


def test_cost_at_in_one_kernel_equals_the_numpy_placement():
    """cost_at (placement, matching and cost in numba) gives the bits of placing the source with
    numpy (icp.transform) and matching/costing that."""
    from mhmap.config import ICPConfig
    from mhmap.mapping import kernels as K
    from mhmap.mapping import kernels_ref as R
    from mhmap.mapping.icp import cost_at, match, tangent_period, transform
    cfg = ICPConfig()
    rng = np.random.default_rng(11)
    for t in range(300):
        m = int(rng.integers(3, 250))
        n = int(rng.integers(3, m + 1))
        h = np.cumsum(rng.normal(0, 0.1, m))
        a = np.cumsum(0.05 * np.column_stack([np.cos(h), np.sin(h)]), 0)
        b = a[:n] - a[n // 2] + rng.normal(0, 0.02, (n, 2))
        aa, ab = tangent_angles(a), tangent_angles(b)
        pose = np.array([*a[len(b) // 2], 0.0]) + rng.normal(0, 0.1, 3)
        tb, tang = transform(pose, b, ab)
        pairs = match(a, aa, tb, tang, cfg)
        ref = (K.gicp_cost(a, aa, b, ab, pose, pairs, cfg.cov_along, cfg.cov_across), len(pairs))
        assert cost_at(a, aa, b, ab, pose, cfg) == ref
        rc, rn = R.placed_cost(a, aa, b, ab, pose, cfg.match_dist, cfg.angle_gate, tangent_period(cfg),
                               cfg.cov_along, cfg.cov_across)
        assert rn == ref[1] and np.isclose(rc, ref[0], rtol=1e-9, atol=1e-12)


def _crossed_map():
    m = SkeletonMap()
    line = np.column_stack([np.linspace(-1.5, 1.5, 61), np.zeros(61)])
    for k in range(8):   # a 6 m pipe, then a side arm up at x 2 and one down at x 3
        m.add_pose(k, np.array([0.4 * k, 0.0, 0.0]), line, box(-1.6, -0.2, 1.6, 0.2))
    m.add_pose(8, np.array([2.0, 1.3, math.pi / 2]), line, box(-1.6, -0.2, 1.6, 0.2))
    m.add_pose(9, np.array([3.0, -1.3, math.pi / 2]), line, box(-1.6, -0.2, 1.6, 0.2))
    m.regenerate()
    return m


def test_local_splices_are_the_global_ones_cut_to_the_window():
    """The window's splices stay inside it, cover every global splice's stretch in it, and their
    number follows the junctions in the window, not the map's terminal pairs."""
    from mhmap.mapping.localize import crop_splice
    m = _crossed_map()
    glob = m.global_splices()
    assert len(glob) >= 6                                  # 4 terminals: 6 pairs
    far = m.local_splices((-0.5, 0.0), 1.2, 0.1)           # only the straight pipe
    assert len(far) == 1
    near = m.local_splices((2.5, 0.0), 1.8, 0.1)           # both arms' mouths
    assert 3 <= len(near) <= len(glob)
    for c, r, loc in (((-0.5, 0.0), 1.2, far), ((2.5, 0.0), 1.8, near)):
        for s in loc:
            assert np.all(np.hypot(*(s - np.asarray(c)).T) <= r + 0.06)
        for g in glob:                                     # each global stretch well inside is covered
            cs = crop_splice(g, c, r - 0.4)
            if cs is None or len(cs) < 3:
                continue
            d = min(float(np.mean(np.min(np.hypot(*(cs[:, None] - s[None]).transpose(2, 0, 1)), axis=1))) for s in loc)
            assert d < 0.03
    assert m.local_splices((2.5, 0.0), 1.8, 0.1) is near   # cached until the geometry changes


def test_member_union_fold_is_the_union_of_the_hulls():
    from shapely.ops import unary_union
    from mhmap.geometry.poses import relative
    m = _crossed_map()
    s = m.skeletons[0]
    rels = [relative(m.world_frame(0), m.node_pose(k)) for k in s.members]
    u = m._member_union(s.members, rels)
    ref = unary_union([m._placed_hull(k, r) for k, r in zip(s.members, rels)])
    assert abs(u.area - ref.area) < 1e-9 and u.symmetric_difference(ref).area < 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_matching_on_a_fixed_host_grid_equals_match_pairs(seed):
    """The ICP loop buckets its host once: the pairs are those of match_pairs, for placed
    sources near, across and far from the host, with grid-aligned ties."""
    from mhmap.mapping import kernels as K
    rng = np.random.default_rng(seed)
    n = 120
    heading = np.cumsum(rng.normal(0.0, 0.15, n))
    a = np.cumsum(0.05 * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0)
    if seed == 3:
        a = np.round(a / 0.05) * 0.05                    # grid-aligned points: distance ties
    aa = tangent_angles(a)
    grid = K.host_grid(a, 0.2)
    for shift in (0.0, 0.05, 0.15, 0.5, 5.0):
        b = a[20:80] + rng.normal(0.0, 0.03, (60, 2)) + shift
        ab = tangent_angles(b)
        ref = K.match_pairs(a, aa, b, ab, 0.2, math.pi / 4, math.pi)
        got = K.match_pairs_on_grid(a, aa, grid, b, ab, 0.2, math.pi / 4, math.pi)
        assert np.array_equal(ref, got)

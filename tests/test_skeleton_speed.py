"""The skeleton's numba kernels against the code they replaced: the pixel tree on arrays
(mhmap.mapping.kernels.skeleton_tree) against networkx (kernels_ref, skeleton.*_nx: same trees,
same node and neighbour order, same skeletons bit for bit), the polyline smoothing and tip
extrapolation (mhmap.mapping.kernels.polyline) against numpy/scipy, bit for bit."""
import math

import networkx as nx
import numpy as np
import pytest
from shapely.geometry import LineString, Point, box
from shapely.ops import unary_union

from mhmap.config import SkeletonConfig
from mhmap.mapping import kernels as K
from mhmap.mapping import kernels_ref as R
from mhmap.mapping import skeleton as S
from mhmap.mapping import skeleton_nx as SN

P = SkeletonConfig()


def _pipe():
    return box(0.0, -0.2, 3.0, 0.2)


def _L():
    return unary_union([box(0.0, -0.2, 2.0, 0.2), box(1.6, -0.2, 2.0, 2.0)])


def _T():
    return unary_union([box(-2.0, -0.2, 2.0, 0.2), box(-0.2, -2.0, 0.2, 0.2)])


def _X():
    return unary_union([box(-2.0, -0.2, 2.0, 0.2), box(-0.2, -2.0, 0.2, 2.0)])


def _bumpy(seed):
    """Discs along a wandering path with a side branch, closed as the map closes hull unions:
    bumps (pruned spurs), junctions, diagonal runs."""
    rng = np.random.default_rng(seed)
    pts = np.cumsum(np.column_stack([np.full(40, 0.1), rng.normal(0, 0.04, 40)]), axis=0)
    side = pts[20] + np.cumsum(np.column_stack([rng.normal(0, 0.03, 15), np.full(15, 0.1)]), axis=0)
    bumps = pts[rng.choice(40, 5, replace=False)] + rng.choice([-1, 1], (5, 1)) * [0.0, 0.25]
    discs = [Point(p).buffer(0.2 + 0.05 * rng.random(), 8) for p in np.vstack([pts, side])]
    discs += [Point(p).buffer(0.12, 8) for p in bumps]
    return S.closed_shape(unary_union(discs), P.closing)


def _bend():
    """A bent pipe with mitred corners and a diagonal run."""
    return LineString([(0, 0), (1.0, 0.0), (1.6, 0.6), (1.6, 1.6)]).buffer(0.11, cap_style=3, join_style=2)


SHAPES = {"pipe": _pipe, "L": _L, "T": _T, "X": _X, "bumpy0": lambda: _bumpy(0), "bumpy1": lambda: _bumpy(1),
          "bumpy2": lambda: _bumpy(2), "bend": _bend}


def _nb(img):
    """Each pixel's E, S, SE, SW neighbour labels (pixels of ``img`` numbered row-major)."""
    rr, cc = np.nonzero(img)
    label = np.full((img.shape[0] + 2, img.shape[1] + 2), -1, np.int64)
    label[rr + 1, cc + 1] = np.arange(len(rr))
    return np.column_stack([label[rr + 1 + dr, cc + 1 + dc] for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1))])


def _blocky_image(seed):
    """Random thick strokes and 2x2 / 3x3 blocks: many equal-weight ties, many cycles."""
    rng = np.random.default_rng(seed)
    img = np.zeros((40, 50), bool)
    for _ in range(6):
        r, c = rng.integers(2, 36), rng.integers(2, 46)
        img[r:r + rng.integers(2, 4), c:c + rng.integers(2, 4)] = True
        dr, dc = rng.integers(-1, 2, 2)
        for k in range(rng.integers(5, 20)):
            rk, ck = r + dr * k, c + dc * k
            if 0 <= rk < 40 and 0 <= ck < 50:
                img[rk, ck] = True
    return img


def _blocky_walk(seed):
    """Three random walks from one pixel, 2x2 and 3x3 blocks stamped on the way: connected."""
    rng = np.random.default_rng(seed)
    img = np.zeros((60, 60), bool)
    img[30, 30] = True
    for _ in range(3):
        r, c = 30, 30
        d = rng.integers(-1, 2, 2)
        for _ in range(rng.integers(30, 60)):
            if rng.random() < 0.3:
                d = rng.integers(-1, 2, 2)
            r, c = int(np.clip(r + d[0], 2, 55)), int(np.clip(c + d[1], 2, 55))
            img[r, c] = True
            if rng.random() < 0.15:
                k = rng.integers(2, 4)
                img[r:r + k, c:c + k] = True
    return img


def _assert_same_geometry(a, b):
    assert np.array_equal(a.nodes, b.nodes)
    assert a.leaves == b.leaves and a.branches == b.branches
    assert len(a.edges) == len(b.edges) and len(a.splices) == len(b.splices)
    for x, y in zip(a.edges + a.splices, b.edges + b.splices):
        assert x[0] == y[0] and x[1] == y[1] and type(x[0]) is type(y[0]) is int
        assert np.array_equal(x[2], y[2])


@pytest.mark.parametrize("seed", range(6))
def test_mst_edges_and_adjacency_equal_networkx(seed):
    img = _blocky_image(seed)
    nb = _nb(img)
    e, st = K.mst_edges(nb)
    e0, st0 = R.mst_edges(nb)
    assert np.array_equal(e, e0) and np.array_equal(st, st0)
    w = np.array([1.0, 1.0, math.sqrt(2), math.sqrt(2)])[st]
    for a, b in zip(K.tree_adjacency(len(nb), e, w, 8), R.tree_adjacency(len(nb), e, w, 8)):
        assert np.array_equal(a, b)


def _check_tree_pipeline(img, origin, poly):
    """pixel_tree_arrays → prune_spurs_arrays → skeleton_from_arrays against networkx, step by
    step; returns the number of pruned nodes."""
    t_nx = S.pixel_tree(img, origin, P.cell)
    t = S.pixel_tree_arrays(img, origin, P.cell)
    # the tree: node order, adjacency order, weights, positions
    ref = S.PixelTree.from_graph(t_nx)
    for f in ("xy", "adj", "adjw", "deg", "alive"):
        assert np.array_equal(getattr(t, f), getattr(ref, f)), f
    g = R.tree_graph(t.adj, t.adjw, t.deg, t.alive)
    pos = {n: i for i, n in enumerate(t_nx)}
    assert list(g.edges(data="weight")) == [(pos[a], pos[b], w) for a, b, w in t_nx.edges(data="weight")]
    assert all(list(g.adj[pos[n]]) == [pos[m] for m in t_nx.adj[n]] for n in t_nx)
    # pruning
    p = S.prune_spurs_arrays(t, P.min_branch)
    p_nx = SN.prune_spurs(t_nx, P.min_branch)
    for a, b in zip((p.adj, p.adjw, p.deg, p.alive), R.prune_spurs(t.adj, t.adjw, t.deg, t.alive, P.min_branch)):
        assert np.array_equal(a, b)
    ref = S.PixelTree.from_graph(p_nx)
    for f in ("adj", "adjw", "deg"):
        # renumbered: the arrays' live nodes in order are the networkx tree's nodes in order
        live = np.flatnonzero(p.alive)
        a = getattr(p, f)[live]
        if f == "adj":
            a = np.where(a >= 0, np.searchsorted(live, a), -1)
        assert np.array_equal(a, getattr(ref, f)), f
    # chains and geometry
    for a, b in zip(K.tree_chains(p.adj, p.deg, p.alive), R.tree_chains(p.adj, p.deg, p.alive)):
        assert np.array_equal(a, b)
    _assert_same_geometry(S.skeleton_from_arrays(p, poly, P), SN.skeleton_from_tree(p_nx, poly, P))
    return int((~p.alive).sum())


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_pixel_tree_prune_and_chains_equal_networkx(name):
    poly = SHAPES[name]()
    img, origin = S.rasterize(poly, P.cell)
    pruned = _check_tree_pipeline(img, origin, poly)
    assert (pruned > 0) == name.startswith("bumpy")


@pytest.mark.parametrize("seed", range(8))
def test_tree_pipeline_on_blocky_skeletons_equals_networkx(seed, monkeypatch):
    """skimage's thinning leaves no 2x2 blocks; an image taken as its own skeleton has them
    (many cycles and weight ties): random walks with blocks (connected: the numba path), random
    strokes (disconnected: the networkx path)."""
    monkeypatch.setattr(S, "skeletonize", lambda im: im)
    img = _blocky_walk(seed) if seed < 5 else _blocky_image(seed)
    connected = len(K.mst_edges(_nb(img))[0]) == img.sum() - 1
    assert connected == (seed < 5)
    origin = np.array([-0.4, 0.7])
    poly = box(origin[0], origin[1], origin[0] + img.shape[1] * P.cell, origin[1] + img.shape[0] * P.cell)
    assert (img[:-1, :-1] & img[1:, :-1] & img[:-1, 1:] & img[1:, 1:]).any()
    _check_tree_pipeline(img, origin, poly)
    _check_tree_pipeline(img, origin, None)


def test_a_spur_is_pruned_and_ties_go_to_the_first_leaf():
    """Two equal spurs at one branch node: the one whose leaf comes first goes, and the other
    is then part of the line (its end no longer a branch node)."""
    g = nx.Graph()
    g.add_nodes_from(range(5))
    g.add_edges_from([(0, 1), (1, 2), (2, 4), (2, 3)], weight=0.1)
    a = R._tree_arrays(g, 5, 8)
    for ref in (False, True):
        adj, adjw, deg, alive = (R if ref else K).prune_spurs(*a, 0.15)
        assert np.flatnonzero(alive).tolist() == [0, 1, 2, 4]
        assert adj[2, :deg[2]].tolist() == [1, 4] and deg.tolist() == [1, 2, 2, 0, 1]
    # nothing shorter than min_branch: only the order of a networkx copy (earlier neighbours
    # first, sorted; the later ones in their order)
    g = nx.Graph()
    g.add_nodes_from(range(5))
    g.add_edges_from([(2, 4), (0, 1), (1, 2), (2, 3)], weight=0.1)
    a = R._tree_arrays(g, 5, 8)
    assert a[0][2, :3].tolist() == [4, 1, 3] and list(g.copy().adj[2]) == [1, 4, 3]
    adj, adjw, deg, alive = K.prune_spurs(*a, 0.05)
    assert alive.all() and adj[2, :3].tolist() == [1, 4, 3]


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_skeleton_of_shape_equals_networkx(name):
    poly = SHAPES[name]()
    _assert_same_geometry(S.skeleton_of_shape(poly, P), SN.skeleton_of_shape_nx(poly, P))


def test_a_disconnected_skeleton_takes_the_largest_part_as_networkx_does():
    img = np.zeros((30, 60), np.uint8)
    img[5:12, 3:50] = 1
    img[20:25, 10:20] = 1
    origin = np.array([0.3, -0.2])
    t = S.pixel_tree_arrays(img, origin, P.cell)
    ref = S.PixelTree.from_graph(S.pixel_tree(img, origin, P.cell))
    for f in ("xy", "adj", "adjw", "deg", "alive"):
        assert np.array_equal(getattr(t, f), getattr(ref, f)), f


def _polylines(seed, count=60):
    """Pixel chains (steps of one cell, some diagonal, some repeated points), random walks,
    lengths at half-spacing ties, tiny and single-point lines."""
    rng = np.random.default_rng(seed)
    out = [np.zeros((1, 2)), np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[0.1, 0.2], [0.1 + 0.125, 0.2]]),
           np.array([[0.0, 0.0], [0.075, 0.0]]), np.array([[0.0, 0.0], [1e-10, 0.0], [0.3, 0.0]]),
           np.array([[0.0, 0.0], [1.25, 0.0]]), np.array([[0.0, 0.0], [1.75, 0.0]])]   # 2.5, 3.5 samples at 0.5
    for _ in range(count):
        m = int(rng.integers(2, 300))
        if rng.random() < 0.5:
            steps = rng.integers(-1, 2, (m, 2)) * 0.05
            p = np.array([-3.1, 7.3]) + np.cumsum(steps, axis=0)
        else:
            p = np.cumsum(rng.normal(0, rng.choice([1e-3, 0.03, 0.3]), (m, 2)), axis=0) + rng.normal(0, 20, 2)
        out.append(p)
    return out


@pytest.mark.parametrize("seed", range(4))
def test_smooth_polyline_is_the_numpy_scipy_code_bit_for_bit(seed):
    for pts in _polylines(seed):
        for spacing, sigma, keep in ((0.05, 4.0, True), (0.05, 4.0, False), (0.05, 1.5, True), (0.1, 0.0, True),
                                     (0.03, 0.2, True), (0.5, 4.0, True)):
            a = S.smooth_polyline(pts, spacing, sigma, keep)
            b = S.smooth_polyline_numpy(pts, spacing, sigma, keep)
            assert a.shape == b.shape and a.dtype is b.dtype and np.array_equal(a, b)
            w = S._gaussian_weights(sigma) if sigma > 0 else np.zeros(0)
            k = K.smooth_polyline(np.ascontiguousarray(pts), spacing, w, keep)
            r = R.smooth_polyline(pts, spacing, w, keep)
            assert k[1] == r[1] and np.array_equal(k[0], r[0])
    for pts in _polylines(seed, 10)[7:]:
        n = int(np.random.default_rng(seed).integers(2, 200))
        assert np.array_equal(K.resample_polyline(np.ascontiguousarray(pts), n), R.resample_polyline(pts, n))


def test_sample_counts_round_half_to_even_as_python_does():
    from mhmap.mapping.kernels.polyline import _round_half_even
    for x in (0.0, 0.4999999999999999, 0.5, 1.5, 2.5, 3.5, 2.5000000000000004, 7.49, 1e6 + 0.5):
        assert _round_half_even(x) == round(x)
    assert len(S.smooth_polyline(np.array([[0.0, 0.0], [1.25, 0.0]]), 0.5, 0.0)) == 3     # round(2.5) + 1


def test_smooth_polyline_without_two_distinct_points_raises_as_before():
    from mhmap.geometry.curves import CurveError
    pts = np.column_stack([np.arange(20) * 9e-10, np.zeros(20)])      # 17 nm long, every step < 1e-9
    with pytest.raises(CurveError):
        S.smooth_polyline_numpy(pts, 1e-9, 4.0)
    with pytest.raises(CurveError):
        S.smooth_polyline(pts, 1e-9, 4.0)


@pytest.mark.parametrize("seed", range(3))
def test_extrapolate_is_the_numpy_code_bit_for_bit(seed):
    """Tips of smoothed lines (trimmed or not, reversed views, short ones) towards the boundary
    of bumpy shapes and boxes, with extrapolation caps that reach the wall or stop short."""
    rng = np.random.default_rng(seed)
    polys = [_bumpy(seed), box(-3.0, -3.0, 3.0, 3.0), _X()]
    for t in range(80):
        m = int(rng.integers(2, 60))
        pts = np.cumsum(rng.normal(0.0, rng.choice([0.005, 0.02, 0.05]), (m, 2)), axis=0) + rng.normal(0, 0.5, 2)
        line = pts[::-1] if t % 3 == 0 else pts
        poly = polys[t % 3]
        for cfg in (P, SkeletonConfig(tip_trim=0.05, tip_window=0.1), SkeletonConfig(max_extrapolation=3.0),
                    SkeletonConfig(tip_trim=0.0, tip_window=0.0)):
            a = S._extrapolate(line, poly, cfg)
            b = SN._extrapolate_numpy(line, poly, cfg)
            assert a.shape == b.shape and a.dtype is b.dtype and np.array_equal(a, b)
            k, r = K.tip_tangent(np.ascontiguousarray(line), cfg.tip_trim, cfg.tip_window), \
                R.tip_tangent(line, cfg.tip_trim, cfg.tip_window)
            assert k == r
        end = rng.normal(0, 1, 2)
        n = int(rng.integers(2, 30))
        assert np.array_equal(K.extend_tip(np.ascontiguousarray(line), end, n), R.extend_tip(line, end, n))

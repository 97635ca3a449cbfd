"""The node curve centred in its hull and the skeleton aligned onto its members' curves (session 21)."""
import numpy as np
from shapely.geometry import Polygon, box

from mhmap.config import SkeletonConfig
from mhmap.mapping.node_geometry import centred_in_hull
from mhmap.mapping.skeleton import MemberCurve, SkeletonGeometry, align_to_curves, skeleton_of_shape


def _aligned(g, curves, p, cache=None):
    """``align_to_curves`` on plain curves (keyed by their index), with a fresh cache unless given."""
    return align_to_curves(g, [MemberCurve.of(i, c) for i, c in enumerate(curves)], p, {} if cache is None else cache)


def _line(y0, x0=0.3, x1=3.7, n=69):
    return np.c_[np.linspace(x0, x1, n), np.full(n, y0)]


def test_curve_moves_to_the_middle_of_a_swept_hull():
    hull = box(0.0, -0.15, 4.0, 0.25)                  # swept pipe, middle at y = 0.05
    out = centred_in_hull(_line(0.0), hull)
    assert np.allclose(out[:, 1], 0.05, atol=2e-3)
    assert np.allclose(out[:, 0], _line(0.0)[:, 0])    # moved across the tangent only


def test_end_caps_and_bare_body_do_not_pull_the_curve():
    # a swept box (0..2.5 m, middle y = 0.05) joined to a bare-body strip 0.05 m wide at y = -0.1
    hull = box(0.0, -0.15, 2.5, 0.25).union(box(2.5, -0.125, 4.0, -0.075))
    c = np.c_[np.linspace(0.1, 3.9, 77), np.zeros(77)]
    out = centred_in_hull(c, hull)
    # the curve is cut where the hull is narrower than the swept pipe: over the strip it says
    # nothing about the pipe's middle, and its hook there turned every fit (session 23)
    assert out[:, 0].max() < 2.55 and out[:, 0].min() == c[0, 0]
    assert np.allclose(out[out[:, 0] < 2.2, 1], 0.05, atol=3e-3)
    assert np.all(out[:, 1] > 0.04)                    # no pull towards the strip at y = -0.1
    # a curve in a hull narrower than the swept width everywhere is returned as it was
    thin = box(0.0, -0.02, 4.0, 0.03)
    assert np.array_equal(centred_in_hull(c, thin), c)


def test_skeleton_moves_onto_its_members_curves():
    p = SkeletonConfig()
    poly = box(0.0, -0.2, 4.0, 0.24)                   # middle y = 0.02, which the 5 cm raster misses
    g = skeleton_of_shape(poly, p)
    curves = [_line(0.02 + e) for e in (-0.006, 0.0, 0.006)]
    a = _aligned(g, curves, p)
    raw = max((s[2] for s in g.splices), key=len)
    new = max((s[2] for s in a.splices), key=len)
    mid = (new[:, 0] > 0.6) & (new[:, 0] < 3.4)
    assert np.abs(new[mid, 1] - 0.02).max() < 2e-3
    assert np.abs(raw[(raw[:, 0] > 0.6) & (raw[:, 0] < 3.4), 1] - 0.02).max() > 0.015   # the raster row it came from
    assert np.allclose(a.nodes[list(a.leaves)], [new[0], new[-1]]) or np.allclose(a.nodes[list(a.leaves)], [new[-1], new[0]])


def _tree():
    """A hand-made tree: leaf 0 -> branch 1 -> leaves 2 and 3, and its three edges."""
    e01 = _line(0.0, 0.0, 2.0, 41)
    e12 = _line(0.0, 2.0, 4.0, 41)
    e13 = np.c_[np.full(41, 2.0), np.linspace(0.0, 2.0, 41)]
    g = SkeletonGeometry(nodes=np.array([[0, 0], [2, 0], [4, 0], [2, 2]], float),
                         edges=((0, 1, e01), (1, 2, e12), (1, 3, e13)), leaves=(0, 2, 3), branches=(1,),
                         splices=())
    return g, (e01, e12, e13)


def test_branch_nodes_keep_their_place():
    # a hand-made tree: leaf 0 -> branch 1 -> leaves 2 and 3; curves 0.03 m to the left of every edge
    g, (e01, e12, e13) = _tree()
    curves = [e01 + [0, 0.03], e12 + [0, 0.03], e13 + [-0.03, 0]]
    a = _aligned(g, curves, SkeletonConfig())
    for i, j, pl in a.edges:                           # every edge still starts or ends at the branch node
        assert np.allclose(pl[0] if i == 1 else pl[-1], [2.0, 0.0])
    far = a.edges[0][2][:10]                           # away from the branch node: on the curves
    assert np.allclose(far[:, 1], 0.03, atol=2e-3)
    assert len(a.splices) == 3


def test_no_curves_leaves_the_skeleton_as_it_was():
    g = skeleton_of_shape(box(0.0, -0.2, 3.0, 0.2), SkeletonConfig())
    far = [_line(5.0)]                                  # no member curve runs alongside
    for curves in ([], far):
        a = _aligned(g, curves, SkeletonConfig())
        assert all(np.array_equal(x[2], y[2]) for x, y in zip(a.edges, g.edges))
        assert len(a.splices) == len(g.splices) and all(np.array_equal(x[2], y[2]) for x, y in zip(a.splices, g.splices))


def test_splices_are_made_once_by_the_alignment():
    # the map's generation builds the tree without splices; the alignment assembles them
    shape = box(0.0, -0.2, 3.0, 0.2)
    bare = skeleton_of_shape(shape, SkeletonConfig(), splices=False)
    assert bare.splices == () and bare.edges
    whole = skeleton_of_shape(shape, SkeletonConfig())
    a, b = _aligned(bare, [], SkeletonConfig()), _aligned(whole, [], SkeletonConfig())
    assert len(a.splices) == len(whole.splices) >= 1
    assert all(np.array_equal(x[2], y[2]) for x, y in zip(a.splices, b.splices))


def test_an_edge_is_reused_only_while_its_polyline_and_support_stay():
    # the tree of test_branch_nodes_keep_their_place; one curve beside each edge
    g, (e01, e12, e13) = _tree()
    p = SkeletonConfig()
    curves = [e01 + [0, 0.03], e12 + [0, 0.03], e13 + [-0.03, 0]]
    cache: dict = {}
    fresh = _aligned(g, curves, p)
    first = _aligned(g, curves, p, cache)
    again = _aligned(g, curves, p, cache)
    for x, y, z in zip(fresh.edges, first.edges, again.edges):
        assert np.array_equal(x[2], y[2]) and z[2] is y[2]        # the same result, the second time from the cache
    # a new curve beside the far half of edge 1→3 only: that edge is recomputed and pulled, the
    # others reused
    added = curves + [e13[20:] + [-0.09, 0]]
    third = _aligned(g, added, p, cache)
    assert third.edges[0][2] is first.edges[0][2] and third.edges[1][2] is first.edges[1][2]
    assert third.edges[2][2] is not first.edges[2][2]
    assert np.array_equal(third.edges[2][2], _aligned(g, added, p).edges[2][2])
    assert third.edges[2][2][-10:, 0].mean() < first.edges[2][2][-10:, 0].mean() - 0.01
    # the same key for other points (a curve object not the cached one) is not trusted
    moved = [curves[0] + [0, 0.02]] + curves[1:]
    fourth = _aligned(g, moved, p, cache)
    assert np.array_equal(fourth.edges[0][2], _aligned(g, moved, p).edges[0][2])

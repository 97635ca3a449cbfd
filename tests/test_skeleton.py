"""Skeleton generation (Algorithm 9) and skeleton maps (7.2) on synthetic hulls of real worlds."""
import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from mhmap.geometry.poses import compose, inverse, relative, transform_points
from mhmap.mapping.skeleton import generate_skeleton, longest_splice, polyline_length
from mhmap.mapping.skeleton_map import SkeletonMap
from sim.truth import truth_of
from sim.worlds import load_world


def disc_hulls(world, centres, r=1.0):
    fs = world.free_space
    return [fs.intersection(Point(*c).buffer(r)) for c in centres]


def test_straight_union_gives_one_path_along_the_pipe():
    w = load_world("straight")
    xs = np.linspace(w.free_space.bounds[0] + 1, w.free_space.bounds[2] - 1, 12)
    s = generate_skeleton(disc_hulls(w, [(x, w.start[1]) for x in xs]))
    assert len(s.branches) == 0 and len(s.leaves) == 2 and len(s.splices) == 1
    d = truth_of(w).distance_to_centreline(s.points())
    assert float(np.mean(d)) < 0.05


def test_T_union_contains_one_branch_near_the_true_junction():
    w = load_world("T_side_junction")
    tr = truth_of(w)
    pts = np.vstack([np.asarray(c)[::20] for c in tr.centreline])
    s = generate_skeleton(disc_hulls(w, pts))
    assert len(s.branches) == 1
    assert len(s.splices) == 3
    assert np.linalg.norm(s.branch_points[0] - tr.junctions[0]) < 0.2
    assert len(s.junction_points(1.0)) == 1


def test_junction_points_are_kept_for_moved_copies_and_per_min_arm():
    w = load_world("T_side_junction")
    tr = truth_of(w)
    s = generate_skeleton(disc_hulls(w, np.vstack([np.asarray(c)[::20] for c in tr.centreline])))
    pose = np.array([1.0, -2.0, 0.7])
    moved = s.transformed(pose)
    fresh = generate_skeleton(disc_hulls(w, np.vstack([np.asarray(c)[::20] for c in tr.centreline])))
    assert len(s.junction_points(1.0)) == 1 and len(s.junction_points(50.0)) == 0   # one memo entry each
    np.testing.assert_allclose(moved.junction_points(1.0), transform_points(pose, s.junction_points(1.0)), atol=1e-9)
    np.testing.assert_array_equal(moved.junction_points(1.0), fresh.transformed(pose).junction_points(1.0))
    assert len(moved.junction_points(50.0)) == 0


def test_transformed_geometry_is_a_rigid_move():
    w = load_world("L_left_junction")
    tr = truth_of(w)
    pts = np.vstack(tr.centreline)[::15]
    s = generate_skeleton(disc_hulls(w, pts))
    pose = np.array([1.0, -2.0, 0.7])
    t = s.transformed(pose)
    assert np.allclose(t.points(), transform_points(pose, s.points()))
    assert math.isclose(t.length, s.length, rel_tol=1e-9)
    assert math.isclose(polyline_length(longest_splice(t)), polyline_length(longest_splice(s)), rel_tol=1e-9)


def route_nodes(legs, spacing=0.4, half=1.4, width=0.17):
    """Fake nodes along route legs: (pose, curve in the pose frame, hull in the pose frame)."""
    out = []
    for leg in legs:
        leg = np.asarray(leg, float)
        line = LineString(leg)
        for s in np.arange(half, line.length - half + 1e-9, spacing):
            a = line.interpolate(s - half)
            b = line.interpolate(s + half)
            seg = [line.interpolate(t) for t in np.linspace(s - half, s + half, 60)]
            c = np.array([[p.x, p.y] for p in seg])
            p0, p1 = line.interpolate(s - 0.05), line.interpolate(s + 0.05)
            pose = np.array([line.interpolate(s).x, line.interpolate(s).y, math.atan2(p1.y - p0.y, p1.x - p0.x)])
            hull = LineString(c).buffer(width)
            inv = inverse(pose)
            hull_local = np.asarray(hull.exterior.coords)
            out.append((pose, transform_points(inv, c), transform_points(inv, hull_local)))
    return out


def T_route():
    # along the main pipe to the junction and up the arm, back down, then on to the right arm
    up = [(-4.5, 0.0), (2.2, 0.0), (2.2, 4.8)]
    back = [(2.2, 4.8), (2.2, 0.0), (-1.5, 0.0)]
    right = [(-1.5, 0.0), (2.2, 0.0), (7.5, 0.0)]
    return [up, back, right]


def T_route_through_first():
    # straight through the main pipe, back, and up into the side arm (the arm diverges)
    return [[(-4.5, 0.0), (7.5, 0.0)], [(7.5, 0.0), (2.2, 0.0), (2.2, 4.8)]]


@pytest.mark.parametrize("route", [T_route, T_route_through_first])
def test_skeleton_map_of_a_synthetic_T_has_one_branch_at_the_junction(route):
    w = load_world("T_side_junction")
    tr = truth_of(w)
    m = SkeletonMap()
    for k, (pose, curve, hull) in enumerate(route_nodes(route())):
        m.add_pose(k, pose, curve, hull)
        m.merge_skeletons()
    md = m.to_map_dict()
    assert len(md["junctions"]) == 1
    assert np.linalg.norm(np.asarray(md["junctions"][0]["xy"]) - tr.junctions[0]) < 0.4
    # every node kept its pose
    for k, (pose, _, _) in enumerate(route_nodes(route())):
        assert np.allclose(m.node_pose(k)[:2], pose[:2], atol=1e-9)


def test_moving_a_branch_moves_child_geometry_and_members_not_the_parent():
    m = SkeletonMap()
    nodes = route_nodes(T_route_through_first())
    for k, (pose, curve, hull) in enumerate(nodes):
        m.add_pose(k, pose, curve, hull)
    children = [sid for sid, s in m.skeletons.items() if s.parent is not None]
    assert children, "the right arm should diverge from the root"
    c = children[0]
    parent = m.skeletons[c].parent
    frame = m.skeletons[c].frame
    moved = m.with_branch(c, compose(frame, [0.3, 0.0, 0.0]))
    delta = compose(m.world_frame(parent), compose(compose(frame, [0.3, 0.0, 0.0]), inverse(frame)))
    shift = compose(delta, inverse(m.world_frame(parent)))
    # the child's world geometry is the old one moved rigidly
    assert np.allclose(moved.world_geometry(c).points(), transform_points(shift, m.world_geometry(c).points()))
    # its owned members move with it; parent members do not; the original map is untouched
    own_c = [k for k, (sid, _) in m.owner.items() if sid == c]
    own_p = [k for k, (sid, _) in m.owner.items() if sid == parent]
    assert own_c and own_p
    for k in own_c:
        assert np.allclose(moved.node_pose(k), compose(shift, m.node_pose(k)))
    for k in own_p:
        assert np.allclose(moved.node_pose(k), m.node_pose(k))
    assert np.allclose(m.skeletons[c].frame, frame)


def test_branch_on_parent_grid_is_on_the_parent():
    m = SkeletonMap()
    for k, (pose, curve, hull) in enumerate(route_nodes(T_route_through_first())):
        m.add_pose(k, pose, curve, hull)
    c = max(sid for sid, s in m.skeletons.items() if s.parent is not None)
    parent = m.skeletons[c].parent
    pp = m.world_geometry(parent).points()
    for arc in (0.5, 2.0, 4.0):
        f = compose(m.world_frame(parent), m.branch_on_parent(c, arc))
        assert np.min(np.hypot(*(pp - f[:2]).T)) < 0.06


def test_branch_grid_slides_the_child_without_rotating_it():
    """8.15: a grid location moves the branch along its parent; the child keeps its heading (the
    parent splice's tangent bends towards the branch near a junction and must not rotate it)."""
    m = SkeletonMap()
    for k, (pose, curve, hull) in enumerate(route_nodes(T_route_through_first())):
        m.add_pose(k, pose, curve, hull)
    c = max(sid for sid, s in m.skeletons.items() if s.parent is not None)
    own_c = [k for k, (sid, _) in m.owner.items() if sid == c]
    frame = m.skeletons[c].frame
    for arc in (0.5, 2.0, 4.0):
        f = m.branch_on_parent(c, arc)
        assert f[2] == pytest.approx(frame[2], abs=1e-12)
        moved = m.with_branch(c, f)
        for k in own_c:
            assert moved.node_pose(k)[2] == pytest.approx(m.node_pose(k)[2], abs=1e-9)
            # a pure translation: every child node moved by the same vector as the branch point
            t = compose(m.world_frame(m.skeletons[c].parent), f)[:2] - m.world_frame(c)[:2]
            assert np.allclose(moved.node_pose(k)[:2] - m.node_pose(k)[:2], t, atol=1e-9)

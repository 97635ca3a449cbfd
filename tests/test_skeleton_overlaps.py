"""Where skeletons meet. The map's terminals (``MapGraph.global_terminals``): a child's root on
its parent is not a terminal; two skeletons that end together (a doubled arm: the way back
mapped as a second skeleton over the first) keep their common end. The branch grid's host
(``SkeletonMap.branch_host``, 8.15): the parent splice through the branch point, kept by its
ends, so sliding the branch does not jump it onto another of the parent's arms."""
import math

import numpy as np
from shapely.geometry import box

from mhmap.geometry.poses import relative
from mhmap.mapping.skeleton_map import NodeData, SkeletonMap
from mhmap.mapping.skeleton import as_polygon, polyline_length

LINE = np.column_stack([np.linspace(-1.5, 1.5, 61), np.zeros(61)])
HULL = box(-1.6, -0.2, 1.6, 0.2)


def _child(m: SkeletonMap, k: int, parent: int, world_pose, branch=None) -> int:
    """A one-node child skeleton of ``parent`` whose frame (its branch point) is the world pose
    ``branch`` (default: the node's own world pose)."""
    world_pose = np.asarray(world_pose, float)
    frame = world_pose if branch is None else np.asarray(branch, float)
    m.nodes[k] = NodeData(k, LINE, as_polygon(HULL))
    sid = m._new_skeleton(parent, relative(m.world_frame(parent), frame), (k,))
    m.owner[k] = (sid, relative(frame, world_pose))
    return sid


def _straight_root(m: SkeletonMap, n: int = 4) -> None:
    for k in range(n):                      # a pipe from x = -1.5 to 1.5 + 0.4 (n - 1)
        m.add_pose(k, np.array([0.4 * k, 0.0, 0.0]), LINE, HULL)


def _near(terms, xy, tol=0.3) -> int:
    return int(sum(np.hypot(*(t - np.asarray(xy))) < tol for t in terms))


def test_doubled_arm_keeps_its_common_end():
    m = SkeletonMap()
    _straight_root(m)
    _child(m, 10, 0, [0.1, 0.08, 0.0])      # the same arm again, 8 cm aside: x -1.4 … 1.6
    m.regenerate()
    assert len(m.skeletons) == 2
    terms = m.global_terminals()
    assert _near(terms, [-1.45, 0.0]) == 1, terms     # the arm's end, once
    assert _near(terms, [2.7, 0.0]) == 1, terms       # the root's far end (not on the child)


def test_child_root_on_parent_is_not_a_terminal():
    m = SkeletonMap()
    _straight_root(m)
    _child(m, 10, 0, [0.6, 1.5, math.pi / 2])         # a side arm from (0.6, 0) up to (0.6, 3)
    m.regenerate()
    terms = m.global_terminals()
    assert _near(terms, [0.6, 0.0], tol=0.35) == 0, terms   # its root lies on the pipe
    assert _near(terms, [0.6, 3.0]) == 1 and _near(terms, [-1.5, 0.0]) == 1 and _near(terms, [2.7, 0.0]) == 1


def test_skeletons_meeting_head_on_drop_both_ends():
    """A parent that ends where its child starts and goes on the same way: their ends point at
    each other, so neither is an end of the map."""
    m = SkeletonMap()
    _straight_root(m, n=1)                            # x -1.5 … 1.5
    _child(m, 10, 0, [2.9, 0.0, 0.0])                  # x 1.4 … 4.4
    m.regenerate()
    terms = m.global_terminals()
    assert _near(terms, [1.45, 0.0]) == 0, terms
    assert _near(terms, [-1.5, 0.0]) == 1 and _near(terms, [4.4, 0.0]) == 1


def test_an_arm_reaching_beyond_a_skeleton_across_it_keeps_its_end():
    """An arm (up from x = 0.6, its skeleton's tip at y = 3.1) whose tip lies within
    ``terminal_contained`` of another skeleton across it: when that skeleton's points near the
    tip all lie at least 0.1 m behind it (``_PROTRUSION``), the arm is mapped beyond it and its
    tip is the map's terminal (explored X s4, session 34: the north arm's frontier was hidden by
    a hooked stub 0.15 m short of it); a skeleton level with the tip still contains it."""
    for y, kept in ((2.85, True), (2.95, True), (3.05, False)):
        m = SkeletonMap()
        _straight_root(m)
        _child(m, 10, 0, [0.6, 1.5, math.pi / 2])        # the arm, (0.6, 0) … (0.6, 3.1)
        _child(m, 11, 0, [0.6, y, 0.0])                  # a pipe across it at height y
        m.regenerate()
        terms = m.global_terminals()
        assert _near(terms, [0.6, 3.1], tol=0.1) == int(kept), (y, terms)
        assert _near(terms, [-1.0, y]) == 1 and _near(terms, [2.2, y]) == 1


def _tee_root(m: SkeletonMap) -> None:
    """A root skeleton shaped as a T: a pipe along x (-1.5 … 3.1) and an arm up from x = 0.3
    (to y = 3), all one skeleton; its longest splice runs from the pipe's right end up the arm."""
    _straight_root(m, n=5)
    m.add_pose(5, np.array([0.3, 1.5, math.pi / 2]), LINE, HULL, force_member=True)
    m.regenerate()


def test_branch_host_passes_the_branch_point():
    m = SkeletonMap()
    _tee_root(m)
    child = _child(m, 10, 0, [-1.0, -1.4, -math.pi / 2], branch=[-1.0, 0.0, -math.pi / 2])   # off the pipe's left part
    bp = m.skeletons[child].frame[:2]                       # its branch point, parent frame
    longest = max((p[2] for p in m.skeletons[0].geometry.splices), key=polyline_length)
    assert np.min(np.hypot(*(longest - bp).T)) > 0.5       # the old u-space misses it
    host = m.branch_host(child)
    d = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(host, axis=0).T))])
    i = int(np.argmin(np.hypot(*(host - bp).T)))
    assert np.hypot(*(host[i] - bp)) < 0.1
    moved = m.branch_on_parent(child, float(d[i]))          # the grid's own bin: no jump
    assert np.hypot(*(moved[:2] - bp)) < 0.1


def test_branch_host_is_kept_by_its_ends():
    m = SkeletonMap()
    _tee_root(m)
    child = _child(m, 10, 0, [-1.0, -1.4, -math.pi / 2], branch=[-1.0, 0.0, -math.pi / 2])
    m.fix_branch_host(child)
    host = m.branch_host(child)
    slid = m.with_branch(child, m.branch_on_parent(child, 2.5))   # slid along the pipe
    again = slid.branch_host(child)
    assert len(again) == len(host) and np.allclose(again, host)  # same splice, same direction


WIDE = box(-1.6, -0.25, 1.6, 0.25)        # a 0.5 m pipe


def _wide_pipe_with_branches(xs) -> SkeletonMap:
    """A 0.5 m pipe along x (-1.5 … 3.1) with a one-node branch going up from each x in ``xs``."""
    m = SkeletonMap()
    for k in range(5):
        m.add_pose(k, np.array([0.4 * k, 0.0, 0.0]), LINE, WIDE)
    for i, x in enumerate(xs):
        k = 10 + i
        m.nodes[k] = NodeData(k, LINE, as_polygon(WIDE))
        frame = np.array([x, 0.0, math.pi / 2 if i % 2 == 0 else -math.pi / 2])
        sid = m._new_skeleton(0, relative(m.world_frame(0), frame), (k,))
        m.owner[k] = (sid, np.array([1.5, 0.0, 0.0]))
    m.regenerate()
    return m


def test_branch_points_of_one_crossing_are_one_junction():
    """Two arms leaving a 0.5 m pipe 0.45 m apart (beyond ``junction_cluster``, 0.4 m) — an X
    whose medial axis splits in two — make one junction; 2 m apart they make two."""
    crossing = _wide_pipe_with_branches([0.6, 1.05])
    assert len(crossing.junctions()) == 1
    assert sorted(crossing.junctions()[0]["children"]) == [1, 2]
    apart = _wide_pipe_with_branches([0.0, 2.0])
    assert len(apart.junctions()) == 2

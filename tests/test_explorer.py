"""The Explorer's decisions on hand-made map states (no body physics, no mapping): where it goes,
which way it steers, when it stops, and which frontier it prefers when hypotheses disagree."""
import networkx as nx
import numpy as np
import pytest

from mhmap.config import MhmapConfig, ExploreConfig
from mhmap.explore.explorer import Explorer
from mhmap.explore.frontier import Landmark, frontiers, hypotheses
from mhmap.explore.planner import RoutePlanner
from mhmap.io.experience import NodeRecord


class FakeMap:
    """A skeleton map of straight polylines (each sampled every 5 cm), terminals given."""

    def __init__(self, polylines, terminals, node_pose=(0.0, 0.0, 0.0)):
        pts, g = [], nx.Graph()
        for pl in polylines:
            pl = np.asarray(pl, float)
            seg = []
            for a, b in zip(pl[:-1], pl[1:]):
                n = max(int(np.ceil(np.hypot(*(b - a)) / 0.05)), 1)
                seg.extend(a + (b - a) * t for t in np.arange(n) / n)
            seg.append(pl[-1])
            base = len(pts)
            pts.extend(seg)
            for i in range(len(seg) - 1):
                g.add_edge(base + i, base + i + 1, weight=float(np.hypot(*(seg[i + 1] - seg[i]))))
        P = np.array(pts)
        for i in range(len(P)):            # join polylines at shared points
            for j in np.nonzero(np.hypot(*(P - P[i]).T) < 0.03)[0]:
                if j != i:
                    g.add_edge(i, int(j), weight=0.0)
        self.P, self.g = P, g
        self.terms = np.asarray(terminals, float).reshape(-1, 2)
        self.pose = np.asarray(node_pose, float)

    def merged_graph(self):
        return self.g, self.P

    def global_terminals(self):
        return self.terms

    def skeleton_points(self):
        return self.P, np.zeros(len(self.P), int)

    def node_pose(self, k):
        return self.pose


class FakeHyp:
    def __init__(self, m):
        self.map = m


class FakeMapper:
    def __init__(self, maps_and_shares):
        self.hyps = {i: FakeHyp(m) for i, (m, _) in enumerate(maps_and_shares)}
        self._shares = {i: s for i, (_, s) in enumerate(maps_and_shares)}

    def shares(self):
        return dict(self._shares)

    @property
    def poses(self):
        return np.array([self.hyps[0].map.pose])


MAIN = [(-5.0, 0.0), (6.0, 0.0)]
ARM = [(2.0, 0.0), (2.0, 3.0)]


def explorer_at(mapper, cfg=MhmapConfig()):
    ex = Explorer(body=None, mapper=mapper, sensor=None, cfg=cfg)
    rest = np.zeros(cfg.robot.n_joints)      # a straight body: tail at x - 2.925, head at x + 2.925
    ex.nodes.append(NodeRecord(0, "front", "0", rest, rest[None, :], np.zeros((1, 3)), np.zeros(3)))
    return ex


def dead(x, y, pose=(0.0, 0.0, 0.0)):
    """A dead-end landmark at world (x, y), stored in node 0's frame at ``pose``."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = np.array([x - pose[0], y - pose[1]])
    return Landmark("dead", 0, (float(c * d[0] + s * d[1]), float(-s * d[0] + c * d[1])))


def test_t_with_one_unexplored_arm_goes_there_backing_the_head_out_first():
    m = FakeMap([MAIN, ARM], [(-5.0, 0.0), (6.0, 0.0), (2.0, 3.0)], node_pose=(0.0, 0.0, 0.0))
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 0.0), dead(6.0, 0.0)]
    c = ex.choose(hypotheses(ex.mapper))
    assert np.allclose(c.frontier.xy, (2.0, 3.0))
    # the head (x = 2.925) is past the junction at x = 2: back it out first
    assert c.plan.kind == "clear-head" and c.plan.move.direction == "b"
    # once the head is behind the junction, the arm is ahead and to the left
    m.pose = np.array([-1.5, 0.0, 0.0])
    ex.landmarks = [dead(-5.0, 0.0, m.pose), dead(6.0, 0.0, m.pose)]
    c = ex.choose(hypotheses(ex.mapper))
    assert c.plan.kind == "ahead" and (c.plan.move.direction, c.plan.move.steer) == ("f", "left")
    # mirrored (arm to the right): steer right
    m2 = FakeMap([MAIN, [(2.0, 0.0), (2.0, -3.0)]], [(-5.0, 0.0), (6.0, 0.0), (2.0, -3.0)], node_pose=(-1.5, 0.0, 0.0))
    ex2 = explorer_at(FakeMapper([(m2, 1.0)]))
    ex2.landmarks += [dead(-5.0, 0.0, (-1.5, 0, 0)), dead(6.0, 0.0, (-1.5, 0, 0))]
    c = ex2.choose(hypotheses(ex2.mapper))
    assert (c.plan.move.direction, c.plan.move.steer) == ("f", "right")


def test_frontier_behind_the_tail_is_reached_backwards_and_straight_ahead_forwards():
    m = FakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)], node_pose=(0.0, 0.0, 0.0))
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks.append(dead(6.0, 0.0))
    c = ex.choose(hypotheses(ex.mapper))
    assert c.plan.kind == "behind" and (c.plan.move.direction, c.plan.move.steer) == ("b", "straight")
    assert c.plan.remaining == pytest.approx(5.0 - 2.925, abs=0.1)
    ex.landmarks[-1] = dead(-5.0, 0.0)
    c = ex.choose(hypotheses(ex.mapper))
    assert c.plan.kind == "ahead" and c.plan.move.direction == "f"


def test_all_terminals_dead_ends_the_exploration_complete_without_moving():
    m = FakeMap([MAIN, ARM], [(-5.0, 0.0), (6.0, 0.0), (2.0, 3.0)])
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 0.0), dead(6.0, 0.0), dead(2.0, 3.0)]
    assert ex.step() is None            # body is None: it would raise if the explorer moved
    assert ex.exit_reason == "complete" and ex.steps == []
    # a place given up (not a dead end) ends it as stuck
    ex2 = explorer_at(FakeMapper([(m, 1.0)]))
    ex2.landmarks += [dead(-5.0, 0.0), dead(6.0, 0.0), Landmark("gave_up", 0, (2.0, 3.0))]
    assert ex2.step() is None and ex2.exit_reason == "stuck"


def test_disputed_branch_is_preferred_by_its_dispute_bonus():
    # hypothesis A (0.6): the main pipe only; B (0.4): also a long side arm. Both leave the main
    # pipe's east end open. The arm is farther (5.375 m of head travel against 4.575 m), but only
    # B has it: visiting it resolves the branch decision.
    arm = [(2.0, 0.0), (2.0, 4.8)]
    pose = (-1.5, 0.0, 0.0)
    a = FakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)], node_pose=pose)
    b = FakeMap([MAIN, arm], [(-5.0, 0.0), (6.0, 0.0), (2.0, 4.8)], node_pose=pose)
    mapper = FakeMapper([(a, 0.6), (b, 0.4)])
    ex = explorer_at(mapper)
    ex.landmarks.append(dead(-5.0, 0.0, pose))
    fr = frontiers(hypotheses(mapper), ex.landmarks, explained=0.8, same=0.6, min_weight=0.1)
    weights = {tuple(np.round(f.xy, 1)): round(f.weight, 3) for f in fr}
    assert weights == {(6.0, 0.0): 1.0, (2.0, 4.8): 0.4}
    c = ex.choose(hypotheses(mapper))
    assert np.allclose(c.frontier.xy, (2.0, 4.8)) and c.frontier.disputed and c.frontier.owner == 1
    assert (c.plan.move.direction, c.plan.move.steer) == ("f", "left")
    # without the bonus the nearer, undisputed east end wins: the bonus is what decides
    cfg = MhmapConfig(explore=ExploreConfig(dispute_bonus=0.0))
    ex0 = explorer_at(mapper, cfg)
    ex0.landmarks.append(dead(-5.0, 0.0, pose))
    assert np.allclose(ex0.choose(hypotheses(mapper)).frontier.xy, (6.0, 0.0))
    # a branch below min_weight is not a frontier at all
    low = FakeMapper([(a, 0.95), (b, 0.05)])
    ex1 = explorer_at(low)
    ex1.landmarks.append(dead(-5.0, 0.0, pose))
    assert np.allclose(ex1.choose(hypotheses(low)).frontier.xy, (6.0, 0.0))


def test_a_tip_at_a_felt_dead_end_blocks_that_direction():
    m = FakeMap([MAIN, ARM], [(-5.0, 0.0), (6.0, 0.0), (2.0, 3.0)], node_pose=(0.0, 0.0, 0.0))
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(2.9, 0.0), dead(-5.0, 0.0), dead(6.0, 0.0)]     # the head stalled where it is
    assert ex.blocked_directions() == {"f"}
    c = ex.choose(hypotheses(ex.mapper))
    assert c.plan.move.direction == "b"


def test_no_turn_into_an_arm_with_too_little_room_behind():
    """Room behind a junction (mhmap.explore.planner): the tail stands at an X's junction with
    the head in a 5.8 m dead-end arm (less than the 5.85 m body). Turning the tail into the north
    or south arm now could catch the body in two short arms for good; it backs straight into the
    long west arm first. With an open east arm behind it, it turns at once."""
    west, north, south = [(-8.0, 0.0), (2.0, 0.0)], [(2.0, 0.0), (2.0, 3.0)], [(2.0, 0.0), (2.0, -3.0)]
    pose = (5.025, 0.0, 0.0)                 # tail at x = 2.1, head at x = 7.95
    short = FakeMap([west, [(2.0, 0.0), (7.8, 0.0)], north, south],
                    [(-8.0, 0.0), (7.8, 0.0), (2.0, 3.0), (2.0, -3.0)], node_pose=pose)
    ex = explorer_at(FakeMapper([(short, 1.0)]))
    ex.landmarks += [dead(-8.0, 0.0, pose), dead(7.8, 0.0, pose)]
    c = ex.choose(hypotheses(ex.mapper))
    assert c.frontier.xy[0] == pytest.approx(2.0) and abs(c.frontier.xy[1]) == pytest.approx(3.0)
    assert c.plan.kind == "clear-head" and (c.plan.move.direction, c.plan.move.steer) == ("b", "straight")
    # the same junction with an open east arm: room enough behind, the tail turns into the arm
    open_east = FakeMap([west, [(2.0, 0.0), (12.0, 0.0)], north, south],
                        [(-8.0, 0.0), (12.0, 0.0), (2.0, 3.0), (2.0, -3.0)], node_pose=pose)
    ex = explorer_at(FakeMapper([(open_east, 1.0)]))
    ex.landmarks += [dead(-8.0, 0.0, pose)]
    c = ex.choose(hypotheses(ex.mapper))
    assert c.plan.kind == "behind" and c.plan.move.direction == "b" and c.plan.move.steer in ("left", "right")
    # ... and with no arm that has the room (a short west arm too), it turns anyway
    cramped = FakeMap([[(-3.0, 0.0), (2.0, 0.0)], [(2.0, 0.0), (7.8, 0.0)], north, south],
                      [(-3.0, 0.0), (7.8, 0.0), (2.0, 3.0), (2.0, -3.0)], node_pose=pose)
    ex = explorer_at(FakeMapper([(cramped, 1.0)]))
    ex.landmarks += [dead(-3.0, 0.0, pose), dead(7.8, 0.0, pose)]
    c = ex.choose(hypotheses(ex.mapper))
    assert c.plan.kind == "behind" and c.plan.move.steer in ("left", "right")


def test_room_behind_a_junction_is_read_at_the_hub_not_at_a_tangle_node_up_the_arm():
    """Overlapping skeletons make more graph junctions at one junction of the pipe: here a short
    spur 0.5 m up the north arm. Read from that node (the last junction before the target), the
    dead-end east arm behind the tail has 6.1 m of room, more than the 5.85 m body; read from the
    X's hub it has 5.8 m. The tail must not turn north (built-in X s0, session 34: caught in the
    north and east arms for good); it backs straight into the long west arm first."""
    west, north, south = [(-8.0, 0.0), (2.0, 0.0)], [(2.0, 0.0), (2.0, 3.0)], [(2.0, 0.0), (2.0, -3.0)]
    pose = (5.025, 0.0, 0.0)                 # tail at x = 2.1, head at x = 7.95
    for spur in ([(2.0, 0.5), (1.9, 0.5)], [(2.0, 0.55), (2.1, 0.55)]):
        m = FakeMap([west, [(2.0, 0.0), (7.8, 0.0)], north, south, spur],
                    [(-8.0, 0.0), (7.8, 0.0), (2.0, 3.0), (2.0, -3.0)], node_pose=pose)
        ex = explorer_at(FakeMapper([(m, 1.0)]))
        ex.landmarks += [dead(-8.0, 0.0, pose), dead(7.8, 0.0, pose)]
        c = ex.choose(hypotheses(ex.mapper))
        assert c.frontier.xy == pytest.approx((2.0, 3.0))
        assert c.plan.kind == "clear-head" and (c.plan.move.direction, c.plan.move.steer) == ("b", "straight")


def test_a_clearing_tail_at_a_junction_takes_the_arm_mapped_long_not_the_unexplored_straight_one():
    """The head stands at the dead end of a short arm (east), the tail 0.5 m past the X's hub, and
    the target arm (south) needs the head back at the hub: the tail must back 5.4 m into an arm.
    Straight on (west) is unexplored, 1.5 m mapped; it may end short, and the body would be
    caught between two short arms (generated junction2 2049, session 35). The north arm is
    mapped 9 m long: the tail is steered into it. With the west arm mapped 8 m long, straight."""
    pose = (4.425, 0.0, 0.0)                           # tail at x = 1.5, head at x = 7.35
    east, north, south = [(2.0, 0.0), (7.4, 0.0)], [(2.0, 0.0), (2.0, 9.0)], [(2.0, 0.0), (2.0, -3.0)]
    for west, west_end_dead, steer in (([(2.0, 0.0), (0.5, 0.0)], False, "right"),
                                       ([(2.0, 0.0), (-6.0, 0.0)], True, "straight")):
        m = FakeMap([east, north, south, west], [(7.4, 0.0), (2.0, 9.0), (2.0, -3.0), west[-1]], node_pose=pose)
        ex = explorer_at(FakeMapper([(m, 1.0)]))
        ex.landmarks += [dead(7.4, 0.0, pose), dead(2.0, 9.0, pose)] + ([dead(*west[-1], pose)] if west_end_dead else [])
        views = hypotheses(ex.mapper)
        fronts = ex.open_frontiers(views)
        south_end = next(f for f in fronts if np.allclose(f.xy, (2.0, -3.0)))
        planner = RoutePlanner(views[0], 0, ex.body_local(), ex.ecfg, [f.xy for f in fronts])
        plan = ex.avoiding(planner.plan(south_end.xy), ex.blocked_directions(views))
        assert plan.kind == "clear-head" and (plan.move.direction, plan.move.steer) == ("b", steer)


def test_a_turn_through_a_tangle_of_junction_nodes_is_read_from_before_the_tangle():
    """Overlapping skeletons make two graph junctions 0.25 m apart at one junction of the pipe,
    and the route hops between them at 37°. The head stands just past the second; the arm it is
    to take runs straight on from the pipe it came along. Read over the hop, the turn is a left
    one (the head would be steered into the side arm there, generated junction2 2049, session
    35); read from before the tangle it is straight."""
    pipe, hop, on = [(-5.0, 0.0), (2.0, 0.0)], [(2.0, 0.0), (2.2, -0.15)], [(2.2, -0.15), (6.0, -0.15)]
    north, south = [(2.0, 0.0), (2.0, 3.0)], [(2.2, -0.15), (2.2, -3.0)]
    pose = (-0.525, -0.15, 0.0)                        # head at x = 2.4, 0.2 m past the second node
    m = FakeMap([pipe, hop, on, north, south], [(-5.0, 0.0), (6.0, -0.15), (2.0, 3.0), (2.2, -3.0)], node_pose=pose)
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 0.0, pose), dead(2.0, 3.0, pose), dead(2.2, -3.0, pose)]
    c = ex.choose(hypotheses(ex.mapper))
    assert c.frontier.xy == pytest.approx((6.0, -0.15))
    assert c.plan.kind == "ahead" and (c.plan.move.direction, c.plan.move.steer) == ("f", "straight")


def test_remembered_frontier_is_kept_until_the_map_covers_the_place_the_body_lies_over():
    """A remembered frontier (one no map shows any more) is checked off only when the body lies
    over it *and* the most probable map covers it: the head that entered an arm whose short new
    branch was merged back into the main pipe has not mapped the arm."""
    m = FakeMap([[(-5.0, 1.0), (6.0, 1.0)]], [(-5.0, 1.0), (6.0, 1.0)])   # the map 1 m beside the body
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 1.0), dead(6.0, 1.0)]
    ex.memory = [Landmark("seen", 0, (2.0, 0.0))]         # on the body line (tail x -2.925 .. head x 2.925)
    ex._remember(hypotheses(ex.mapper))
    assert len(ex.memory) == 1                            # body over it, map not: still to explore
    assert any(np.allclose(f.xy, (2.0, 0.0)) for f in ex.open_frontiers())
    m2 = FakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)])      # now the map passes there
    ex2 = explorer_at(FakeMapper([(m2, 1.0)]))
    ex2.landmarks += [dead(-5.0, 0.0), dead(6.0, 0.0)]
    ex2.memory = [Landmark("seen", 0, (2.0, 0.0)), Landmark("seen", 0, (2.0, -3.0))]
    ex2._remember(hypotheses(ex2.mapper))
    assert [mm.xy for mm in ex2.memory] == [(2.0, -3.0)]  # checked; the one away from the body stays


def test_a_given_up_phantom_closes_only_its_own_place():
    """A frontier given up at a junction (T_bottom s1: the skeleton's bulge into the far wall)
    does not close the real arm's terminal that appears 0.72 m from it, as a dead end would;
    and once every map has lost the phantom, running out of frontiers is ``complete``."""
    down = [(2.0, 0.0), (2.0, -0.8)]
    m = FakeMap([MAIN, down], [(-5.0, 0.0), (6.0, 0.0), (2.0, -0.8)])
    given = Landmark("gave_up", 0, (2.355, -0.178))
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 0.0), dead(6.0, 0.0), given]
    assert [f.xy for f in ex.open_frontiers()] == [(2.0, -0.8)]
    ex.landmarks[-1] = dead(2.355, -0.178)                 # a dead end there would close it
    assert ex.open_frontiers() == []
    # the phantom's own terminal is closed by the give-up; while it stands, the end is stuck
    ph = FakeMap([MAIN, [(2.0, 0.0), (2.355, -0.178)]], [(-5.0, 0.0), (6.0, 0.0), (2.355, -0.1)])
    ex2 = explorer_at(FakeMapper([(ph, 1.0)]))
    ex2.landmarks += [dead(-5.0, 0.0), dead(6.0, 0.0), given]
    assert ex2.step() is None and ex2.exit_reason == "stuck"
    # the map no longer shows it: complete
    gone = FakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)])
    ex3 = explorer_at(FakeMapper([(gone, 1.0)]))
    ex3.landmarks += [dead(-5.0, 0.0), dead(6.0, 0.0), given]
    assert ex3.step() is None and ex3.exit_reason == "complete"


def test_a_probe_given_up_leaves_the_arm_terminal_open():
    """Steering at a mouth maps the arm's first metre (explored X s2: the up arm's terminal 0.21 m
    from the probe given up): that terminal stays a frontier; a felt end there closes it."""
    up = [(2.2, 0.0), (2.4, 1.1)]
    m = FakeMap([MAIN, up], [(-5.0, 0.0), (6.0, 0.0), (2.4, 1.1)])
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks += [dead(-5.0, 0.0), dead(6.0, 0.0), Landmark("probed", 0, (2.41, 0.89))]
    assert [f.xy for f in ex.open_frontiers()] == [(2.4, 1.1)]
    ex.landmarks[-1] = Landmark("blocked", 0, (2.41, 0.89))
    assert ex.open_frontiers() == []


def _chase(ex, far_end, n: int) -> list:
    """``n`` moves of ``ex`` that all go (status ok, the body not moved), towards the far end
    of a straight pipe that ``far_end(i)`` puts at move ``i``; the events the explorer judged."""
    from mhmap.body import Felt
    events = []
    for i in range(n):
        x = far_end(i)
        ex.mapper.hyps[0].map = FakeMap([[(-5.0, 0.0), (x, 0.0)]], [(-5.0, 0.0), (x, 0.0)])
        views = hypotheses(ex.mapper)
        c = ex.choose(views)
        if c is None:       # nothing left to explore
            break
        gap = ex._tip_gap(c.plan.move.direction, c.frontier.xy, views[0])     # as Explorer.step
        ev = ex.judge(c.plan.move, Felt("ok"), c, views, gap)
        ex._record(c, c.plan.move, Felt("ok"), ev, views, gap)
        events.append(ev)
    return events


def test_a_target_that_recedes_as_the_map_grows_is_not_given_up():
    # the far terminal moves on 0.45 m a move (the map growing ahead of the head) for more than
    # target_moves moves: that is progress, and the target is kept
    cfg = MhmapConfig()
    ex = explorer_at(FakeMapper([(FakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)]), 1.0)]), cfg)
    ex.landmarks.append(dead(-5.0, 0.0))
    n = cfg.explore.target_moves + 10
    events = _chase(ex, lambda i: 6.0 + 0.45 * i, n)
    assert len(events) == n and "gave_up" not in events
    # a target that stays where it is, chased as long without being reached, is given up at
    # the budget (the rule the receding target must not trip)
    ex = explorer_at(FakeMapper([(FakeMap([MAIN], [(-5.0, 0.0), (6.0, 0.0)]), 1.0)]), cfg)
    ex.landmarks.append(dead(-5.0, 0.0))
    events = _chase(ex, lambda i: 6.0, n)
    assert events.index("gave_up") == cfg.explore.target_moves - 1 and len(events) == cfg.explore.target_moves


def test_a_target_just_beyond_the_head_round_a_corner_is_steered_into():
    # a fresh arm's skeleton reaches only 0.45 m past the head, turning left: the turn is read
    # from the target's own direction (the route is shorter than look_to), not taken as straight
    spur = [(3.0, 0.0), (3.2, 0.4)]
    m = FakeMap([[(-5.0, 0.0), (3.0, 0.0)], spur], [(-5.0, 0.0), (3.2, 0.4)])
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks.append(dead(-5.0, 0.0))
    c = ex.choose(hypotheses(ex.mapper))
    assert np.allclose(c.frontier.xy, (3.2, 0.4))
    assert (c.plan.kind, c.plan.move.direction, c.plan.move.steer) == ("ahead", "f", "left")
    # mirrored: right
    m = FakeMap([[(-5.0, 0.0), (3.0, 0.0)], [(3.0, 0.0), (3.2, -0.4)]], [(-5.0, 0.0), (3.2, -0.4)])
    ex = explorer_at(FakeMapper([(m, 1.0)]))
    ex.landmarks.append(dead(-5.0, 0.0))
    c = ex.choose(hypotheses(ex.mapper))
    assert (c.plan.kind, c.plan.move.direction, c.plan.move.steer) == ("ahead", "f", "right")


def test_a_head_just_inside_the_side_arm_keeps_steering_into_it():
    # a Y at J = (3, 0): the stem and arm A run on along +x (the straightest), arm B leaves at
    # +40 degrees. The head has turned into B, one joint past J, and points along B, so the
    # route ahead of the tip is straight; but a tip still in the junction's mouth keeps the
    # arm only when it is steered into it (a straight move takes the straightest arm), so the
    # move is steered left, the side B lies on, seen from the stem
    from dataclasses import replace as dc_replace
    from mhmap.explore.frontier import body_points
    cfg = MhmapConfig()
    cfg = dc_replace(cfg, explore=dc_replace(cfg.explore, junction_near=0.5))   # J 0.45 m behind the tip
    phi = np.zeros(cfg.robot.n_joints)
    phi[-3] = -np.radians(40.0)              # the bend (to the left) three joints (0.45 m) behind the head
    pts = body_points(phi, cfg.robot, cfg.gpac)
    b = len(pts) - 4                         # the bend's joint
    trunk = pts[b] - pts[b - 6]
    th = -np.arctan2(trunk[1], trunk[0])
    c, s_ = np.cos(th), np.sin(th)
    J = np.array([3.0, 0.0])
    xy = J - np.array([c * pts[b][0] - s_ * pts[b][1], s_ * pts[b][0] + c * pts[b][1]])
    pose = (float(xy[0]), float(xy[1]), float(th))
    end_b = tuple(J + 3.0 * np.array([np.cos(np.radians(40)), np.sin(np.radians(40))]))
    m = FakeMap([[(-5.0, 0.0), (3.0, 0.0)], [(3.0, 0.0), (6.0, 0.0)], [(3.0, 0.0), end_b]],
                [(-5.0, 0.0), (6.0, 0.0), end_b], node_pose=pose)
    ex = Explorer(body=None, mapper=FakeMapper([(m, 1.0)]), sensor=None, cfg=cfg)
    ex.nodes.append(NodeRecord(0, "front", "0", phi, phi[None, :], np.zeros((1, 3)), np.zeros(3)))
    ex.landmarks += [dead(-5.0, 0.0, pose), dead(6.0, 0.0, pose)]
    c = ex.choose(hypotheses(ex.mapper))
    assert np.allclose(c.frontier.xy, end_b)
    assert (c.plan.kind, c.plan.move.direction, c.plan.move.steer) == ("ahead", "f", "left")

"""Routes on a map hypothesis' skeleton graph, turned into the next concertina move.

The robot is a 6 m body lying along the pipe. A route from its midpoint (the GPAC frame of the
latest node) to a target runs along the skeleton graph of the map (the merged graph of 7.2.3,
networkx shortest path). Where the route leaves the body decides the move:

* past the head: the target is ahead — step forward, steering at the next junction the way the
  route turns there (``left`` / ``right`` / ``straight``, seen in the direction of travel);
* past the tail: the target is behind — step backward, steering the tail the same way;
* from under the body (the target's arm branches off between the tips, e.g. a side arm the head
  has already passed): first move the nearer tip back over the branch (``clear-head``: step
  backward until the head is behind the junction; ``clear-tail``: forward), then it is ahead.
  A clearing move whose leading tip stands at a junction itself goes into an arm mapped long
  enough for the move, not into an unexplored one that may end short.

A turn that starts closer than ``turn_clearance`` beyond the leading tip still counts as under
the body: the head must be behind the mouth of the arm to be able to turn into it. A probe's
route (:mod:`mhmap.explore.probes`) turns sharply at the skeleton point nearest the swelling,
which lies forward of the mouth's centre (the head swells into the mouth as it passes it), so a
probe asks for the tip ``probe_clearance`` *before* the turn (explored tuning set, session 30:
X junction 1047 backed its head to 0.2 m past the up arm's mouth, steered four times past it
and gave the arm up).

**In the mouth.** A tip that has just turned into a side arm points along it, so the route ahead
of it is straight. But while the junction (a graph node with three arms or more) lies within
``junction_near`` behind the tip, the tip still stands in the mouth, and a straight move lets the
body take the straightest arm there, back out of the side arm. So the move stays steered to the
side the route turns to at that junction until the tip is past it (explored report set,
session 26: junction3 2050 went in and out of its side arm until it gave the arm up).

**Room behind a junction.** A tip that turns into an arm at junction J can come back to J only if
the other end of the body can then lie a whole body length beyond J on the side it trails from.
If that side (the arms behind J the route comes from, as far as the map knows them: a frontier
counts as endless) is shorter than the body, and the new arm turns out short too, the body is
caught in the two arms for good — it can reach neither J nor anything else (seen on the built-in
X: the tail taken from the east dead end into the south arm, 5.5 m + 5 m of pipe for a 6 m body).
So when the trailing side lacks the room and the arm straight on at J has it, the tip does not
turn: it goes on straight (a clearing move) until the other tip has passed J, and leads from
there. When no such arm has the room either, it turns anyway.
"""
from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from ..body import Move
from ..geometry.curves import resample_polyline
from ..geometry.poses import transform_points
from ..mapping.skeleton import SkeletonError


@dataclass(frozen=True)
class Route:
    """A route on one hypothesis' graph from the body midpoint to ``target``."""
    points: np.ndarray          # (n, 2) world polyline, midpoint end first, target last
    length: float               # [m] along the graph (plus the straight gaps at both ends)
    nodes: tuple = ()           # the graph nodes it passes, in order


@dataclass(frozen=True)
class Plan:
    """The next move towards a target: ``kind`` is 'ahead', 'behind', 'clear-head' or
    'clear-tail'; ``remaining`` the route length from the leading tip to the target (ahead /
    behind only); ``route`` the route it was read from; ``travel`` how far the body must move to
    bring a tip there (clearing included)."""
    move: Move
    kind: str
    route: Route
    remaining: float
    travel: float = float("nan")    # [m] the leading tip's travel to the target (see RoutePlanner.plan)
    clear_steers: tuple = ()        # clearing plans: (steer of the forward clearing, of the backward)


class RoutePlanner:
    """Shortest routes on one hypothesis' skeleton graph from a fixed body posture (one per
    hypothesis and node: the graph search runs once, every target reuses it)."""

    def __init__(self, view, node: int, body_local: np.ndarray, cfg, opens=()):
        self.cfg = cfg
        self.opens = np.asarray(list(opens), float).reshape(-1, 2)    # open frontiers (world)
        self._arm_cache: dict = {}                                  # junction hub node -> its arms
        self.pose = np.asarray(view.map.node_pose(node), float)
        self.body = transform_points(self.pose, body_local)          # (N+1, 2) world, tail → head
        seg = np.linalg.norm(np.diff(self.body, axis=0), axis=1)
        self.body_arc = np.concatenate([[0.0], np.cumsum(seg)])
        try:
            g, P = view.map.merged_graph()
        except SkeletonError:
            g, P = nx.Graph(), np.zeros((0, 2))
        self.graph, self.P = g, np.asarray(P, float).reshape(-1, 2)
        self.dist, self.paths, self.src = {}, {}, None
        if len(self.P):
            tree = cKDTree(self.P)
            self.tree = tree
            self.src = int(tree.query(self.pose[:2])[1])
            if self.src in g:
                self.dist, self.paths = nx.single_source_dijkstra(g, self.src, weight="weight")
            else:
                self.dist, self.paths = {self.src: 0.0}, {self.src: [self.src]}

    # ------------------------------------------------------------------ routes
    def route(self, target) -> Route:
        """The graph route to ``target``: to the reachable graph point nearest the target, then
        straight to it (the graph of a partly merged map may not connect every skeleton)."""
        t = np.asarray(target, float)[:2]
        mid = self.pose[:2]
        if not self.dist:
            pts = np.array([mid, t])
            return Route(pts, float(np.hypot(*(t - mid))))
        reach = np.fromiter(self.dist.keys(), int)
        gap = np.hypot(*(self.P[reach] - t).T)
        j = int(reach[int(np.argmin(gap))])
        pts = np.vstack([mid, self.P[self.paths[j]], t])
        length = float(np.hypot(*(self.P[self.src] - mid)) + self.dist[j] + np.min(gap))
        return Route(pts, length, tuple(self.paths[j]))

    # ------------------------------------------------------------------ body geometry
    def _project(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance of each point to the body polyline and its arc position along the body."""
        a, b = self.body[:-1], self.body[1:]
        ab = b - a
        L2 = np.maximum(np.sum(ab * ab, axis=1), 1e-12)
        t = np.clip(np.einsum("pij,ij->pi", pts[:, None, :] - a[None], ab) / L2, 0.0, 1.0)
        foot = a[None] + t[..., None] * ab[None]
        d = np.linalg.norm(pts[:, None, :] - foot, axis=2)
        i = np.argmin(d, axis=1)
        r = np.arange(len(pts))
        return d[r, i], self.body_arc[i] + t[r, i] * np.sqrt(L2[i])

    def plan(self, target, clearance: float | None = None) -> Plan:
        """The next move towards ``target`` (see the module docstring); ``clearance`` in place
        of ``turn_clearance`` (a probe's, ``probe_clearance``)."""
        cfg = self.cfg
        clear = cfg.turn_clearance if clearance is None else clearance
        rt = self.route(target)
        q = _resample(rt.points, 0.05)
        d, b = self._project(q)
        L = self.body_arc[-1]
        off = np.nonzero(d > cfg.follow_tol)[0]
        i_exit = (int(off[0]) - 1) if len(off) else len(q) - 1
        b_exit = b[max(i_exit, 0)]
        if i_exit == len(q) - 1:
            # the target lies on the body: at a tip it is that tip's frontier (push on), else
            # it is passed (under the body)
            if b_exit >= L - cfg.tip_zone:
                b_exit = L
            elif b_exit <= cfg.tip_zone:
                b_exit = 0.0
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
        # each route node's arc on q, read once for the mouth and the room tests
        node_s = s[cKDTree(q).query(self.P[list(rt.nodes)])[1]] if rt.nodes else np.zeros(0)
        for end, kind, direction in (("head", "ahead", "f"), ("tail", "behind", "b")):
            at_end = b_exit >= L - cfg.tip_exit if end == "head" else b_exit <= cfg.tip_exit
            if not at_end:
                continue
            tip = self.body[-1] if end == "head" else self.body[0]
            chord = tip - (self.body[-1 - cfg.tip_chord] if end == "head" else self.body[cfg.tip_chord])
            k = int(np.argmin(np.hypot(*(q[: i_exit + 1] - tip).T)))
            if np.hypot(*(q[k] - tip)) > cfg.follow_tol:
                # the tip overshot the route: it turned off before reaching the tip (a branch
                # the tip has already passed), so that end must clear it first
                b_exit = L - cfg.tip_exit - 1e-3 if end == "head" else cfg.tip_exit + 1e-3
                break
            turn, turn_at, inc, out = _turn(q, s, s[k], cfg)
            rem = float(s[-1] - s[k])
            mouth = self._mouth_turn(rt, node_s, q, s, s[k])
            if mouth is not None and abs(mouth) > cfg.steer_angle:
                # the tip stands in the mouth of the arm the route turns into: a straight move
                # would let it slip back into the straightest arm, so it is steered on
                steer = "left" if mouth > 0 else "right"
                return self._with_room(Plan(Move(direction, steer), kind, rt, rem, rem), node_s, s[k], L)
            if np.hypot(*out) > 1e-6 and abs(_angle(chord, out)) <= cfg.steer_angle:
                # the tip already points where the route goes (in the arm, or round the corner)
                return self._with_room(Plan(Move(direction, "straight"), kind, rt, rem, rem), node_s, s[k], L)
            steer = "left" if turn > cfg.steer_angle else "right" if turn < -cfg.steer_angle else "straight"
            # the tip must point along the route (a head that backed down a side arm to the
            # junction points up that arm, not along the pipe the route follows)
            aligned = np.hypot(*inc) < 1e-6 or abs(_angle(chord, inc)) <= cfg.align_tol
            if aligned and (steer == "straight" or turn_at - s[k] >= clear):
                return self._with_room(Plan(Move(direction, steer), kind, rt, rem, rem), node_s, s[k], L)
            b_exit = L - clear if end == "head" else clear
        # clearing: the tip nearer the branch backs over it, then leads from there; the route
        # from the midpoint already runs (b_exit − L/2) along the body to the branch
        steers = (self._clearing_steer("f", b_exit), self._clearing_steer("b", L - b_exit))
        if b_exit >= 0.5 * L:
            travel = (L - b_exit) + rt.length - (b_exit - 0.5 * L)
            return Plan(Move("b", steers[1]), "clear-head", rt, float("nan"), travel=float(travel), clear_steers=steers)
        travel = b_exit + rt.length - (0.5 * L - b_exit)
        return Plan(Move("f", steers[0]), "clear-tail", rt, float("nan"), travel=float(travel), clear_steers=steers)

    def _clearing_steer(self, direction: str, need: float) -> str:
        """The steer of a clearing move whose leading tip stands at a junction (a graph node of
        three arms or more within ``junction_clear`` of it). ``straight`` lets the tip take the
        straightest arm ahead; it is kept when that arm is *mapped* at least ``need`` metres
        long (the clearing move's travel). Otherwise the tip is steered into the straightest arm
        mapped that long, or, when there is none, the roomiest (an unexplored arm counts as
        endless for routing, but it may end short). Generated junction2 2049, session 35: with
        the head at the dead end of a 4.5 m arm, the tail backed straight into the unexplored
        arm, 4.3 m long, instead of the long one the body had come down, and the body lay in two
        arms shorter than itself for the last 120 moves."""
        if not len(self.P):
            return "straight"
        cfg = self.cfg
        head = direction == "f"
        tip = self.body[-1] if head else self.body[0]
        chord = tip - (self.body[-1 - cfg.tip_chord] if head else self.body[cfg.tip_chord])
        near = sorted((int(n) for n in self.tree.query_ball_point(tip, cfg.junction_clear)
                       if int(n) in self.graph and self.graph.degree(int(n)) >= 3),
                      key=lambda n: np.hypot(*(self.P[n] - tip)))
        hub = next((n for n in near if len(self._arms(n)) >= 3), None)
        if hub is None or np.hypot(*chord) < 1e-9:
            return "straight"
        cos = lambda a: float(np.dot(chord, a[2]) / (np.hypot(*chord) * np.hypot(*a[2]) + 1e-12))
        ahead = sorted(self._arms(hub), key=cos)[1:]   # straightest last; the most backward holds the body
        straight_on = ahead[-1]
        if self._mapped_length(hub, straight_on) >= need:
            return "straight"
        # an arm mapped long enough is sure room; an unexplored one (a frontier) may end short
        safe = [a for a in ahead[:-1] if self._mapped_length(hub, a) >= need]
        pick = safe[-1] if safe else max(reversed(ahead), key=lambda a: a[1])   # the straighter of equals
        if pick is straight_on:
            return "straight"
        turn = _angle(chord, pick[2])
        return "left" if turn > 0 else "right"


    def _mouth_turn(self, rt: Route, node_s: np.ndarray, q: np.ndarray, s: np.ndarray, s_tip: float) -> float | None:
        """The route's turn [rad] at a junction (a graph node with ≥ 3 arms, :meth:`_arms`) that
        the leading tip has passed by at most ``junction_near``: from the route's direction over
        ``look_back`` before the junction to its direction from ``look_from`` to ``look_to``
        beyond it: :func:`_turn` read at the junction instead of the tip. ``node_s``: each route
        node's arc on ``q``. None when the tip is at no such junction."""
        cfg = self.cfg
        reach = cfg.junction_near + 2 * cfg.junction_clear
        hubs = [float(sn) for n, sn in zip(rt.nodes, node_s)
                if s_tip - reach <= sn <= s_tip and self.graph.degree(n) >= 3 and len(self._arms(n)) >= 3]
        passed = [sn for sn in hubs if sn >= s_tip - cfg.junction_near]
        if not passed:
            return None
        # the tangle of junction nodes overlapping skeletons make at one junction: the route's
        # hop between two of them is no direction of the pipe, so the incoming direction is read
        # before the first of them (generated junction2 2049, session 35: a hop of 0.25 m across
        # the tangle read an arm straight on as a 31° left turn, and the head was steered into
        # the arm on the left, again and again until the straight one was given up)
        first = min(sn for sn in hubs if sn >= max(passed) - 2 * cfg.junction_clear)
        return _turn(q, s, max(passed), cfg, s_in=first)[0]

    # ------------------------------------------------------------------ room behind a junction
    def _with_room(self, plan: Plan, node_s: np.ndarray, s_tip: float, L: float) -> Plan:
        """``plan``, or a straight clearing move the same way when its leading tip would turn at a
        junction whose trailing side has less than a body length ``L`` of room while another of
        its arms has it (see the module docstring). ``node_s``: each route node's arc on the
        resampled route."""
        nodes = plan.route.nodes
        if len(nodes) < 3:
            return plan
        tgt = nodes[-1]
        for k in range(len(nodes) - 2, 0, -1):                  # the last junction before the target
            n = nodes[k]
            if node_s[k] < s_tip - self.cfg.junction_near:
                return plan                                     # behind the leading tip: no turn ahead
            sides = self._sides(nodes, k)
            if sides is None:
                continue
            arms, back, trailing = sides
            if trailing is None:
                return plan
            trailing = min(trailing, self._cluster_room(nodes, node_s, k, s_tip))
            if trailing >= L:
                return plan
            # the arm a straight clearing move goes into: the one straight on from the trailing arm
            come = self.P[n] - self.P[back[-1]]
            ahead = [(float(np.dot(come, d) / (np.hypot(*come) * np.hypot(*d) + 1e-12)), r)
                     for comp, r, d, _ in arms if back[-1] not in comp and tgt not in comp]
            if not ahead or max(ahead)[1] < L:
                return plan                                     # the straight arm has no room either: go anyway
            kind = "clear-head" if plan.move.direction == "b" else "clear-tail"
            return Plan(Move(plan.move.direction, "straight"), kind, plan.route, float("nan"), travel=plan.travel + L)
        return plan

    def _cluster_room(self, nodes, node_s: np.ndarray, k: int, s_tip: float) -> float:
        """The least trailing room of the route's other junction nodes ahead of the leading tip
        within ``2 junction_clear`` along the route before node ``k``: overlapping skeletons make
        a tangle of graph junctions at one junction of the pipe, and the room read from the one
        nearest the target counts the tangle's length into the trailing arm (built-in X s0,
        session 34: the east arm's room read 6.0 m from a junction node 0.5 m up the north
        arm, 5.4 m from the hub; the tail went up the north arm and the body was caught)."""
        room = float("inf")
        for j in range(k - 1, 0, -1):
            if node_s[j] < s_tip - self.cfg.junction_near or node_s[k] - node_s[j] > 2 * self.cfg.junction_clear:
                break
            sides = self._sides(nodes, j)
            if sides is not None and sides[2] is not None:
                room = min(room, sides[2])
        return room

    def _sides(self, nodes, j: int):
        """Route node ``j`` read as a junction: (its arms (:meth:`_arms`), the route nodes before
        it farther than ``junction_clear``, the room of the arm the route comes from — None when
        no route node lies that far back or none of them is in an arm); None when it is no
        junction of three arms."""
        n = nodes[j]
        if self.graph.degree(n) < 3:
            return None
        arms = self._arms(n)
        if len(arms) < 3:
            return None
        back = [m for m in nodes[:j] if np.hypot(*(self.P[m] - self.P[n])) > self.cfg.junction_clear]
        trailing = next((r for comp, r, *_ in arms if back[-1] in comp), None) if back else None
        return arms, back, trailing

    def _arms(self, hub_node: int) -> list[tuple[set, float, np.ndarray, int]]:
        """The arms of a junction at graph node ``hub_node``: the graph with the nodes within
        ``junction_clear`` of it removed, per component attached to that hub its nodes, its
        room — the farthest graph distance from the hub into it, endless (inf) when it holds an
        open frontier (:meth:`_mapped_length` reads how far it is mapped) — its direction from the
        hub and its node nearest the hub. A node of the merged graph where overlapping skeletons
        join has only two arms (the pipe before and after it)."""
        if hub_node in self._arm_cache:
            return self._arm_cache[hub_node]
        dJ = np.hypot(*(self.P - self.P[hub_node]).T)
        hub = set(np.nonzero(dJ <= self.cfg.junction_clear)[0].tolist())
        rest = self.graph.subgraph([n for n in self.graph if n not in hub])
        out = []
        for comp in nx.connected_components(rest):
            entry = [n for n in comp if any(m in hub for m in self.graph[n])]
            if not entry:
                continue
            pts = self.P[list(comp)]
            e = min(entry, key=lambda n: dJ[n])
            direction = self.P[e] - self.P[hub_node]
            if len(self.opens) and np.min(np.hypot(*(pts[:, None, :] - self.opens[None]).transpose(2, 0, 1))) \
                    <= self.cfg.same:
                out.append((set(comp), float("inf"), direction, e))
                continue
            far = nx.single_source_dijkstra_path_length(rest, e, weight="weight")
            out.append((set(comp), float(dJ[e] + max(far.values())), direction, e))
        self._arm_cache[hub_node] = out
        return out

    def _mapped_length(self, hub_node: int, arm) -> float:
        """How far arm ``arm`` (of :meth:`_arms`) of the junction at ``hub_node`` is mapped: its
        room, or, for an arm holding a frontier (endless room), the farthest graph distance from
        the hub into it, computed only when asked for."""
        comp, room, _, e = arm
        if np.isfinite(room):
            return room
        far = nx.single_source_dijkstra_path_length(self.graph.subgraph(comp), e, weight="weight")
        return float(np.hypot(*(self.P[e] - self.P[hub_node])) + max(far.values()))


def _resample(p: np.ndarray, ds: float) -> np.ndarray:
    """The polyline resampled uniformly in arc length at about ``ds`` spacing."""
    length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    if length <= 1e-9:
        return p[:1]
    return resample_polyline(p, max(int(np.ceil(length / ds)) + 1, 2))


def _at(q, s, x):
    x = min(max(x, 0.0), s[-1])
    return np.array([np.interp(x, s, q[:, 0]), np.interp(x, s, q[:, 1])])


def _angle(u, v) -> float:
    return float(np.arctan2(u[0] * v[1] - u[1] * v[0], u[0] * v[0] + u[1] * v[1]))


def _turn(q, s, s_tip: float, cfg, s_in: float | None = None) -> tuple[float, float, np.ndarray, np.ndarray]:
    """The route's turn at the leading tip: the signed angle from its direction over the
    ``look_back`` metres before the tip to its direction between ``look_from`` and ``look_to``
    beyond it (positive = left); and the arc at which the route first leaves the incoming
    direction by more than half ``steer_angle``. A route that ends less than ``look_to`` beyond
    the tip (a fresh arm whose skeleton reaches just past the head) gives its outgoing direction
    from ``min(look_from, half the rest)`` to its end: taken over the fixed window, both ends
    clamp to the target and the turn read as straight, so the head went on past the mouth
    (generated junction1 2006: head and route flipping for 15 moves until the arm was given up).
    ``s_in``: where the incoming direction ends, if not at ``s_tip``."""
    s_in = s_tip if s_in is None else s_in
    inc = _at(q, s, s_in) - _at(q, s, s_in - cfg.look_back)
    rem = s[-1] - s_tip
    start = cfg.look_from if rem >= cfg.look_to else min(cfg.look_from, 0.5 * rem)
    out = _at(q, s, s_tip + cfg.look_to) - _at(q, s, s_tip + start)     # _at clamps to the route's end
    if np.hypot(*inc) < 1e-6 or np.hypot(*out) < 1e-6:
        return 0.0, float("inf"), inc, out
    turn = _angle(inc, out)
    turn_at = float("inf")
    for x in np.arange(s_tip - cfg.look_back, min(s_tip + cfg.look_to, s[-1]), 0.05):
        v = _at(q, s, x + 0.2) - _at(q, s, x)
        if np.hypot(*v) > 1e-6 and abs(_angle(inc, v)) > 0.5 * cfg.steer_angle:
            turn_at = float(x)
            break
    return turn, turn_at, inc, out

"""Seeded generator of pipe networks for benchmarks beyond the built-in worlds (issue 15).

A generated world is a tree of *arms* (pipe centrelines between network nodes: dead ends,
junctions, bends), each a straight line, a constant-curvature arc or, in the ``curved`` class,
a smooth random curve. Classes:

* ``curved`` — one smooth curved pipe of 13–25 m (curvature a seeded sum of sinusoids,
  radius of curvature ≥ 1.1 m; the dissertation's "easy" single-path case, section 9.2);
* ``bend`` — one path with 1–2 sharp bends of 30–120°;
* ``junction1`` / ``junction2`` / ``junction3`` — 1, 2, 3 junctions (T, Y or X, branch angles
  30–150°, at least 30° between any two pipes meeting at a junction);
* ``widths`` — a bend or one junction whose arms each have their own width (the pipe width
  varies within [W_min, W_max], chapter 1's definition around Figure 1.2).

Arms are 2–8 m, widths 0.3–0.6 m (one per world except ``widths``), at most 40 m of pipe, no
loops. The robot starts like in the built-in worlds (the study's environments, section 9.2): its
straight body lies in the first arm, tail 0.2 m from the dead end at (-5, 0), head towards +x,
with at least 1 m of straight pipe ahead of the head. A draw whose arms come closer than
0.2 m wall to wall away from the node they share, whose pipe exceeds the length budget, or whose
ground truth (``sim.truth``) does not show the drawn junctions and dead ends is rejected and
redrawn from the same generator, so a seed always gives the same world.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry import LineString, Point
from shapely.ops import unary_union

from mhmap.config import RobotConfig
from .truth import truth_of
from .worlds import World, WorldError, world_from_dict

CLASSES = ("curved", "bend", "junction1", "junction2", "junction3", "widths")
ARM = (2.0, 8.0)                 # arm length range [m]
WIDTH = (0.3, 0.6)               # pipe width range [m]
MAX_PIPE = 40.0                  # total centreline length budget [m]
MIN_SEP = math.radians(30.0)     # least angle between two pipes meeting at a node
GAP = 0.2                        # least wall-to-wall clearance between arms that do not meet [m]
TAIL_GAP = 0.2                   # the built-in worlds: tail 0.2 m from the end wall
HEAD_ROOM = 1.0                  # straight pipe ahead of the head before the first node [m]
START_END = (-5.0, 0.0)          # the start arm's dead end, as in the built-in worlds
MAX_TRIES = 200


@dataclass
class _Net:
    """The drawn network: node positions and kinds, arms as (points, width, node a, node b)."""
    nodes: list = field(default_factory=list)      # [(xy, kind)]
    arms: list = field(default_factory=list)       # [(points (n,2), width, a, b)]
    junction_kinds: list = field(default_factory=list)

    def node(self, xy, kind: str) -> int:
        self.nodes.append((np.asarray(xy, float), kind))
        return len(self.nodes) - 1

    def arm(self, pts, width: float, a: int, b: int) -> None:
        self.arms.append((np.asarray(pts, float), float(width), a, b))

    @property
    def length(self) -> float:
        return float(sum(_polylen(p) for p, *_ in self.arms))

    def count(self, kind: str) -> int:
        return sum(k == kind for _, k in self.nodes)


def _polylen(p) -> float:
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _trace(p0, heading: float, length: float, curvature=None, ds: float = 0.05, every: int = 2):
    """Centreline from ``p0`` along ``heading`` for ``length`` m with curvature ``curvature(s)``
    [1/m] (None: straight); returns (points, end heading)."""
    if curvature is None:
        p1 = np.asarray(p0) + length * np.array([math.cos(heading), math.sin(heading)])
        return np.array([p0, p1], float), heading
    n = max(int(math.ceil(length / ds)), 2)
    s = np.linspace(0.0, length, n + 1)
    h = heading + np.concatenate([[0.0], np.cumsum(curvature(s[:-1]) * np.diff(s))])
    steps = np.column_stack([np.cos(h[:-1]), np.sin(h[:-1])]) * np.diff(s)[:, None]
    pts = np.vstack([p0, np.asarray(p0) + np.cumsum(steps, axis=0)])
    keep = np.r_[np.arange(0, len(pts) - 1, every), len(pts) - 1]
    return pts[keep], float(h[-1])


def _wave_curvature(rng, length: float, kmax: float, ramp: float = 1.0):
    """A smooth random curvature profile on [0, length]: three low-frequency sinusoids scaled
    to peak ``kmax``, ramped in from zero over the first ``ramp`` m."""
    parts = [(rng.uniform(-1, 1), rng.uniform(3.0, 8.0), rng.uniform(0, 2 * math.pi)) for _ in range(3)]
    grid = np.linspace(0.0, length, 400)
    raw = lambda s: sum(a * np.sin(2 * math.pi * s / per + ph) for a, per, ph in parts)
    scale = kmax / max(float(np.abs(raw(grid)).max()), 1e-9)
    return lambda s: raw(s) * scale * np.clip(s / ramp, 0.0, 1.0)


def _arm_shape(rng):
    """Curvature of a junction-world arm: straight (60 %) or a gentle arc of radius 2.9–10 m."""
    if rng.uniform() < 0.6:
        return None
    k = rng.uniform(0.1, 0.35) * rng.choice([-1.0, 1.0])
    return lambda s: np.full_like(s, k)


def _start_arm(net: _Net, rng):
    """The straight first arm that holds the robot; returns (its far node, heading 0)."""
    body = RobotConfig().n_segments * RobotConfig().seg_length
    length = rng.uniform(TAIL_GAP + body + HEAD_ROOM, ARM[1])
    a = net.node(START_END, "dead_end")
    pts, h = _trace(START_END, 0.0, length)
    return a, pts, h


def _curved(rng, width: float) -> _Net:
    net = _Net()
    a, lead, h = _start_arm(net, rng)
    total = rng.uniform(13.0, 25.0)
    rest = total - _polylen(lead)
    curve, _ = _trace(lead[-1], h, rest, _wave_curvature(rng, rest, rng.uniform(0.3, 0.9)))
    b = net.node(curve[-1], "dead_end")
    net.arm(np.vstack([lead, curve[1:]]), width, a, b)
    return net


def _bend(rng, widths) -> _Net:
    net = _Net()
    a, pts, h = _start_arm(net, rng)
    nb = int(rng.integers(1, 3))
    for i in range(nb + 1):
        if i:
            h += math.radians(rng.uniform(30.0, 120.0)) * rng.choice([-1.0, 1.0])
            pts, h = _trace(net.nodes[a][0], h, rng.uniform(*ARM), _arm_shape(rng))
        b = net.node(pts[-1], "bend" if i < nb else "dead_end")
        net.arm(pts, widths[min(i, len(widths) - 1)], a, b)
        a = b
    return net


def _junction_turns(rng) -> tuple[str, list]:
    """Turning angles of the arms leaving a junction, relative to the incoming heading."""
    kind = str(rng.choice(["T", "Y", "X"]))
    d = lambda: math.radians(rng.uniform(-10.0, 10.0))
    side = lambda: math.radians(rng.uniform(30.0, 150.0))
    if kind == "T":
        return kind, [d(), side() * rng.choice([-1.0, 1.0])]
    if kind == "Y":
        return kind, [math.radians(rng.uniform(15.0, 90.0)), -math.radians(rng.uniform(15.0, 90.0))]
    return kind, [d(), side(), -side()]


def _separated(turns: list) -> bool:
    dirs = [math.pi] + list(turns)
    for i in range(len(dirs)):
        for j in range(i + 1, len(dirs)):
            diff = abs(math.atan2(math.sin(dirs[i] - dirs[j]), math.cos(dirs[i] - dirs[j])))
            if diff < MIN_SEP:
                return False
    return True


def _junctions(rng, n: int, width_of) -> _Net:
    """A tree with ``n`` junctions: the first at the end of the start arm, each further one at
    the end of a random dead-end arm drawn so far; ``width_of(i)`` is the width of arm i."""
    net = _Net()
    a, pts, h = _start_arm(net, rng)
    open_ends = []                                   # [(points, heading, node a)] arms not yet closed
    pending = (pts, h, a)
    for j in range(n):
        pts, h, a = pending
        jn = net.node(pts[-1], "junction")
        net.arm(pts, width_of(len(net.arms)), a, jn)
        while True:
            kind, turns = _junction_turns(rng)
            if _separated(turns):
                break
        net.junction_kinds.append(kind)
        for t in turns:
            p, hh = _trace(pts[-1], h + t, rng.uniform(*ARM), _arm_shape(rng))
            open_ends.append((p, hh, jn))
        if j < n - 1:
            pending = open_ends.pop(int(rng.integers(len(open_ends))))
    for p, hh, a in open_ends:
        b = net.node(p[-1], "dead_end")
        net.arm(p, width_of(len(net.arms)), a, b)
    return net


def _draw(cls: str, rng) -> _Net:
    if cls == "widths":
        ws = rng.uniform(*WIDTH, size=8).round(3)
        net = _bend(rng, list(ws)) if rng.uniform() < 0.5 else _junctions(rng, 1, lambda i: ws[i])
        return net
    w = round(float(rng.uniform(*WIDTH)), 3)
    if cls == "curved":
        return _curved(rng, w)
    if cls == "bend":
        return _bend(rng, [w])
    n = {"junction1": 1, "junction2": 2, "junction3": 3}[cls]
    return _junctions(rng, n, lambda i: w)


def _overlap(net: _Net) -> str | None:
    """Why two arms come too close (None if they do not): any two centreline samples nearer than
    their half-widths + GAP must be near one another along the network too — within the ratio a
    MIN_SEP junction allows — else the pipes touch away from a shared node (or a curve folds)."""
    g = nx.Graph()
    for i, (p, w, a, b) in enumerate(net.arms):
        g.add_edge(a, b, weight=_polylen(p))
    dist = dict(nx.all_pairs_dijkstra_path_length(g))
    samples, owner, arc, wid = [], [], [], []
    for i, (p, w, a, b) in enumerate(net.arms):
        L = _polylen(p)
        s = np.linspace(0.0, L, max(int(L / 0.1), 1) + 1)
        d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        samples.append(np.column_stack([np.interp(s, d, p[:, 0]), np.interp(s, d, p[:, 1])]))
        owner += [i] * len(s)
        arc += list(s)
        wid += [w] * len(s)
    xy = np.vstack(samples)
    ratio = 1.0 / math.sin(MIN_SEP / 2) * 1.02
    for u, v in cKDTree(xy).query_pairs(WIDTH[1] + GAP):
        e = float(np.linalg.norm(xy[u] - xy[v]))
        if e >= (wid[u] + wid[v]) / 2 + GAP:
            continue
        (pu, _, au, bu), (pv, _, av, bv) = net.arms[owner[u]], net.arms[owner[v]]
        if owner[u] == owner[v]:
            geo = abs(arc[u] - arc[v])
        else:
            lu, lv = _polylen(pu), _polylen(pv)
            geo = min(du + dist[x][y] + dv for x, du in ((au, arc[u]), (bu, lu - arc[u]))
                      for y, dv in ((av, arc[v]), (bv, lv - arc[v])))
        if geo > ratio * e + 0.15:
            return f"arms {owner[u]} and {owner[v]} come within {e:.2f} m near ({xy[u][0]:.2f}, {xy[u][1]:.2f})"
    return None


def _region(net: _Net):
    """Free space: the arms buffered with flat ends, and a disc at every junction and bend
    (as wide as the widest arm there) so that joins are round, not notched."""
    parts = [LineString(p).buffer(w / 2.0, cap_style="flat", join_style="round", quad_segs=6)
             for p, w, *_ in net.arms]
    for k, (xy, kind) in enumerate(net.nodes):
        if kind != "dead_end":
            w = max(aw for _, aw, a, b in net.arms if k in (a, b))
            parts.append(Point(xy).buffer(w / 2.0, quad_segs=12))
    return unary_union(parts).simplify(0.002)


def generate_world(seed: int, cls: str | None = None) -> World:
    """The generated world of ``seed`` (class ``cls``, or ``CLASSES[seed % 6]``), named
    ``gen_<class>_<seed>``, with extra keys ``class``, ``seed``, ``junctions``, ``dead_ends``,
    ``pipe_length`` and ``junction_kinds``. Deterministic: the same seed gives the same JSON."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise WorldError(f"generate_world: seed must be a non-negative integer, got {seed!r}")
    cls = CLASSES[int(seed) % len(CLASSES)] if cls is None else cls
    if cls not in CLASSES:
        raise WorldError(f"generate_world: unknown class {cls!r}; classes: {', '.join(CLASSES)}")
    rng = np.random.default_rng([int(seed), CLASSES.index(cls)])
    name = f"gen_{cls}_{seed}"
    why = []
    for _ in range(MAX_TRIES):
        net = _draw(cls, rng)
        if net.length > MAX_PIPE:
            why.append(f"{net.length:.1f} m of pipe > {MAX_PIPE:g}")
            continue
        bad = _overlap(net)
        if bad:
            why.append(bad)
            continue
        region = _region(net)
        if region.geom_type != "Polygon" or len(region.interiors):
            why.append("pipes form a loop or do not connect")
            continue
        widths = sorted({w for _, w, *_ in net.arms})
        if cls == "widths" and widths[-1] - widths[0] < 0.1:
            why.append(f"widths {widths} differ by less than 0.1 m")
            continue
        walls = [np.asarray(region.exterior.coords)[:-1].round(6).tolist()]
        body = RobotConfig().n_segments * RobotConfig().seg_length
        d = {"name": name, "pipe_width": max(widths),
             "start": {"x": round(START_END[0] + TAIL_GAP + body / 2, 6), "y": START_END[1], "theta": 0.0},
             "walls": walls, "generator": "generate_world", "class": cls, "seed": int(seed),
             "junctions": net.count("junction"), "dead_ends": net.count("dead_end"),
             "junction_kinds": net.junction_kinds, "widths": widths,
             "pipe_length": round(net.length, 3)}
        world = world_from_dict(d, src=f"generator:{name}")
        tr = truth_of(world)
        if tr.n_junctions != d["junctions"] or len(tr.dead_ends) != d["dead_ends"]:
            why.append(f"truth shows {tr.n_junctions} junctions, {len(tr.dead_ends)} dead ends "
                       f"(drawn {d['junctions']}, {d['dead_ends']})")
            continue
        return world
    raise WorldError(f"generate_world({seed}, {cls!r}): no valid draw in {MAX_TRIES} tries; last: {why[-1]}")


def generated_worlds(n: int, seed0: int = 1000, cls: str | None = None) -> list:
    """``n`` generated worlds of seeds ``seed0 … seed0+n-1`` (the classes cycle with the seed
    unless ``cls`` fixes one)."""
    if n < 0:
        raise WorldError(f"generated_worlds: n must be non-negative, got {n}")
    return [generate_world(seed0 + i, cls) for i in range(n)]

"""The body's track through a pipe network and route plans for the synthetic source.

The body lies along a *track*: a simple path of the ground-truth centreline graph
(``sim.truth``) from a node behind the tail to a node ahead of the head, as a dense polyline
(arc length ``s`` from the track's tail end). The body midpoint sits at arc length ``m``.
Moving forward extends the track at the head end (a *chooser* picks the branch at a junction)
and backward at the tail end; after every move the track is trimmed to the first graph node
beyond each tip, so that a later move can choose a different branch.

Route plans (``explore``): greedy — go to the nearest unvisited dead end, with the head if it
lies ahead of the head, with the tail if behind the tail; if it lies off a junction under the
body, first back the leading tip out past that junction (so that the next leg can turn into
it). ``forward``: plain forward travel, straightest branch at every junction, until blocked.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import networkx as nx
import numpy as np


def _oriented(graph, a, b) -> np.ndarray:
    p = np.asarray(graph.edges[a, b]["points"], float)
    da = np.linalg.norm(p[0] - graph.nodes[a]["xy"])
    db = np.linalg.norm(p[-1] - graph.nodes[a]["xy"])
    return p if da <= db else p[::-1]


def _resample(p: np.ndarray, ds: float) -> np.ndarray:
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-12])
    p = p[keep]
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    if d[-1] <= 0:
        return p[:1]
    t = np.linspace(0.0, d[-1], max(int(math.ceil(d[-1] / ds)) + 1, 2))
    return np.column_stack([np.interp(t, d, p[:, 0]), np.interp(t, d, p[:, 1])])


class Track:
    """A simple path of graph nodes with its dense polyline (spacing ``ds``)."""

    def __init__(self, graph: nx.Graph, nodes: list, ds: float = 0.01):
        if len(nodes) < 2:
            raise ValueError("a track needs at least two graph nodes")
        self.graph, self.ds = graph, ds
        self.nodes = list(nodes)
        self._rebuild()

    def _rebuild(self):
        parts = [_oriented(self.graph, a, b) for a, b in zip(self.nodes[:-1], self.nodes[1:])]
        pts = [_resample(p, self.ds) for p in parts]
        self.node_arc = [0.0]
        for p in pts:
            self.node_arc.append(self.node_arc[-1] + float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()))
        poly = np.vstack([pts[0]] + [p[1:] for p in pts[1:]])
        self.points = poly
        self.arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    def point(self, s) -> np.ndarray:
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        return np.stack([np.interp(s, self.arc, self.points[:, 0]), np.interp(s, self.arc, self.points[:, 1])], axis=-1)

    def tangent(self, s: float, h: float = 0.2) -> np.ndarray:
        d = self.point(min(s + h, self.length)) - self.point(max(s - h, 0.0))
        return d / max(np.linalg.norm(d), 1e-12)

    def project(self, xy) -> float:
        i = int(np.argmin(np.sum((self.points - np.asarray(xy)[:2]) ** 2, axis=1)))
        return float(self.arc[i])

    def extend_head(self, nxt):
        self.nodes.append(nxt)
        self._rebuild()

    def extend_tail(self, nxt) -> float:
        """Prepend a node; returns the arc-length shift of every existing point."""
        old = self.length
        self.nodes.insert(0, nxt)
        self._rebuild()
        return self.length - old

    def trim(self, lo: float, hi: float) -> float:
        """Drop nodes beyond the first node at or past each of [lo, hi]; returns the arc shift."""
        i1 = next((i for i, a in enumerate(self.node_arc) if a >= hi - 1e-9), len(self.nodes) - 1)
        i0 = next((i for i in range(len(self.node_arc) - 1, -1, -1) if self.node_arc[i] <= lo + 1e-9), 0)
        i1 = max(i1, i0 + 1)
        shift = self.node_arc[i0]
        if i0 == 0 and i1 == len(self.nodes) - 1:
            return 0.0
        self.nodes = self.nodes[i0:i1 + 1]
        self._rebuild()
        return -shift

    def candidates(self, end: str) -> list:
        """Graph neighbours the track could be extended with at its ``end`` ('head' | 'tail')."""
        node = self.nodes[-1] if end == "head" else self.nodes[0]
        on = set(self.nodes)
        return [n for n in self.graph.neighbors(node) if n not in on]

    def region(self, end: str) -> set:
        """Graph nodes reachable beyond the track's ``end`` node without crossing the track."""
        node = self.nodes[-1] if end == "head" else self.nodes[0]
        g = self.graph.copy()
        g.remove_nodes_from([n for n in self.nodes if n != node])
        return nx.node_connected_component(g, node)


def start_track(graph: nx.Graph, xy, theta: float, ds: float = 0.01) -> tuple[Track, float]:
    """The one-edge track under the start pose, oriented tail → head along ``theta``; and the
    arc length of the start point on it."""
    best = None
    for a, b in graph.edges:
        p = _oriented(graph, a, b)
        d = np.min(np.linalg.norm(p - np.asarray(xy)[:2], axis=1))
        if best is None or d < best[0]:
            best = (d, a, b)
    _, a, b = best
    tr = Track(graph, [a, b], ds)
    s = tr.project(xy)
    if np.dot(tr.tangent(s), [math.cos(theta), math.sin(theta)]) < 0:
        tr = Track(graph, [b, a], ds)
        s = tr.project(xy)
    return tr, s


def _edge_dir(graph, node, nb, reach: float = 0.6) -> np.ndarray:
    p = _oriented(graph, node, nb)
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    q = p[int(np.searchsorted(d, min(reach, d[-1])))] if len(p) > 1 else p[0]
    v = q - p[0]
    return v / max(np.linalg.norm(v), 1e-12)


def straightest(track: Track, end: str, cands: list):
    """Chooser: the branch closest in direction to the track's end tangent."""
    node = track.nodes[-1] if end == "head" else track.nodes[0]
    t = track.tangent(track.length if end == "head" else 0.0) * (1 if end == "head" else -1)
    return max(cands, key=lambda n: float(np.dot(_edge_dir(track.graph, node, n), t)))


def most_room(track: Track, end: str, cands: list):
    """Chooser: the branch with the longest path beyond it (room to back into)."""
    node = track.nodes[-1] if end == "head" else track.nodes[0]
    g = track.graph.copy()
    g.remove_nodes_from(track.nodes)
    wl = {e: float(np.linalg.norm(np.diff(np.asarray(track.graph.edges[e]["points"]), axis=0), axis=1).sum())
          for e in track.graph.edges}

    def room(nb):
        if nb not in g:
            return 0.0
        sub = g.subgraph(nx.node_connected_component(g, nb))
        far = nx.single_source_dijkstra_path_length(sub, nb, weight=lambda u, v, d: wl.get((u, v), wl.get((v, u), 0.0)))
        return wl.get((node, nb), wl.get((nb, node), 0.0)) + max(far.values())
    return max(cands, key=room)


def toward(path: list, fallback=straightest):
    """Chooser that follows ``path`` (graph nodes) and falls back to ``fallback`` elsewhere."""
    nxt = {a: b for a, b in zip(path[:-1], path[1:])}

    def choose(track: Track, end: str, cands: list):
        node = track.nodes[-1] if end == "head" else track.nodes[0]
        if node in nxt and nxt[node] in cands:
            return nxt[node]
        return fallback(track, end, cands)
    return choose


@dataclass
class Leg:
    """Move in ``direction`` ('f' | 'b') until ``goal`` holds or the body is blocked."""
    direction: str
    chooser: object
    goal: object            # callable(state) -> bool
    label: str = ""

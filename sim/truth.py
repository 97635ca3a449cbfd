"""Ground truth of a world, for evaluation only (never seen by the brain).

The centreline is the medial axis of the free-space polygon: the region is rasterized at
``res`` (OpenCV), thinned (scikit-image ``skeletonize``), turned into a pixel graph (networkx),
reduced to a graph of junctions, dead ends and polyline edges, and spurs shorter than the pipe
width that end in a leaf (corner artefacts) are pruned. Junctions are the graph nodes of degree
≥ 3 (clustered within one pipe width); dead ends the nodes of degree 1.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import networkx as nx
import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry import Polygon
from skimage.morphology import skeletonize

from sim.worlds import World, load_world


@dataclass
class Truth:
    world_name: str
    free_space: Polygon
    graph: nx.Graph                 # nodes: int ids with 'xy' and 'kind' ('junction' | 'dead_end' | 'bend'); edges: 'points' (n,2)
    junctions: np.ndarray           # (k, 2)
    dead_ends: np.ndarray           # (m, 2)
    centreline: list                # list of (n, 2) polylines (graph edges)

    @property
    def n_junctions(self) -> int:
        return len(self.junctions)

    @property
    def length(self) -> float:
        return float(sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in self.centreline))

    def centreline_points(self, spacing: float = 0.02) -> np.ndarray:
        out = []
        for p in self.centreline:
            seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
            d = np.concatenate([[0], np.cumsum(seg)])
            t = np.arange(0.0, d[-1] + 1e-9, spacing)
            out.append(np.column_stack([np.interp(t, d, p[:, 0]), np.interp(t, d, p[:, 1])]))
        return np.vstack(out)

    def distance_to_centreline(self, pts) -> np.ndarray:
        """Distance of each point (n, 2) to the nearest centreline point."""
        tree = getattr(self, "_tree", None)
        if tree is None:
            tree = cKDTree(self.centreline_points())
            object.__setattr__(self, "_tree", tree)
        d, _ = tree.query(np.asarray(pts, float).reshape(-1, 2))
        return d


def truth_of(world, res: float = 0.01) -> Truth:
    """Ground truth of a ``World`` (or a built-in name / path)."""
    w = world if isinstance(world, World) else load_world(world)
    return _truth_cached(id(w), w, res) if isinstance(world, World) else _truth_named(str(world), res)


@lru_cache(maxsize=32)
def _truth_named(name: str, res: float) -> Truth:
    return _compute(load_world(name), res)


_CACHE: dict = {}


def _truth_cached(key, w: World, res: float) -> Truth:
    k = (key, res)
    if k not in _CACHE or _CACHE[k][0] is not w:
        _CACHE[k] = (w, _compute(w, res))
    return _CACHE[k][1]


def _rasterize(poly: Polygon, res: float):
    minx, miny, maxx, maxy = poly.bounds
    pad = 3 * res
    ox, oy = minx - pad, miny - pad
    nx_, ny_ = int(np.ceil((maxx - minx + 2 * pad) / res)) + 1, int(np.ceil((maxy - miny + 2 * pad) / res)) + 1
    img = np.zeros((ny_, nx_), np.uint8)
    to_px = lambda c: np.round((np.asarray(c)[:, :2] - [ox, oy]) / res).astype(np.int32)
    cv2.fillPoly(img, [to_px(poly.exterior.coords)], 1)
    for ring in poly.interiors:
        cv2.fillPoly(img, [to_px(ring.coords)], 0)
    return img, (ox, oy)


def _compute(w: World, res: float) -> Truth:
    img, (ox, oy) = _rasterize(w.free_space, res)
    sk = skeletonize(img.astype(bool))
    ys, xs = np.nonzero(sk)
    xy = np.column_stack([xs * res + ox, ys * res + oy])
    idx = {(int(y), int(x)): i for i, (y, x) in enumerate(zip(ys, xs))}
    g = nx.Graph()
    g.add_nodes_from(range(len(xy)))
    for (y, x), i in idx.items():
        for dy, dx in ((0, 1), (1, -1), (1, 0), (1, 1)):
            j = idx.get((y + dy, x + dx))
            if j is not None:
                g.add_edge(i, j)
    # 8-connected skeleton pixels form small triangles; a spanning tree removes them (loops of
    # the pipe network survive as long as the free space has holes: then keep the full graph)
    if len(w.free_space.interiors) == 0:
        g = nx.minimum_spanning_tree(g)
    graph = _reduce(g, xy)
    graph = _prune(graph, spur=w.pipe_width)
    graph = _merge_junctions(graph, radius=w.pipe_width)
    graph = _prune(graph, spur=w.pipe_width)
    for n in graph.nodes:
        deg = graph.degree(n)
        graph.nodes[n]["kind"] = "junction" if deg >= 3 else ("dead_end" if deg == 1 else "bend")
    junc = np.array([graph.nodes[n]["xy"] for n in graph.nodes if graph.nodes[n]["kind"] == "junction"]).reshape(-1, 2)
    ends = np.array([graph.nodes[n]["xy"] for n in graph.nodes if graph.nodes[n]["kind"] == "dead_end"]).reshape(-1, 2)
    cl = [d["points"] for _, _, d in graph.edges(data=True)]
    return Truth(world_name=w.name, free_space=w.free_space, graph=graph, junctions=junc, dead_ends=ends, centreline=cl)


def _reduce(g: nx.Graph, xy: np.ndarray) -> nx.Graph:
    """Collapse chains of degree-2 pixels into polyline edges between key pixels."""
    key = {n for n in g.nodes if g.degree(n) != 2}
    out = nx.MultiGraph()
    for n in key:
        out.add_node(n, xy=xy[n])
    seen = set()
    for s in key:
        for nb in g.neighbors(s):
            if (s, nb) in seen:
                continue
            path = [s, nb]
            prev, cur = s, nb
            while cur not in key:
                nxt = [m for m in g.neighbors(cur) if m != prev]
                if not nxt:
                    break
                prev, cur = cur, nxt[0]
                path.append(cur)
            seen.add((path[-1], path[-2]))
            seen.add((s, nb))
            if cur in key and not (cur == s and len(path) <= 2):
                out.add_edge(s, cur, points=xy[path])
    return _simple(out)


def _simple(mg) -> nx.Graph:
    g = nx.Graph()
    for n, d in mg.nodes(data=True):
        g.add_node(n, **d)
    for a, b, d in mg.edges(data=True):
        if a == b:
            continue
        if g.has_edge(a, b) and len(g.edges[a, b]["points"]) <= len(d["points"]):
            continue
        g.add_edge(a, b, points=d["points"] if np.allclose(d["points"][0], g.nodes[a]["xy"]) else d["points"][::-1])
    return g


def _edge_len(p) -> float:
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def _prune(g: nx.Graph, spur: float) -> nx.Graph:
    """Remove leaf edges shorter than ``spur`` hanging off branching nodes (skeleton artefacts at
    corners and at slanted dead ends), then splice degree-2 nodes into single edges."""
    changed = True
    while changed:
        changed = False
        for m in list(g.nodes):
            if m not in g or g.degree(m) < 3:
                continue
            short = [n for n in g.neighbors(m) if g.degree(n) == 1 and _edge_len(g.edges[n, m]["points"]) < spur]
            if short and g.degree(m) - len(short) >= 1:
                g.remove_nodes_from(short)
                changed = True
        for n in list(g.nodes):
            if n in g and g.degree(n) == 2:
                a, b = list(g.neighbors(n))
                if a == b or g.has_edge(a, b):
                    continue
                pa = _oriented(g, a, n)
                pb = _oriented(g, n, b)
                g.remove_node(n)
                g.add_edge(a, b, points=np.vstack([pa, pb[1:]]))
                changed = True
    return g


def _oriented(g, a, b):
    p = g.edges[a, b]["points"]
    return p if np.linalg.norm(p[0] - g.nodes[a]["xy"]) <= np.linalg.norm(p[-1] - g.nodes[a]["xy"]) else p[::-1]


def _merge_junctions(g: nx.Graph, radius: float) -> nx.Graph:
    """Junction pixels of one junction (a short edge between two degree-3 nodes) become one node."""
    changed = True
    while changed:
        changed = False
        for a, b, d in list(g.edges(data=True)):
            if g.degree(a) >= 3 and g.degree(b) >= 3 and _edge_len(d["points"]) < radius:
                xy = (g.nodes[a]["xy"] + g.nodes[b]["xy"]) / 2
                for nb in list(g.neighbors(b)):
                    if nb == a:
                        continue
                    pts = _oriented(g, b, nb)
                    if not g.has_edge(a, nb):
                        g.add_edge(a, nb, points=np.vstack([xy, pts]))
                g.remove_node(b)
                g.nodes[a]["xy"] = xy
                changed = True
                break
    return g

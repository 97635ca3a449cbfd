"""The networkx pixel tree of the skeleton (section 7.2.2, Algorithm 9 steps 3–4): the reference
that :mod:`mhmap.mapping.skeleton`'s array code reproduces (tests check the two give the same
skeletons, order included). Only the disconnected-skeleton fallback of
:func:`mhmap.mapping.skeleton.pixel_tree_arrays` runs networkx (:func:`mhmap.mapping.skeleton.pixel_tree`)."""
from __future__ import annotations

import networkx as nx
import numpy as np
from shapely.geometry import Polygon

from ..config import SkeletonConfig
from .skeleton import SkeletonGeometry, _tree_geometry, boundary_end, pixel_tree, rasterize


def _chain(t: nx.Graph, start, nxt):
    """Walk from ``start`` through ``nxt`` along degree-2 nodes to the next key node."""
    path = [start, nxt]
    prev, cur = start, nxt
    while t.degree(cur) == 2:
        a, b = list(t.neighbors(cur))
        prev, cur = cur, (b if a == prev else a)
        path.append(cur)
    return path


def prune_spurs(t: nx.Graph, min_branch: float) -> nx.Graph:
    """Remove leaf branches shorter than ``min_branch`` (shortest first) while the tree keeps
    at least two leaves."""
    t = t.copy()
    while True:
        spurs = []
        for leaf in [n for n in t.nodes if t.degree(n) == 1]:
            path = _chain(t, leaf, next(iter(t.neighbors(leaf))))
            end = path[-1]
            if t.degree(end) >= 3:
                L = sum(t[a][b]["weight"] for a, b in zip(path, path[1:]))
                if L < min_branch:
                    spurs.append((L, path))
        if not spurs:
            return t
        spurs.sort(key=lambda s: s[0])
        _, path = spurs[0]
        t.remove_nodes_from(path[:-1])


def _extrapolate_numpy(tip_line: np.ndarray, poly: Polygon, p: SkeletonConfig) -> np.ndarray:
    """:func:`_extrapolate` in numpy (the reference of its kernels)."""
    if len(tip_line) < 2:
        return tip_line
    dd = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(tip_line, axis=0).T))])
    if dd[-1] > p.tip_trim + p.tip_window:
        tip_line = tip_line[dd <= dd[-1] - p.tip_trim]
    tip = tip_line[-1]
    back = tip_line[::-1]
    d = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(back, axis=0).T))])
    k = int(np.searchsorted(d, p.tip_window))
    k = min(max(k, 1), len(back) - 1)
    v = tip - back[k]
    end, n = boundary_end(tip, v, poly, p)
    if end is None:
        return tip_line
    ext = tip + np.outer(np.linspace(0, 1, n)[1:], end - tip)
    return np.vstack([tip_line, ext])


def _key_chains(t: nx.Graph):
    """The key nodes of a networkx tree (degree ≠ 2, node order) and its chains between them,
    each once (the reference of :func:`mhmap.mapping.kernels.tree_chains`)."""
    key = [n for n in t.nodes if t.degree(n) != 2]
    seen = set()
    raw_edges = []
    for n in key:
        for nb in t.neighbors(n):
            path = _chain(t, n, nb)
            sig = (min(path[0], path[-1]), max(path[0], path[-1]), min(path[1], path[-2]))
            if sig in seen:
                continue
            seen.add(sig)
            raw_edges.append(path)
    return key, raw_edges


def skeleton_from_tree(t: nx.Graph, poly: Polygon | None, p: SkeletonConfig = SkeletonConfig()) -> SkeletonGeometry:
    """Key nodes, smoothed edge polylines (leaf tips extrapolated) and splices of a pixel tree
    (networkx; the reference of :func:`skeleton_from_arrays`)."""
    if t.number_of_nodes() == 1 or t.number_of_edges() == 0:
        n0 = next(iter(t.nodes))
        xy = np.asarray(t.nodes[n0]["xy"], float)
        return SkeletonGeometry(nodes=xy.reshape(1, 2), edges=(), leaves=(0,), branches=(), splices=(), polygon=poly)
    key, raw_edges = _key_chains(t)
    kid = {n: i for i, n in enumerate(key)}
    leaves = [kid[n] for n in key if t.degree(n) == 1]
    branches = [kid[n] for n in key if t.degree(n) >= 3]
    nodes = np.array([t.nodes[n]["xy"] for n in key], float)
    chains = [(kid[path[0]], kid[path[-1]], np.array([t.nodes[n]["xy"] for n in path], float),
               t.degree(path[0]) == 1, t.degree(path[-1]) == 1) for path in raw_edges]
    return _tree_geometry(nodes, chains, leaves, branches, poly, p)


def skeleton_of_shape_nx(poly: Polygon, params: SkeletonConfig = SkeletonConfig()) -> SkeletonGeometry:
    """:func:`skeleton_of_shape` with the pixel tree in networkx (the reference: same result)."""
    img, origin = rasterize(poly, params.cell)
    t = pixel_tree(img, origin, params.cell)
    t = prune_spurs(t, params.min_branch)
    return skeleton_from_tree(t, poly, params)

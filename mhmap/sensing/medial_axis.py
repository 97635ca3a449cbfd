"""Medial axis of the alpha-hull image and the spatial curves C_k = scurve(I_k) (section 2.4.3).

Steps (Figures 2.10, 2.11): skeletonize the hull image (scikit-image); make the skeleton pixels
a graph (8-neighbours, networkx) and take its minimum spanning tree; prune the one-pixel leaves
(all degree-1 nodes, once); then remove leaf branches that are pixelation/corner artefacts — a
branch is kept only if it reaches ``min_branch`` beyond the inscribed disc at its branch point.
The remaining leaves are the terminals; for every pair of terminals (``n choose 2`` splices,
n = 2 + B for B branches) the tree path is smoothed by a B-spline (scipy ``splprep``), resampled
uniformly in arc length and extrapolated at both tips along the tip tangent averaged over the
tip neighbourhood, until it leaves the hull.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import cv2
import networkx as nx
import numpy as np
from scipy.interpolate import splev, splprep
from skimage.morphology import skeletonize

from ..geometry.curves import resample_polyline
from .posture_image import Grid

_OFFSETS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, math.sqrt(2.0)), (1, -1, math.sqrt(2.0)))   # (dy, dx, w)


@dataclass
class MedialAxis:
    skeleton: np.ndarray                 # (n, n) bool: raw skeleton pixels
    tree: nx.Graph                       # pruned MST; nodes are (ix, iy) cells
    leaves: list                         # terminal cells (ix, iy)
    grid: Grid
    pruned: int = 0                      # leaf branches removed as artefacts

    @property
    def n_leaves(self) -> int:
        return len(self.leaves)

    def leaf_points(self) -> np.ndarray:
        return self.grid.to_point(np.array(self.leaves, float).reshape(-1, 2))

    def tree_points(self) -> np.ndarray:
        return self.grid.to_point(np.array(list(self.tree.nodes), float).reshape(-1, 2))


@dataclass
class SpatialCurve:
    points: np.ndarray                   # (m, 2) node frame, uniform spacing, tail-side → head-side
    leaves: tuple                        # the pair of terminal indices it joins
    extrapolated: tuple = (0.0, 0.0)     # length added at the start / end [m]

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum()) if len(self.points) > 1 else 0.0


def _bbox(img, pad=2):
    ys, xs = np.nonzero(img)
    if len(xs) == 0:
        return None
    h, w = img.shape
    return (max(ys.min() - pad, 0), min(ys.max() + pad + 1, h), max(xs.min() - pad, 0), min(xs.max() + pad + 1, w))


def skeleton_graph(skel: np.ndarray) -> nx.Graph:
    """8-neighbour pixel graph of a skeleton image; nodes (ix, iy), weights 1 or √2."""
    skel = np.asarray(skel, bool)
    g = nx.Graph()
    ys, xs = np.nonzero(skel)
    g.add_nodes_from(zip(xs.tolist(), ys.tolist()))
    pad = np.pad(skel, 1)
    for dy, dx, wt in _OFFSETS:
        hit = pad[ys + 1 + dy, xs + 1 + dx]
        g.add_edges_from(((int(x), int(y)), (int(x + dx), int(y + dy)), {"weight": wt})
                         for x, y in zip(xs[hit], ys[hit]))
    return g


def _branch_walk(tree: nx.Graph, leaf):
    """Path from a leaf to the first node of degree ≥ 3 (or the other end of a path graph)."""
    path = [leaf]
    prev, cur = None, leaf
    while True:
        nbrs = [n for n in tree.neighbors(cur) if n != prev]
        if len(nbrs) != 1:
            return path, (len(nbrs) >= 2)
        prev, cur = cur, nbrs[0]
        path.append(cur)
        if tree.degree(cur) >= 3:
            return path, True


def _path_length(tree, path) -> float:
    return float(sum(tree.edges[a, b]["weight"] for a, b in zip(path[:-1], path[1:])))


def medial_axis(hull_img: np.ndarray, grid: Grid, min_branch: float = 0.15) -> MedialAxis:
    """Medial axis tree of a hull image (largest connected part)."""
    hull_img = np.asarray(hull_img)
    if hull_img.shape != (grid.n, grid.n):
        raise ValueError(f"medial axis: image shape {hull_img.shape} does not match the {grid.n}x{grid.n} grid")
    full = np.zeros(hull_img.shape, bool)
    box = _bbox(hull_img)
    if box is None:
        return MedialAxis(skeleton=full, tree=nx.Graph(), leaves=[], grid=grid)
    y0, y1, x0, x1 = box
    crop = (hull_img[y0:y1, x0:x1] > 0)
    # keep the largest connected component of the hull image
    nlab, lab, stats, _ = cv2.connectedComponentsWithStats(crop.astype(np.uint8), connectivity=8)
    if nlab > 2:
        crop = lab == (1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA])))
    skel = skeletonize(crop)
    full[y0:y1, x0:x1] = skel
    dist = cv2.distanceTransform(np.pad(crop, 1).astype(np.uint8), cv2.DIST_L2, 5)[1:-1, 1:-1] * grid.cell
    g = skeleton_graph(skel)
    if g.number_of_nodes() == 0:
        return MedialAxis(skeleton=full, tree=nx.Graph(), leaves=[], grid=grid)
    if g.number_of_nodes() > 1:
        comp = max(nx.connected_components(g), key=len)
        g = g.subgraph(comp).copy()
    tree = nx.minimum_spanning_tree(g, weight="weight")
    # prune one-pixel leaves (section 2.4.3), unless that would empty a tiny tree
    if tree.number_of_nodes() > 3:
        tree.remove_nodes_from([n for n in list(tree.nodes) if tree.degree(n) == 1])
    pruned = 0
    while True:
        leaves = [n for n in tree.nodes if tree.degree(n) == 1]
        if len(leaves) <= 2:
            break
        best = None
        for leaf in leaves:
            path, branched = _branch_walk(tree, leaf)
            if not branched:
                continue
            jx, jy = path[-1]
            protrusion = _path_length(tree, path) * grid.cell - dist[jy, jx]
            if best is None or protrusion < best[0]:
                best = (protrusion, path)
        if best is None or best[0] >= min_branch:
            break
        tree.remove_nodes_from(best[1][:-1])
        pruned += 1
    leaves = sorted(n for n in tree.nodes if tree.degree(n) <= 1)
    if tree.number_of_nodes() == 1:
        leaves = list(tree.nodes)
    nx.set_node_attributes(tree, {n: float(dist[n[1], n[0]]) for n in tree.nodes}, "radius")
    # shift cells back to full-image indices
    mapping = {n: (n[0] + x0, n[1] + y0) for n in tree.nodes}
    tree = nx.relabel_nodes(tree, mapping)
    leaves = [mapping[n] for n in leaves]
    return MedialAxis(skeleton=full, tree=tree, leaves=leaves, grid=grid, pruned=pruned)


def _smooth(pts: np.ndarray, sigma, spacing: float) -> np.ndarray:
    """Weighted B-spline smoothing (splprep with weights 1/σ_i and s = m) and uniform
    resampling at ``spacing``. ``sigma`` is a scalar or one expected error per point."""
    pts = np.asarray(pts, float)
    sig = np.broadcast_to(np.asarray(sigma, float), (len(pts),)).copy()
    keep = np.ones(len(pts), bool)
    keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
    pts, sig = pts[keep], sig[keep]
    length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0
    if length <= 1e-9:
        return pts[:1]
    n = max(int(round(length / spacing)) + 1, 2)
    if len(pts) >= 4:
        tck, _ = splprep([pts[:, 0], pts[:, 1]], w=1.0 / sig, s=float(len(pts)), k=3)
        dense = np.column_stack(splev(np.linspace(0.0, 1.0, max(10 * n, 50)), tck))
    else:
        dense = pts
    return resample_polyline(dense, n)


def point_sigma(radius, cell: float, sigma: float, thin_sigma: float) -> np.ndarray:
    """Expected lateral error of medial-axis pixels from the hull's inscribed radius there: where
    the hull is no wider than the body (≤ 1.5 cells: an unswept, anchored stretch whose lateral
    place in the pipe is unknown within the anchoring wave) σ = ``thin_sigma``; where it is
    ≥ 3 cells, σ = ``sigma``; linear in between."""
    r = np.asarray(radius, float) / cell
    f = np.clip((3.0 - r) / 1.5, 0.0, 1.0)
    return sigma + f * (thin_sigma - sigma)


def _tip_direction(pts: np.ndarray, window: float, spacing: float) -> np.ndarray:
    """Mean unit tangent over the last ``window`` of arc length, pointing out of the tip."""
    k = max(2, min(len(pts), int(round(window / spacing)) + 1))
    seg = np.diff(pts[-k:], axis=0)
    norms = np.linalg.norm(seg, axis=1, keepdims=True)
    u = (seg / np.maximum(norms, 1e-12)).mean(axis=0)
    nrm = np.linalg.norm(u)
    return u / nrm if nrm > 1e-9 else np.zeros(2)


def _extend(pts, hull_img, grid: Grid, window, spacing, max_len):
    """Extrapolate the end of ``pts`` along the averaged tip tangent while inside the hull."""
    d = _tip_direction(pts, window, spacing)
    if not np.any(d):
        return pts, 0.0
    steps = np.arange(1, int(max_len / spacing) + 1)[:, None] * spacing
    cand = pts[-1] + steps * d
    idx = grid.to_index(cand)
    ok = grid.inside(idx)
    inside = np.zeros(len(cand), bool)
    inside[ok] = hull_img[idx[ok, 1], idx[ok, 0]] > 0
    stop = len(cand) if inside.all() else int(np.argmin(inside))
    return np.vstack([pts, cand[:stop]]), stop * spacing


def spatial_curves(axis: MedialAxis, hull_img: np.ndarray, sigma: float = 0.025, spacing: float = 0.05,
                   tip_window: float = 0.3, max_extrapolation: float = 3.0, thin_sigma: float = 0.12) -> list[SpatialCurve]:
    """All leaf-to-leaf spatial curves of a medial axis (``n choose 2`` of them)."""
    grid = axis.grid
    out = []
    if axis.tree.number_of_nodes() < 2 or len(axis.leaves) < 2:
        return out
    for i, j in itertools.combinations(range(len(axis.leaves)), 2):
        path = nx.shortest_path(axis.tree, axis.leaves[i], axis.leaves[j], weight="weight")
        pts = grid.to_point(np.array(path, float))
        if len(pts) < 2:
            continue
        radius = [axis.tree.nodes[p].get("radius", 0.0) for p in path]
        pts = _smooth(pts, point_sigma(radius, grid.cell, sigma, thin_sigma), spacing)
        if len(pts) < 2:
            continue
        pts, e1 = _extend(pts, hull_img, grid, tip_window, spacing, max_extrapolation)
        pts, e0 = _extend(pts[::-1], hull_img, grid, tip_window, spacing, max_extrapolation)
        pts = pts[::-1]
        ends = (e0, e1)
        if pts[-1, 0] < pts[0, 0]:          # orient tail-side (−x of the node frame) → head-side
            pts, ends, (i, j) = pts[::-1], ends[::-1], (j, i)
        out.append(SpatialCurve(points=np.ascontiguousarray(pts), leaves=(i, j), extrapolated=ends))
    return out

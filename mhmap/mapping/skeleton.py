"""Skeleton generation from posture-image hulls (section 7.2.2, Algorithm 9; section 6.3.1).

Steps (Algorithm 9 / 6.3.1):

1. The alpha hulls of the posture images, already placed in one frame, are united (shapely
   ``unary_union``). The dissertation fills the hulls with points and takes the alpha shape of
   the point union; a morphological closing of the polygon union (buffer +r then −r, r =
   ``SkeletonConfig.closing``) is the same shape up to the alpha radius and needs no point fill.
2. The polygon is rasterized at the posture-image cell size (OpenCV ``fillPoly``) and thinned
   (scikit-image ``skeletonize``).
3. The skeleton pixels become a graph (8-neighbours), reduced to its minimum spanning tree; leaf
   spurs shorter than ``min_branch`` are pruned (6.3.1 snips leaves; pruning spurs by length
   removes the same hull-bump artefacts and keeps real branches). The tree lives in arrays
   (:class:`PixelTree`) worked by numba kernels (:mod:`mhmap.mapping.kernels.skeleton_tree`)
   that reproduce the networkx code of :mod:`mhmap.mapping.skeleton_nx` (their reference) to
   the order of nodes and neighbours: the same skeletons.
4. The tree is cut into polylines between key nodes (leaves and branch nodes), each resampled
   and smoothed, and every leaf polyline is extrapolated along its tip tangent to the polygon
   boundary (6.3.1).
5. The leaf-to-leaf paths are the splices (``computeSplices``).
6. (Not in the dissertation.) The skeleton map moves each
   skeleton across its tangent onto the mean of its members' spatial curves
   (:func:`align_to_curves`), so that the map the fits match curves to agrees with the curves:
   the medial axis of the raster union lies up to half a cell off and hooks at square ends.

The result, :class:`SkeletonGeometry`, is immutable and lives in whatever frame the hulls were
given in; :meth:`SkeletonGeometry.transformed` moves it rigidly (this is how a skeleton map moves
a child skeleton with its branch point without regenerating it).
"""
from __future__ import annotations

import functools
import itertools
import logging
import math
from dataclasses import dataclass, field
from typing import Hashable, NamedTuple, Sequence

import cv2
import networkx as nx
import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import cKDTree
from shapely.geometry import LineString, MultiPolygon, Polygon
from shapely.ops import unary_union
from skimage.morphology import skeletonize

from ..config import SkeletonConfig
from ..geometry.curves import resample_polyline, unit_tangents_normals
from ..geometry.poses import transform_points
from ..errors import MhmapError
from . import kernels as K
from .bounded_cache import bounded_put

log = logging.getLogger(__name__)


class SkeletonError(MhmapError, ValueError):
    pass


def as_polygon(hull) -> Polygon:
    """A shapely polygon from a Polygon or an (n, 2) ring."""
    if isinstance(hull, (Polygon, MultiPolygon)):
        return hull
    pts = np.asarray(hull, float).reshape(-1, 2)
    if len(pts) < 3:
        raise SkeletonError(f"a hull needs at least 3 points, got {len(pts)}")
    return Polygon(pts).buffer(0)


def transform_polygon(pose, poly) -> Polygon:
    """Polygon given in frame ``pose`` expressed in the parent frame."""
    poly = as_polygon(poly)
    if isinstance(poly, MultiPolygon):
        return MultiPolygon([transform_polygon(pose, p) for p in poly.geoms])
    ext = transform_points(pose, np.asarray(poly.exterior.coords))
    holes = [transform_points(pose, np.asarray(h.coords)) for h in poly.interiors]
    return Polygon(ext, holes)


def polyline_length(p) -> float:
    p = np.asarray(p, float)
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0


def smooth_polyline_numpy(pts, spacing: float, sigma: float, keep_ends: bool = True) -> np.ndarray:
    """:func:`smooth_polyline` in numpy and scipy (the reference of its kernel; used where the
    kernel declines: fewer than 2 distinct points, which raises here)."""
    pts = np.asarray(pts, float)
    L = polyline_length(pts)
    if L < 1e-9:
        return pts[:1].copy()
    n = max(2, int(round(L / spacing)) + 1)
    r = resample_polyline(pts, n)
    if sigma > 0 and n > 4:
        s = np.column_stack([gaussian_filter1d(r[:, 0], sigma, mode="nearest"),
                             gaussian_filter1d(r[:, 1], sigma, mode="nearest")])
        if keep_ends:
            s[0], s[-1] = r[0], r[-1]
        r = s
    return r


_NO_WEIGHTS = np.zeros(0)


@functools.lru_cache(maxsize=16)
def _gaussian_weights(sigma: float) -> np.ndarray:
    """The kernel ``gaussian_filter1d(·, sigma)`` applies (radius int(4σ + 0.5), scipy's
    truncation), read off as its response to a unit impulse: exactly the weights it uses."""
    r = int(4.0 * sigma + 0.5)
    e = np.zeros(2 * r + 1)
    e[r] = 1.0
    w = gaussian_filter1d(e, sigma, mode="nearest")
    w.flags.writeable = False
    return w


def smooth_polyline(pts, spacing: float, sigma: float, keep_ends: bool = True) -> np.ndarray:
    """Resample ``pts`` every ``spacing`` metres and Gaussian-smooth (ends kept fixed); one
    numba call (:func:`mhmap.mapping.kernels.smooth_polyline`), bit for bit
    :func:`smooth_polyline_numpy`."""
    pts = np.asarray(pts, float)
    if pts.ndim == 2 and pts.shape[1] == 2:
        w = _gaussian_weights(float(sigma)) if sigma > 0 else _NO_WEIGHTS
        out, ok = K.smooth_polyline(np.ascontiguousarray(pts), float(spacing), w, bool(keep_ends))
        if ok:
            # numpy's own float64 descriptor (a cached kernel's arrays carry an unpickled copy:
            # equal, but pickles of the geometry would differ)
            return out.view(np.float64)
    return smooth_polyline_numpy(pts, spacing, sigma, keep_ends)


@dataclass(frozen=True)
class SkeletonGeometry:
    """A skeleton tree in one frame.

    ``nodes`` (k, 2): key nodes (leaves — at the extrapolated tips — and branch nodes);
    ``edges``: (i, j, polyline from node i to node j); ``leaves``/``branches``: node indices;
    ``splices``: leaf-to-leaf polylines (i, j, polyline); ``polygon``: the alpha shape."""
    nodes: np.ndarray
    edges: tuple
    leaves: tuple
    branches: tuple
    splices: tuple
    polygon: Polygon | None = field(default=None, compare=False)
    # min_arm -> indices of junction_points' nodes; shared by the rigidly moved copies, whose
    # arms are as long (the population log asks every hypothesis' map at every node)
    _junction_memo: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def polylines(self) -> list[np.ndarray]:
        return [e[2] for e in self.edges]

    @property
    def terminals(self) -> np.ndarray:
        return self.nodes[list(self.leaves)].reshape(-1, 2)

    @property
    def branch_points(self) -> np.ndarray:
        return self.nodes[list(self.branches)].reshape(-1, 2)

    def junction_points(self, min_arm: float) -> np.ndarray:
        """Branch nodes with at least three arms reaching ``min_arm`` or farther (the arm's
        reach is the longest path out of the node through that edge): real junctions inside one
        skeleton tree, not hull-bump spurs."""
        key = float(min_arm)
        if key not in self._junction_memo:
            self._junction_memo[key] = self._junction_nodes(key)
        return self.nodes[list(self._junction_memo[key])].reshape(-1, 2)

    def _junction_nodes(self, min_arm: float) -> tuple:
        if not self.branches:
            return ()
        kg = nx.Graph()
        for i, j, pl in self.edges:
            kg.add_edge(i, j, weight=polyline_length(pl))
        out = []
        for b in self.branches:
            arms = 0
            for nb in kg.neighbors(b):
                h = kg.copy()
                h.remove_edge(b, nb)
                reach = kg[b][nb]["weight"] + max(nx.single_source_dijkstra_path_length(h, nb).values())
                arms += reach >= min_arm
            if arms >= 3:
                out.append(b)
        return tuple(out)

    def points(self) -> np.ndarray:
        """All polyline points (the skeleton's point soup)."""
        if not self.edges:
            return self.nodes.copy()
        return np.vstack([e[2] for e in self.edges])

    @property
    def length(self) -> float:
        return float(sum(polyline_length(e[2]) for e in self.edges))

    def transformed(self, pose) -> "SkeletonGeometry":
        """This skeleton moved rigidly by ``pose`` (geometry given in frame ``pose``)."""
        tp = lambda p: transform_points(pose, p)
        return SkeletonGeometry(
            nodes=tp(self.nodes), edges=tuple((i, j, tp(p)) for i, j, p in self.edges),
            leaves=self.leaves, branches=self.branches,
            splices=tuple((i, j, tp(p)) for i, j, p in self.splices),
            polygon=None if self.polygon is None else transform_polygon(pose, self.polygon),
            _junction_memo=self._junction_memo)


def union_shape(hulls: Sequence, closing: float) -> Polygon:
    """Alpha shape of the union of hulls (Algorithm 9, first three lines; see module doc)."""
    polys = [as_polygon(h) for h in hulls]
    polys = [p for p in polys if not p.is_empty and p.area > 0]
    if not polys:
        raise SkeletonError("no non-empty hulls to build a skeleton from")
    return closed_shape(unary_union(polys), closing)


def closed_shape(u, closing: float) -> Polygon:
    """The union ``u`` closed by ``closing`` (buffer out and in), its largest part."""
    if closing > 0:
        u = u.buffer(closing, join_style=1).buffer(-closing, join_style=1)
    if isinstance(u, MultiPolygon):
        parts = sorted(u.geoms, key=lambda g: g.area, reverse=True)
        log.debug("hull union has %d parts; keeping the largest (%.2f of %.2f m²)", len(parts), parts[0].area, u.area)
        u = parts[0]
    if u.is_empty:
        raise SkeletonError("the hull union is empty")
    return u


def rasterize(poly: Polygon, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Binary image of ``poly`` (row = y, col = x) and the world position of pixel (0, 0)."""
    minx, miny, maxx, maxy = poly.bounds
    pad = 3
    origin = np.array([minx - pad * cell, miny - pad * cell])
    w = int(math.ceil((maxx - minx) / cell)) + 2 * pad + 1
    h = int(math.ceil((maxy - miny) / cell)) + 2 * pad + 1
    img = np.zeros((h, w), np.uint8)

    def px(ring):
        c = (np.asarray(ring.coords)[:, :2] - origin) / cell
        return np.round(c).astype(np.int32).reshape(-1, 1, 2)

    cv2.fillPoly(img, [px(poly.exterior)], 1)
    holes = [px(r) for r in poly.interiors]
    if holes:
        cv2.fillPoly(img, holes, 0)
    return img, origin


_STEPS = ((0, 1), (1, 0), (1, 1), (1, -1))    # E, S, SE, SW


def _skeleton_pixels(img: np.ndarray, origin: np.ndarray, cell: float):
    """The skeleton pixels of ``img`` (row-major), their world positions and each one's E, S, SE
    and SW neighbour (−1: none), the edge weights of those steps."""
    sk = skeletonize(img.astype(bool))
    rr, cc = np.nonzero(sk)
    if len(rr) == 0:
        raise SkeletonError("the skeletonized image is empty")
    xy = origin + cell * np.column_stack([cc, rr]).astype(float)
    label = np.full((sk.shape[0] + 2, sk.shape[1] + 2), -1, np.int64)
    label[rr + 1, cc + 1] = np.arange(len(rr))
    nb = np.column_stack([label[rr + 1 + dr, cc + 1 + dc] for dr, dc in _STEPS])
    weights = [math.hypot(dr, dc) * cell for dr, dc in _STEPS]
    return xy, nb, weights


def pixel_tree(img: np.ndarray, origin: np.ndarray, cell: float) -> nx.Graph:
    """Minimum spanning tree of the 8-connected skeleton pixels of ``img`` (nodes carry 'xy'):
    the networkx reference of :func:`pixel_tree_arrays`, and its path for a disconnected
    skeleton."""
    return _graph_tree(*_skeleton_pixels(img, origin, cell))


def _graph_tree(xy, nb, weights) -> nx.Graph:
    """The networkx spanning tree of skeleton pixels given as :func:`_skeleton_pixels` returns them."""
    g = nx.Graph()
    g.add_nodes_from((k, {"xy": xy[k]}) for k in range(len(xy)))
    # 8-neighbour edges, each pixel (row-major order) to its E, S, SE and SW neighbours in that
    # order — the insertion order decides the spanning tree among equal weights
    ks, ds = np.nonzero(nb >= 0)
    g.add_edges_from((int(k), int(nb[k, d]), {"weight": weights[d]}) for k, d in zip(ks.tolist(), ds.tolist()))
    if not nx.is_connected(g):
        comp = max(nx.connected_components(g), key=len)
        g = g.subgraph(comp).copy()
    return nx.minimum_spanning_tree(g)


@dataclass
class PixelTree:
    """A pixel tree on arrays (the layout of :mod:`mhmap.mapping.kernels.skeleton_tree`): node
    i at ``xy[i]``, its neighbours ``adj[i, :deg[i]]`` in networkx's adjacency order with the
    edge weights ``adjw``; ``alive`` the nodes not pruned. Node order is index order."""
    xy: np.ndarray
    adj: np.ndarray
    adjw: np.ndarray
    deg: np.ndarray
    alive: np.ndarray

    @classmethod
    def from_graph(cls, t: nx.Graph) -> "PixelTree":
        """The arrays of a networkx tree whose nodes carry 'xy' (nodes renumbered in its node
        order, adjacency and weights in its order)."""
        nodes = list(t.nodes)
        pos = {n: i for i, n in enumerate(nodes)}
        width = max([8] + [d for _, d in t.degree])
        adj = np.full((len(nodes), width), -1, np.int64)
        adjw = np.zeros((len(nodes), width))
        deg = np.zeros(len(nodes), np.int64)
        for i, n in enumerate(nodes):
            for s, (m, d) in enumerate(t.adj[n].items()):
                adj[i, s], adjw[i, s] = pos[m], d["weight"]
            deg[i] = len(t.adj[n])
        xy = np.array([t.nodes[n]["xy"] for n in nodes], float).reshape(-1, 2)
        return cls(xy, adj, adjw, deg, np.ones(len(nodes), bool))


def pixel_tree_arrays(img: np.ndarray, origin: np.ndarray, cell: float) -> PixelTree:
    """:func:`pixel_tree` on arrays: the same tree (nodes, adjacency order, weights), Kruskal's
    accepted edges found by :func:`mhmap.mapping.kernels.mst_edges`. A disconnected skeleton
    (rare) goes through :func:`pixel_tree` (its largest component, networkx's node order)."""
    xy, nb, weights = _skeleton_pixels(img, origin, cell)
    n = len(xy)
    edges, step = K.mst_edges(nb)
    if len(edges) != n - 1:
        return PixelTree.from_graph(_graph_tree(xy, nb, weights))
    adj, adjw, deg = K.tree_adjacency(n, edges, np.array(weights)[step], 8)
    return PixelTree(xy, adj, adjw, deg, np.ones(n, bool))


def prune_spurs_arrays(t: PixelTree, min_branch: float) -> PixelTree:
    """:func:`mhmap.mapping.skeleton_nx.prune_spurs` on arrays (:func:`mhmap.mapping.kernels.prune_spurs`)."""
    adj, adjw, deg, alive = K.prune_spurs(t.adj, t.adjw, t.deg, t.alive, float(min_branch))
    return PixelTree(t.xy, adj, adjw, deg, alive)


def boundary_end(tip, v, poly: Polygon, p: SkeletonConfig):
    """Where the ray from a leaf ``tip`` along the tangent ``v`` (normalized here) leaves the
    polygon (at most ``max_extrapolation`` on) and the number of samples to it, or (None, 0)
    when ``v`` vanishes or the ray stays within half a spacing of the tip."""
    nv = math.hypot(v[0], v[1])
    if nv < 1e-9:
        return None, 0
    v = v / nv
    ray = LineString([tip, tip + v * p.max_extrapolation])
    inter = ray.intersection(poly)
    end = None
    if not inter.is_empty:
        for g in getattr(inter, "geoms", [inter]):
            c = np.asarray(g.coords)
            if len(c) >= 2 and np.linalg.norm(c[0] - tip) < 1e-6:
                end = c[-1]
                break
    if end is None or np.linalg.norm(end - tip) < p.spacing * 0.5:
        return None, 0
    return end, max(2, int(math.ceil(np.linalg.norm(end - tip) / p.spacing)) + 1)


def _extrapolate(tip_line: np.ndarray, poly: Polygon, p: SkeletonConfig) -> np.ndarray:
    """Extend a polyline (ending at its tip) along the tip tangent to the polygon boundary: the
    trimming and the tangent (:func:`mhmap.mapping.kernels.tip_tangent`) and the extension
    (:func:`mhmap.mapping.kernels.extend_tip`) in numba, the rest as :func:`mhmap.mapping.skeleton_nx._extrapolate_numpy`
    (bit for bit the same)."""
    if len(tip_line) < 2:
        return tip_line
    tip_line = np.ascontiguousarray(tip_line, float)
    m, trimmed, vx, vy = K.tip_tangent(tip_line, p.tip_trim, p.tip_window)
    if trimmed:
        tip_line = tip_line[:m].copy()
    tip = tip_line[-1]
    v = np.array([vx, vy])
    end, n = boundary_end(tip, v, poly, p)
    if end is None:
        return tip_line
    return K.extend_tip(tip_line, np.ascontiguousarray(end, float), n).view(np.float64)


def skeleton_from_arrays(t: PixelTree, poly: Polygon | None, p: SkeletonConfig = SkeletonConfig(), *,
                         splices: bool = True) -> SkeletonGeometry:
    """:func:`mhmap.mapping.skeleton_nx.skeleton_from_tree` of a tree on arrays (chains by
    :func:`mhmap.mapping.kernels.tree_chains`): the same geometry (``splices``: see
    :func:`skeleton_of_shape`)."""
    alive = np.flatnonzero(t.alive)
    if len(alive) == 1 or not t.deg[alive].any():
        xy = np.asarray(t.xy[alive[0]], float)
        return SkeletonGeometry(nodes=xy.reshape(1, 2), edges=(), leaves=(0,), branches=(), splices=(), polygon=poly)
    key, flat, off = K.tree_chains(t.adj, t.deg, t.alive)
    kid = np.full(len(t.deg), -1, np.int64)
    kid[key] = np.arange(len(key))
    kdeg = t.deg[key]
    leaves = np.flatnonzero(kdeg == 1).tolist()
    branches = np.flatnonzero(kdeg >= 3).tolist()
    nodes = t.xy[key]
    off = off.tolist()
    chains = []
    for c in range(len(off) - 1):
        path = flat[off[c]:off[c + 1]]
        a, b = int(path[0]), int(path[-1])
        chains.append((int(kid[a]), int(kid[b]), t.xy[path], bool(t.deg[a] == 1), bool(t.deg[b] == 1)))
    return _tree_geometry(nodes, chains, leaves, branches, poly, p, splices=splices)


def _tree_geometry(nodes, chains, leaves, branches, poly, p: SkeletonConfig, *, splices: bool = True) -> SkeletonGeometry:
    """The geometry of a cut tree: ``chains`` (i, j, the pixel positions from key node i to key
    node j, whether i is a leaf, whether j is) smoothed, leaf ends extrapolated to ``poly``, leaf
    nodes moved to the tips, then the splices."""
    edges = []
    for i, j, pts, i_leaf, j_leaf in chains:
        pl = smooth_polyline(pts, p.spacing, p.smooth)
        # leaf ends: extrapolate to the boundary
        if poly is not None and j_leaf:
            pl = _extrapolate(pl, poly, p)
        if poly is not None and i_leaf:
            pl = _extrapolate(pl[::-1], poly, p)[::-1]
        edges.append((i, j, pl))
    return _assembled(nodes, edges, leaves, branches, poly, p, splices=splices)


def _assembled(nodes, edges, leaves, branches, poly, p: SkeletonConfig, *, splices: bool = True) -> SkeletonGeometry:
    """The geometry of shaped ``edges``: leaf nodes moved to their edges' tips, then the splices
    (none when ``splices`` is false)."""
    nodes = nodes.copy()
    for i, j, pl in edges:
        if i in leaves:
            nodes[i] = pl[0]
        if j in leaves:
            nodes[j] = pl[-1]
    return SkeletonGeometry(nodes=nodes, edges=tuple(edges), leaves=tuple(leaves), branches=tuple(branches),
                            splices=tuple(compute_splices(nodes, edges, leaves, p)) if splices else (), polygon=poly)


def curve_offsets(pl: np.ndarray, t: np.ndarray, n: np.ndarray, pts: np.ndarray, tan: np.ndarray, tree,
                  reach: float, k: int = 64) -> np.ndarray:
    """Mean signed offset, along ``pl``'s left normals ``n`` (unit tangents ``t``), of the curve
    points ``pts`` (unit tangents ``tan``, in the KD-tree ``tree``) among the ``k`` nearest within
    ``reach`` of each polyline point that run within 30° of it; NaN where none does."""
    k = min(k, len(pts))
    _, idx = tree.query(pl, k=k, distance_upper_bound=reach)
    idx = idx.reshape(len(pl), k)
    hit = idx < len(pts)
    j = np.where(hit, idx, 0)
    par = hit & (np.abs(np.einsum("ikd,id->ik", tan[j], t)) > math.cos(math.radians(30.0)))
    lat = np.einsum("ikd,id->ik", pts[j] - pl[:, None, :], n)
    cnt = par.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, (lat * par).sum(axis=1) / cnt, np.nan)


class MemberCurve(NamedTuple):
    """A member's spatial curve as :func:`align_to_curves` reads it: ``key`` names these exact
    points (the skeleton map's (node, pose bytes)), ``tangents`` are theirs
    (:func:`unit_tangents_normals`; none for fewer than two points) and ``box`` their bounding
    box (x_min, y_min, x_max, y_max), made once with the placed curve, not at every regeneration."""
    key: Hashable
    points: np.ndarray
    tangents: np.ndarray
    box: np.ndarray

    @classmethod
    def of(cls, key: Hashable, points) -> "MemberCurve":
        pts = np.asarray(points, float)
        if len(pts) < 2:
            return cls(key, pts, np.empty((0, 2)), np.full(4, np.nan))
        return cls(key, pts, unit_tangents_normals(pts)[0], np.r_[pts.min(axis=0), pts.max(axis=0)])


ALIGNED_CACHE = 4096     # aligned edges kept


def align_to_curves(g: SkeletonGeometry, members: Sequence[MemberCurve], p: SkeletonConfig,
                    cache: dict) -> SkeletonGeometry:
    """The skeleton moved across its tangent onto the mean of its members' spatial curves, its
    splices made from the moved edges (``g`` may come without them: ``skeleton_of_shape(...,
    splices=False)``).

    The medial axis of the hulls' union sits where the union's boundary puts it: on a raster
    row up to half a cell off (2.4 cm in a straight pipe, session 21), hooked at a square end,
    and pushed by whichever member's hull reaches farthest. The mapper's fits match curves to
    it, so a fit on a map of true poses turns by that disagreement (experiments/fit_error.py).
    Each polyline point moves by the mean offset of the member curve points within
    ``p.align_reach`` that run alongside it (smoothed over ``p.smooth`` samples); ends at branch
    nodes keep their place, the offset tapering to 0 over ``p.align_taper`` towards them, so
    the tree stays joined; where no curve runs alongside, the nearest offset along the polyline
    holds. Decision documented in experiments/results/generalize.md (session 21).

    Each edge reads only its *support*: the curves whose bounding box comes within
    ``p.align_reach`` of the edge's (every point that can pull it is in one of them). An edge
    whose polyline, leaf ends and support (by key, the same point arrays) are those of an
    earlier call is taken from ``cache`` (issue 17: a skeleton regenerated as the robot extends
    one end re-aligns that end only)."""
    members = [m for m in members if len(m.points) >= 2]
    if not g.edges:
        return g
    if not members:       # nothing to move the edges onto: only the splices to make
        return _assembled(g.nodes, list(g.edges), list(g.leaves), g.branches, g.polygon, p)
    boxes = np.array([m.box for m in members])
    leaves = set(g.leaves)
    edges = []
    for i, j, pl in g.edges:
        lo, hi = pl.min(axis=0) - p.align_reach, pl.max(axis=0) + p.align_reach
        sup = [members[k] for k in np.flatnonzero((boxes[:, 0] <= hi[0]) & (boxes[:, 2] >= lo[0])
                                                  & (boxes[:, 1] <= hi[1]) & (boxes[:, 3] >= lo[1]))]
        key = (pl.tobytes(), i in leaves, j in leaves, p.align_reach, p.align_taper, p.smooth, tuple(m.key for m in sup))
        hit = cache.get(key)
        if hit is not None and all(a is m.points for a, m in zip(hit[0], sup)):
            out = hit[1]
        else:
            out = _aligned_edge(pl, i in leaves, j in leaves, sup, p)
            bounded_put(cache, key, ([m.points for m in sup], out), ALIGNED_CACHE)
        edges.append((i, j, out))
    return _assembled(g.nodes, edges, list(g.leaves), g.branches, g.polygon, p)


def _aligned_edge(pl: np.ndarray, i_leaf: bool, j_leaf: bool, support: list, p: SkeletonConfig) -> np.ndarray:
    """One edge of :func:`align_to_curves`, read from its ``support`` curves."""
    if not support:
        return pl
    pts = np.vstack([m.points for m in support])
    tan = np.vstack([m.tangents for m in support])
    t, n = unit_tangents_normals(pl)
    off = curve_offsets(pl, t, n, pts, tan, cKDTree(pts), p.align_reach)
    ok = np.isfinite(off)
    if not ok.any():
        return pl
    idx = np.arange(len(pl))
    off = np.interp(idx, idx[ok], off[ok])
    off = gaussian_filter1d(off, p.smooth, mode="nearest") if p.smooth > 0 else off
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pl, axis=0), axis=1))]
    w = np.ones(len(pl))
    if not i_leaf:
        w = np.minimum(w, s / p.align_taper)
    if not j_leaf:
        w = np.minimum(w, (s[-1] - s) / p.align_taper)
    return pl + (np.clip(w, 0.0, 1.0) * off)[:, None] * n


def compute_splices(nodes, edges, leaves, p: SkeletonConfig = SkeletonConfig()) -> list:
    """All leaf-to-leaf paths of the key-node tree (``computeSplices``), as smoothed polylines."""
    kg = nx.Graph()
    for k, (i, j, pl) in enumerate(edges):
        kg.add_edge(i, j, k=k)
    out = []
    for a, b in itertools.combinations(sorted(leaves), 2):
        if a not in kg or b not in kg:
            continue
        path = nx.shortest_path(kg, a, b)
        pieces = []
        for u, v in zip(path, path[1:]):
            i, j, pl = edges[kg[u][v]["k"]]
            pieces.append(pl if i == u else pl[::-1])
        pts = np.vstack([pieces[0]] + [q[1:] for q in pieces[1:]])
        out.append((a, b, smooth_polyline(pts, p.spacing, p.smooth)))
    if not out and edges:
        out.append((edges[0][0], edges[0][1], edges[0][2]))
    return out


def generate_skeleton(hulls: Sequence, params: SkeletonConfig = SkeletonConfig()) -> SkeletonGeometry:
    """Algorithm 9: the skeleton tree and splices of the union of ``hulls`` (all in one frame)."""
    return skeleton_of_shape(union_shape(hulls, params.closing), params)


def skeleton_of_shape(poly: Polygon, params: SkeletonConfig = SkeletonConfig(), *,
                      splices: bool = True) -> SkeletonGeometry:
    """Algorithm 9 after the union: raster, medial axis, pixel tree, pruned, splices. Without
    ``splices`` the geometry has none, for a caller that reshapes the edges and assembles it
    again (:func:`align_to_curves` does: the splices were made twice, issue 17)."""
    img, origin = rasterize(poly, params.cell)
    t = pixel_tree_arrays(img, origin, params.cell)
    t = prune_spurs_arrays(t, params.min_branch)
    return skeleton_from_arrays(t, poly, params, splices=splices)


def longest_splice(skel: SkeletonGeometry) -> np.ndarray:
    """The longest leaf-to-leaf path (the axis of section 6.3.1)."""
    if not skel.splices:
        return skel.points()
    return max((s[2] for s in skel.splices), key=polyline_length)

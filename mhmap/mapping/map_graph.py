"""The skeleton map read as one network (7.2.3): global terminals and splices across merged
skeletons (merge distance 0.2), the merged graph the explorer plans on, the junctions the map
believes in, and DESIGN.md's map.json. A mixin of :class:`mhmap.mapping.skeleton_map.SkeletonMap`
(building the map is there; this module only reads it)."""
from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from .skeleton import smooth_polyline


def _path_finder(g: nx.Graph, n_points: int, sources: list):
    """``path(a, b)``: the path ``nx.dijkstra_path(g, sources[a], sources[b])`` returns (None
    when there is none). When ``g`` is a forest (the merged skeleton graph of one skeleton, or of
    skeletons without cross links that close a loop) that path is the only simple path, found by
    one breadth-first search per source (scipy); otherwise one single-source Dijkstra per source
    (networkx), whose path to a target is final when the target is popped, as in the pairwise
    call."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components
    forest = False
    if all(s in g for s in sources) and g.number_of_edges():
        e = np.array(list(g.edges()), np.int64).reshape(-1, 2)
        adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n_points, n_points)).tocsr()
        n_comp, _ = connected_components(adj, directed=False)
        forest = bool(np.all(e[:, 0] != e[:, 1])) and len(e) == n_points - n_comp
    cache: dict = {}
    if forest:
        def path(a, b):
            if a not in cache:
                cache[a] = breadth_first_order(adj, sources[a], directed=False, return_predecessors=True)[1]
            pred, src, v = cache[a], sources[a], sources[b]
            if v == src:
                return [src]
            if pred[v] < 0:
                return None
            out = [v]
            while v != src:
                v = int(pred[v])
                out.append(v)
            return out[::-1]
        return path

    def path(a, b):
        if a not in cache:
            cache[a] = nx.single_source_dijkstra_path(g, sources[a])
        return cache[a].get(sources[b])
    return path


_COS_SHARED = float(np.cos(np.pi / 4))
_PROTRUSION = 0.1         # [m] a terminal this far beyond another skeleton's points near it is not contained
_OUTWARD_REACH = 0.4       # [m] of a skeleton's own points behind a terminal that give its direction


def _outward(own: np.ndarray, t) -> np.ndarray:
    """Unit direction in which a skeleton leaves through its terminal ``t``: from the mean of
    its points within ``_OUTWARD_REACH`` of ``t`` to ``t`` (zero when it has none)."""
    t = np.asarray(t, float)
    near = own[np.hypot(own[:, 0] - t[0], own[:, 1] - t[1]) <= _OUTWARD_REACH] if len(own) else own
    v = t - near.mean(axis=0) if len(near) else np.zeros(2)
    n = float(np.hypot(*v))
    return v / n if n > 1e-9 else np.zeros(2)


class MapGraph:
    """Reading a skeleton map as one network (see the module docstring)."""

    def global_terminals(self) -> np.ndarray:
        """The map's terminals: every skeleton's terminals but those lying on another skeleton
        (within ``terminal_contained``: a child's root on its parent, an arm end inside another
        skeleton's pipe), terminals closer than ``terminal_merge`` kept once. Two skeletons that
        *end together* — a terminal of each within ``terminal_merge``, pointing out the same way
        (a doubled arm: the way back mapped as a second skeleton over the first) — keep that
        end: it is the arm's end, and dropping it as contained in the other left the arm with
        no end at all (no splice along it, the particles without fits; session 14,
        experiments/results/map_accuracy.md)."""
        key = ("terminals",)
        if key in self._cache:
            return self._cache[key]
        pts, ids = self.skeleton_points()
        ends = {sid: [np.asarray(t, float) for t in g.terminals]
                for sid in sorted(self.skeletons) if (g := self.world_geometry(sid)) is not None}
        out = []
        tree = cKDTree(pts) if len(pts) else None     # one tree; a terminal asks for other skeletons' points near it
        for sid, terms in ends.items():
            for t in terms:
                near = tree.query_ball_point(t, self.params.terminal_contained) if tree is not None else []
                others = [i for i in near if ids[i] != sid]
                if others and not self._shared_end(sid, t, ends, pts, ids) \
                        and not self._protrudes(sid, t, pts, ids, others):
                    continue
                if any(np.hypot(*(t - q)) < self.params.terminal_merge for q in out):
                    continue
                out.append(np.asarray(t, float))
        res = np.array(out).reshape(-1, 2)
        self._cache[key] = res
        return res

    def _protrudes(self, sid: int, t: np.ndarray, pts: np.ndarray, ids: np.ndarray, others: list) -> bool:
        """Whether terminal ``t`` of skeleton ``sid`` reaches at least ``_PROTRUSION`` beyond
        every point of the other skeletons near it (``others``, indices into ``pts``), in the
        direction it leaves through: an arm mapped a little further than another skeleton's
        stub of it ends beyond that stub, not inside its pipe. Dropping it as contained left
        explored X s4 (session 34) with no terminal in its north arm — its tip 0.15 m beyond
        the hooked stub of the other skeleton — and the exploration ended ``complete`` with
        4 m of the arm unseen."""
        out = _outward(pts[ids == sid], t)
        if not np.any(out):
            return False
        ahead = (pts[others] - t) @ out
        return bool(np.max(ahead) <= -_PROTRUSION)

    def _shared_end(self, sid: int, t: np.ndarray, ends: dict, pts: np.ndarray, ids: np.ndarray) -> bool:
        """Whether another skeleton has a terminal within ``terminal_merge`` of ``t`` pointing
        out the same way (within 45°): the two end together. The directions are computed only
        here, for the few terminals that lie on another skeleton."""
        outward = None
        for other, terms in ends.items():
            if other == sid:
                continue
            for q in terms:
                if np.hypot(*(q - t)) < self.params.terminal_merge:
                    if outward is None:
                        outward = _outward(pts[ids == sid], t)
                    if float(_outward(pts[ids == other], q) @ outward) > _COS_SHARED:
                        return True
        return False

    def merged_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The merged graph as arrays: points (n, 2), edges (m, 2) into them and edge lengths
        (m,) — every skeleton tree's polylines (key nodes shared), then the links between points
        of different skeletons closer than the merge distance (0.2, 7.2.3)."""
        key = ("graph arrays",)
        if key in self._cache:
            return self._cache[key]
        pts, owner, edges, n = [], [], [], 0
        for sid in sorted(self.skeletons):
            geom = self.world_geometry(sid)
            if geom is None:
                continue
            key_index: dict = {}
            for i, j, pl in geom.edges:
                pl = np.asarray(pl, float)
                idx = np.arange(n, n + len(pl), dtype=np.int64)
                fresh = np.ones(len(pl), bool)          # False: a key node seen on an earlier edge
                if i in key_index:
                    fresh[0], idx[0] = False, key_index[i]
                if len(pl) > 1 and j in key_index:
                    fresh[-1], idx[-1] = False, key_index[j]
                k = np.cumsum(fresh) - 1 + n                # new points numbered in order
                idx = np.where(fresh, k, idx)
                n += int(fresh.sum())
                pts.append(pl[fresh])
                owner.append(np.full(int(fresh.sum()), sid))
                key_index.setdefault(i, int(idx[0]))
                key_index.setdefault(j, int(idx[-1]))
                edges.append(np.column_stack([idx[:-1], idx[1:]]))
        P = np.vstack(pts) if pts else np.zeros((0, 2))
        own = np.concatenate(owner) if owner else np.zeros(0, int)
        E = np.vstack(edges).astype(np.int64) if edges else np.zeros((0, 2), np.int64)
        if len(P):   # the cross links, in (a, b) order (a < b)
            pairs = cKDTree(P).query_pairs(self.div.merge_dist, output_type="ndarray")
            pairs = pairs[own[pairs[:, 0]] != own[pairs[:, 1]]]
            if len(pairs):
                pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
                E = np.vstack([E, pairs.astype(np.int64)])
        W = np.hypot(*(P[E[:, 0]] - P[E[:, 1]]).T) if len(E) else np.zeros(0)
        self._cache[key] = (P, E, W)
        return P, E, W

    def merged_graph(self) -> tuple[nx.Graph, np.ndarray]:
        """:meth:`merged_arrays` as a networkx graph (nodes are indices into the point array)."""
        key = ("graph",)
        if key in self._cache:
            return self._cache[key]
        P, E, W = self.merged_arrays()
        g = nx.Graph()
        g.add_weighted_edges_from((int(a), int(b), float(w)) for (a, b), w in zip(E, W))
        self._cache[key] = (g, P)
        return g, P

    def global_splices(self) -> list[np.ndarray]:
        """Terminal-to-terminal paths of the merged graph (7.2.3), smoothed, in the world."""
        key = ("splices",)
        if key in self._cache:
            return self._cache[key]
        g, P = self.merged_graph()
        terms = self.global_terminals()
        out = []
        if len(P) and len(terms) >= 2:
            tree = cKDTree(P)
            tidx = [int(tree.query(t)[1]) for t in terms]
            path_to = _path_finder(g, len(P), tidx)
            for a, b in itertools.combinations(range(len(tidx)), 2):
                path = path_to(a, b)
                if path is None:
                    continue
                if len(path) < 2:
                    continue
                pl = smooth_polyline(P[path], self.params.skeleton.spacing, self.params.skeleton.smooth)
                if len(pl) >= 3:
                    out.append(pl)
        if not out:
            out = [s for s in self._skeleton_splices() if len(s) >= 3]
        self._cache[key] = out
        return out

    def _skeleton_splices(self) -> list[np.ndarray]:
        """Every skeleton's own leaf-to-leaf splices in the world (the fallback when the merged
        graph gives none)."""
        return [np.asarray(s[2], float) for sid in sorted(self.skeletons)
                if (geom := self.world_geometry(sid)) is not None for s in geom.splices]

    def local_splices(self, center, radius: float, dedupe: float) -> list[np.ndarray]:
        """The splices of the neighbourhood of ``center`` (8.10.2's neighbourhood rule, for the
        filter's every node): the terminal-to-terminal paths of the merged graph cut to the points
        within ``radius``. The window's own terminals are the map's terminals inside it and the
        places where the graph leaves it (boundary points within ``terminal_merge`` of each other
        are one); the paths between them run on the window's points only (scipy Dijkstra), are
        smoothed as the global splices are, and crops that coincide (``dedupe_dist`` of 8.10.2)
        are kept once. Their number is set by the junctions near the robot, not by the size of
        the map: :meth:`global_splices` enumerates every pair of the map's terminals."""
        c = np.asarray(center, float)[:2]
        key = ("local", float(c[0]), float(c[1]), float(radius), float(dedupe))
        if key in self._cache:
            return self._cache[key]
        P, E, W = self.merged_arrays()
        out: list[np.ndarray] = []
        if len(P):
            out = self._window_paths(P, E, W, c, radius, dedupe)
        if not out:
            from .localize import crop_splice
            out = [cs for cs in (crop_splice(s, c, radius) for s in self._skeleton_splices())
                   if cs is not None and len(cs) >= 3]
        self._cache[key] = out
        return out

    def _window_paths(self, P: np.ndarray, E: np.ndarray, W: np.ndarray, c: np.ndarray, radius: float, dedupe: float) -> list[np.ndarray]:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra
        from .localize import _same
        inside = np.hypot(P[:, 0] - c[0], P[:, 1] - c[1]) <= radius
        n = int(inside.sum())
        if n < 3:
            return []
        glob = np.flatnonzero(inside)
        local = np.full(len(P), -1, np.int64)
        local[glob] = np.arange(n)
        ea, eb = E[:, 0], E[:, 1]
        both = inside[ea] & inside[eb]
        leaving = inside[ea] != inside[eb]
        Ew, first = np.unique(np.sort(E[both], axis=1), axis=0, return_index=True)   # csgraph sums repeats
        w = np.maximum(W[both][first], 1e-12)      # csgraph drops explicit zeros
        adj = coo_matrix((w, (local[Ew[:, 0]], local[Ew[:, 1]])), shape=(n, n)).tocsr()
        # the window's terminals: the map's terminals inside it (at their closest window point),
        # then the boundary crossings
        ends = [int(glob[np.argmin(np.hypot(*(P[glob] - t).T))]) for t in self.global_terminals()
                if np.hypot(*(t - c)) <= radius]
        cross = np.unique(np.where(inside[ea], ea, eb)[leaving])
        cross = cross[np.argsort(-np.hypot(*(P[cross] - c).T), kind="stable")]   # outermost first
        for i in cross:
            i = int(i)
            if all(np.hypot(*(P[i] - P[j])) >= self.params.terminal_merge for j in ends):
                ends.append(i)
        ends = list(dict.fromkeys(ends))
        if len(ends) < 2:
            return []
        src = local[np.asarray(ends)]
        _, pred = dijkstra(adj, directed=False, indices=src, return_predecessors=True)
        out: list[np.ndarray] = []
        sk = self.params.skeleton
        for a, b in itertools.combinations(range(len(ends)), 2):
            v, path = int(src[b]), []
            while v >= 0 and v != src[a]:
                path.append(v)
                v = int(pred[a, v])
            if v < 0 or len(path) < 1:
                continue
            path.append(int(src[a]))
            pl = smooth_polyline(P[glob[path[::-1]]], sk.spacing, sk.smooth)
            if len(pl) < 3 or any(_same(pl, o, dedupe) for o in out):
                continue
            out.append(pl)
        return out

    # ------------------------------------------------------------------ adding poses (7.2.3)

    def junctions(self) -> list[dict]:
        """One junction per branch point the map believes in: branch points closer than
        ``junction_cluster`` are one junction (an X's two children share one). Cached with the
        world geometry (copies, since callers may extend the records)."""
        key = ("junctions",)
        if key not in self._cache:
            self._cache[key] = self._junctions()
        return [dict(j, xy=list(j["xy"]), children=list(j["children"])) for j in self._cache[key]]

    def _junctions(self) -> list[dict]:
        """Branch points (children's and those inside a skeleton's tree) clustered into
        junctions: two are one junction when closer than ``junction_cluster`` or when the pipe's
        largest discs centred on them overlap (a crossing of wide arms whose medial axis splits
        into two branch points, an X junction of 0.5 m pipes: 0.4–0.6 m apart; session 14)."""
        out = []
        radii: dict = {}

        def radius(xy) -> float:           # each branch point's disc once
            key = (float(xy[0]), float(xy[1]))
            if key not in radii:
                radii[key] = self._inscribed_radius(key)
            return radii[key]

        for sid in sorted(self.skeletons):
            s = self.skeletons[sid]
            if s.parent is None:
                continue
            xy = self.world_frame(sid)[:2]
            for j in out:
                if self._same_junction(j, xy, radius):
                    j["children"].append(sid)
                    break
            else:
                out.append({"xy": [float(xy[0]), float(xy[1])], "parent": s.parent, "child": sid, "children": [sid]})
        # junctions inside one skeleton's tree (7.2.1: a skeleton keeps the whole tree)
        for sid in sorted(self.skeletons):
            g = self.world_geometry(sid)
            if g is None:
                continue
            for xy in g.junction_points(self.params.min_arm):
                if any(self._same_junction(j, xy, radius) for j in out):
                    continue
                out.append({"xy": [float(xy[0]), float(xy[1])], "parent": sid, "child": sid, "children": [],
                            "internal": True})
        return out

    def _same_junction(self, j: dict, xy, radius) -> bool:
        d = float(np.hypot(*(np.asarray(j["xy"]) - np.asarray(xy, float))))
        return d < self.params.junction_cluster or d < radius(j["xy"]) + radius(xy)

    def _inscribed_radius(self, xy) -> float:
        """Distance from ``xy`` to the edge of the mapped pipe (the skeletons' polygons that
        contain it; 0 outside them): the radius of the largest disc of pipe centred there."""
        from shapely.geometry import Point
        p, r = Point(float(xy[0]), float(xy[1])), 0.0
        for sid in self.skeletons:
            g = self.world_geometry(sid)
            if g is not None and g.polygon is not None and g.polygon.contains(p):
                r = max(r, float(g.polygon.boundary.distance(p)))
        return r

    def to_map_dict(self, hypotheses: dict | None = None) -> dict:
        sk = []
        for sid in sorted(self.skeletons):
            s = self.skeletons[sid]
            g = self.world_geometry(sid)
            bp = None
            if s.parent is not None:
                bp = [round(float(v), 6) for v in self.world_frame(sid)]
            sk.append({"id": sid, "parent": s.parent, "branch_point": bp,
                       "polylines": [] if g is None else [np.round(p, 6).tolist() for p in g.polylines],
                       "members": [int(k) for k in s.members]})
        return {"frame": "world", "skeletons": sk, "junctions": self.junctions(), "hypotheses": hypotheses or {}}

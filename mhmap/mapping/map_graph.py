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


class MapGraph:
    """Reading a skeleton map as one network (see the module docstring)."""

    def global_terminals(self) -> np.ndarray:
        key = ("terminals",)
        if key in self._cache:
            return self._cache[key]
        pts, ids = self.skeleton_points()
        out = []
        for sid in sorted(self.skeletons):
            g = self.world_geometry(sid)
            if g is None:
                continue
            others = pts[ids != sid]
            tree = cKDTree(others) if len(others) else None
            for t in g.terminals:
                if tree is not None and tree.query(t)[0] <= self.params.terminal_contained:
                    continue
                if any(np.hypot(*(t - q)) < self.params.terminal_merge for q in out):
                    continue
                out.append(np.asarray(t, float))
        res = np.array(out).reshape(-1, 2)
        self._cache[key] = res
        return res

    def merged_graph(self) -> tuple[nx.Graph, np.ndarray]:
        """All skeleton trees in the world joined by edges between points of different
        skeletons closer than the merge distance (0.2, 7.2.3). Nodes are indices into the
        returned point array."""
        key = ("graph",)
        if key in self._cache:
            return self._cache[key]
        pts, owner, g = [], [], nx.Graph()
        for sid in sorted(self.skeletons):
            geom = self.world_geometry(sid)
            if geom is None:
                continue
            key_index = {}
            for i, j, pl in geom.edges:
                idx = []
                for n, p in enumerate(pl):
                    kn = i if n == 0 else j if n == len(pl) - 1 else None
                    if kn is not None and kn in key_index:
                        idx.append(key_index[kn])
                        continue
                    pts.append(p)
                    owner.append(sid)
                    idx.append(len(pts) - 1)
                    if kn is not None:
                        key_index[kn] = idx[-1]
                for a, b in zip(idx, idx[1:]):
                    g.add_edge(a, b, weight=float(np.hypot(*(pts[a] - pts[b]))))
        P = np.array(pts).reshape(-1, 2)
        own = np.array(owner)
        if len(P):
            for a, b in cKDTree(P).query_pairs(self.div.merge_dist):
                if own[a] != own[b]:
                    g.add_edge(a, b, weight=float(np.hypot(*(P[a] - P[b]))))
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
            for sid in sorted(self.skeletons):
                geom = self.world_geometry(sid)
                if geom is not None:
                    out.extend(s[2] for s in geom.splices if len(s[2]) >= 3)
        self._cache[key] = out
        return out

    # ------------------------------------------------------------------ adding poses (7.2.3)

    def junctions(self) -> list[dict]:
        """One junction per branch point the map believes in: branch points closer than
        ``junction_cluster`` are one junction (an X's two children share one)."""
        out = []
        for sid in sorted(self.skeletons):
            s = self.skeletons[sid]
            if s.parent is None:
                continue
            xy = self.world_frame(sid)[:2]
            for j in out:
                if np.hypot(*(np.asarray(j["xy"]) - xy)) < self.params.junction_cluster:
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
                if any(np.hypot(*(np.asarray(j["xy"]) - xy)) < self.params.junction_cluster for j in out):
                    continue
                out.append({"xy": [float(xy[0]), float(xy[1])], "parent": sid, "child": sid, "children": [],
                            "internal": True})
        return out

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

"""Skeleton maps of chapter 7 (sections 7.2.1–7.2.3) and their merging (section 8.12).

Representation (chosen so the particle filter of 8.14–8.16 can hold many cheap copies):

* Every skeleton has a **local frame**. The root's local frame is the world; a child's local
  frame is its **branch point** b_i = (x, y, θ) (eq. 8.6) expressed in its parent's frame: the
  origin on the parent skeleton, θ the parent's tangent there (7.2.1).
* A node's pose is stored in the frame of its *owner* skeleton (the skeleton it was first added
  to). Member hulls and skeleton geometry are stored in the local frame too.
* So moving a branch point is a transform, not a recomputation: :meth:`SkeletonMap.with_branch`
  replaces one small pose, and the child's geometry, its members' poses and all its
  descendants follow. Node data (curves, hulls) and skeleton geometry are immutable and shared
  between copies; :meth:`SkeletonMap.copy` copies only dictionaries of small records.

Operations: adding a pose with the point-soup divergence test and the membership rule (7.2.1 / 7.2.3),
regeneration of skeletons (Algorithm 13) and merging of skeletons (8.12: a child contained in its
parent, and two siblings that are the same arm). Reading the map as one network — global
terminals and splices, the merged graph, junctions, map.json — is :mod:`mhmap.mapping.map_graph`.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, replace
from typing import Iterable

import numpy as np
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from ..config import DivergenceConfig, ICPConfig, SkeletonMapConfig
from ..geometry.poses import compose, relative, transform_points, wrap_angle
from ..geometry.runs import leading_run
from .divergence import CONTAINED, DIVERGING, EXTENDING, point_soup_divergence
from .map_caches import MapCaches, new_shared
from .kernels import min_distance
from .map_graph import MapGraph
from .skeleton import SkeletonGeometry, as_polygon, polyline_length, transform_polygon

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class NodeData:
    """What the map keeps of a node: its spatial curve and alpha hull in the node's GPAC frame."""
    node: int
    curve: np.ndarray        # (n, 2)
    hull: Polygon


BRANCH_HOST_TOL = 0.1      # [m] splices passing this close to a branch point carry it (the longest is its host)


def _dist(p, q) -> float:
    return float(math.hypot(p[0] - q[0], p[1] - q[1]))


def _through(polys: list, xy) -> int:
    """Index of the longest polyline passing within ``BRANCH_HOST_TOL`` of the nearest one to ``xy``."""
    d = [float(min_distance(np.ascontiguousarray(p), float(xy[0]), float(xy[1]))) for p in polys]
    near = [i for i, di in enumerate(d) if di <= min(d) + BRANCH_HOST_TOL]
    return max(near, key=lambda i: polyline_length(polys[i]))


@dataclass(frozen=True)
class Skeleton:
    id: int
    parent: int | None
    frame: np.ndarray                    # pose of the local frame in the parent's frame (root: world)
    members: tuple = ()
    geometry: SkeletonGeometry | None = None   # in the local frame
    host: tuple | None = None            # the two ends (parent frame) of the parent splice the branch point slides on (8.15)


class SkeletonMap(MapGraph, MapCaches):
    """A set of skeletons with parent/child branch points and members (7.2.1)."""

    def __init__(self, div: DivergenceConfig = DivergenceConfig(), icp: ICPConfig = ICPConfig(),
                 params: SkeletonMapConfig = SkeletonMapConfig()):
        self.div = div
        self.icp = icp
        self.params = params
        self.skeletons: dict[int, Skeleton] = {}
        self.nodes: dict[int, NodeData] = {}
        self.owner: dict[int, tuple[int, np.ndarray]] = {}   # node -> (skeleton id, pose in its frame)
        self.next_id = 0
        # world-geometry caches (world geometry, point soup, terminals, merged graph, splices):
        # they depend on the skeletons' geometry, frames and parents only — not on members or
        # node poses — so membership changes keep them and a copy starts with them
        self._cache: dict = {}
        # placed member hulls and generated geometry, keyed by exact inputs; shared by copies
        self._shared: dict = new_shared()

    # ------------------------------------------------------------------ copying / frames
    def copy(self) -> "SkeletonMap":
        m = SkeletonMap.__new__(SkeletonMap)
        m.div, m.icp, m.params = self.div, self.icp, self.params
        m.skeletons = dict(self.skeletons)
        m.nodes = dict(self.nodes)
        m.owner = dict(self.owner)
        m.next_id = self.next_id
        m._cache = dict(self._cache)
        m._shared = self._shared
        return m

    def __getstate__(self):
        d = dict(self.__dict__)
        d["_cache"] = {}
        d["_shared"] = new_shared()
        return d

    def __setstate__(self, d):
        d["_shared"] = {**new_shared(), **d.get("_shared", {})}   # older pickles lack the newer caches
        self.__dict__.update(d)

    def _invalidate(self):
        """Drop the world-geometry caches (after a change of geometry, frames or parents)."""
        self._cache = {}

    def world_frame(self, sid: int) -> np.ndarray:
        s = self.skeletons[sid]
        if s.parent is None:
            return np.asarray(s.frame, float)
        return compose(self.world_frame(s.parent), s.frame)

    def children(self, sid: int) -> list[int]:
        return sorted(k for k, s in self.skeletons.items() if s.parent == sid)

    def ancestors(self, sid: int) -> list[int]:
        out = []
        p = self.skeletons[sid].parent
        while p is not None:
            out.append(p)
            p = self.skeletons[p].parent
        return out

    def node_pose(self, k: int) -> np.ndarray:
        sid, lp = self.owner[k]
        return compose(self.world_frame(sid), lp)

    def set_node_pose(self, k: int, world_pose) -> None:
        sid, _ = self.owner[k]
        self.owner[k] = (sid, relative(self.world_frame(sid), np.asarray(world_pose, float)))

    @property
    def node_ids(self) -> list[int]:
        return sorted(self.owner)

    def with_branch(self, sid: int, frame) -> "SkeletonMap":
        """A copy with skeleton ``sid``'s branch point (frame in its parent) replaced; the child
        geometry, its members and its descendants move with it."""
        m = self.copy()
        m.skeletons[sid] = replace(m.skeletons[sid], frame=np.asarray(frame, float))
        m._invalidate()
        return m

    def branch_host(self, sid: int) -> np.ndarray:
        """The parent's splice (parent frame) that skeleton ``sid``'s branch point slides on, the
        u-space of the branch grid (8.15): the one recorded by :meth:`fix_branch_host` (found
        again by its two ends as the parent grows, and oriented from the first), else the
        longest of the parent's splices passing within ``BRANCH_HOST_TOL`` of the branch point.
        The parent's longest splice, used before, need not pass the branch point at all: a
        branch made where the parent turns into another of its arms slid onto that splice and
        the child, with its node, jumped 0.5 m (session 14, experiments/results/map_accuracy.md)."""
        s = self.skeletons[sid]
        if s.parent is None:
            raise ValueError(f"skeleton {sid} is the root and has no branch point")
        g = self.skeletons[s.parent].geometry
        if g is None or not g.splices:
            raise ValueError(f"parent skeleton {s.parent} has no splice")
        polys = [np.asarray(p[2], float) for p in g.splices]
        if s.host is None:
            return polys[_through(polys, s.frame[:2])]
        a, b = np.asarray(s.host[:2]), np.asarray(s.host[2:])
        ends = [min(_dist(p[0], a) + _dist(p[-1], b), _dist(p[0], b) + _dist(p[-1], a)) for p in polys]
        host = polys[int(np.argmin(ends))]
        return host if _dist(host[0], a) <= _dist(host[-1], a) else host[::-1]

    def fix_branch_host(self, sid: int) -> None:
        """Record the splice :meth:`branch_host` chooses now (where the branch was made) by its
        two ends, so the grid's bins keep their places on later scorings."""
        host = self.branch_host(sid)
        self.skeletons[sid] = replace(self.skeletons[sid], host=(*map(float, host[0]), *map(float, host[-1])))

    def branch_on_parent(self, sid: int, arc: float, host: np.ndarray | None = None) -> np.ndarray:
        """The frame (in the parent's frame) at arc length ``arc`` along the branch's host splice
        (:meth:`branch_host`), with the child's current heading: the grid of branch locations of
        8.15 slides a branch along its parent with this. The heading is kept (a translation, not
        a rotation): the splice tangent near a junction bends towards the branch, and taking it
        as the frame's θ rotated the whole child about its branch point (Y_junction seed 3, node
        32: the branch frame's θ 0.70 rad became 0.00–0.63 rad across the 11 bins, the node
        moved 0.72 m). ``host``: :meth:`branch_host`'s splice when the caller has it already."""
        s = self.skeletons[sid]
        host = self.branch_host(sid) if host is None else host
        d = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(host, axis=0).T))])
        a = float(np.clip(arc, 0.0, d[-1]))
        x, y = np.interp(a, d, host[:, 0]), np.interp(a, d, host[:, 1])
        return np.array([x, y, float(s.frame[2])])

    # ------------------------------------------------------------------ world geometry
    def world_geometry(self, sid: int) -> SkeletonGeometry | None:
        key = ("geom", sid)
        if key not in self._cache:
            g = self.skeletons[sid].geometry
            self._cache[key] = None if g is None else self._transformed(g, self.world_frame(sid))
        return self._cache[key]

    def world_curve(self, k: int, pose=None) -> np.ndarray:
        return transform_points(self.node_pose(k) if pose is None else pose, self.nodes[k].curve)

    def world_hull(self, k: int) -> Polygon:
        return transform_polygon(self.node_pose(k), self.nodes[k].hull)

    def skeleton_points(self) -> tuple[np.ndarray, np.ndarray]:
        """All skeleton points in the world and the skeleton id of each."""
        key = ("soup",)
        if key not in self._cache:
            pts, ids = [], []
            for sid in sorted(self.skeletons):
                g = self.world_geometry(sid)
                if g is None:
                    continue
                p = g.points()
                pts.append(p)
                ids.append(np.full(len(p), sid))
            self._cache[key] = (np.vstack(pts), np.concatenate(ids)) if pts else (np.zeros((0, 2)), np.zeros(0, int))
        return self._cache[key]

    # ------------------------------------------------------------------ generation (Algorithm 13)
    def regenerate(self, sids: Iterable[int] | None = None) -> None:
        """Rebuild the geometry of skeletons ``sids`` (default all) from their members' hulls
        placed in each skeleton's local frame (Algorithm 13 + Algorithm 9)."""
        sids = sorted(self.skeletons) if sids is None else sorted(set(sids))
        for sid in sids:
            s = self.skeletons[sid]
            if not s.members:
                continue
            wf = self.world_frame(sid)
            rels = [relative(wf, self.node_pose(k)) for k in s.members]
            self.skeletons[sid] = replace(s, geometry=self._generated(s.members, rels))
        self._invalidate()

    # ------------------------------------------------------------------ global terminals / splices (7.2.3)
    def classify(self, curve_world: np.ndarray):
        """Point-soup divergence of a world curve against all skeletons (7.2.3)."""
        skels = []
        sids = []
        for sid in sorted(self.skeletons):
            g = self.world_geometry(sid)
            if g is not None and g.edges:
                skels.append(g.polylines)
                sids.append(sid)
        if not skels:
            return None, sids
        return point_soup_divergence(curve_world, skels, terminals=self.global_terminals(), cfg=self.div), sids

    def overlapped_skeletons(self, curve_world: np.ndarray) -> list[int]:
        pts, ids = self.skeleton_points()
        if not len(pts):
            return []
        d, i = cKDTree(curve_world).query(pts)
        return sorted(set(ids[d <= self.params.member_dist].tolist()))

    def most_junior(self, sids: list[int]) -> list[int]:
        """Of overlapped skeletons, those that are no ancestor of another one (7.2.3)."""
        s = set(sids)
        anc = set()
        for sid in s:
            anc.update(self.ancestors(sid))
        return sorted(s - anc)

    def _far_run(self, div, tip: str, spacing: float) -> float:
        """Length of the far (> DIV_DIST) run at the diverging ``tip`` of the curve [m]."""
        return leading_run(div.far if tip == "start" else div.far[::-1]) * spacing

    def add_pose(self, k: int, world_pose, curve: np.ndarray, hull, *, regenerate: bool = True,
                 force_member: bool = False) -> dict:
        """Add node ``k`` at ``world_pose`` (its GPAC frame in the world) with its spatial curve
        and hull in its GPAC frame. Returns {'kind', 'skeletons', 'new'}.

        First pose: the root skeleton. Otherwise the point-soup divergence test (7.2.3): a
        diverging curve starts a new child skeleton whose branch point is on the skeleton the
        curve leaves; else the pose joins the most junior overlapped skeletons.
        ``force_member``: skip the divergence test and make the pose a member of the most junior
        overlapped skeletons (the no-branch alternative of 8.16); 'kind' is then 'forced'."""
        curve = np.asarray(curve, float)
        self.nodes[k] = NodeData(k, curve, as_polygon(hull))
        world_pose = np.asarray(world_pose, float)
        if force_member and self.skeletons:
            cw = transform_points(world_pose, curve)
            targets = self._join(k, world_pose, self.overlapped_skeletons(cw))
            if regenerate:
                self.regenerate(targets)
            return {"kind": "forced", "skeletons": targets, "new": None}
        if not self.skeletons:
            sid = self._new_skeleton(None, np.zeros(3), (k,))
            self.owner[k] = (sid, world_pose.copy())
            if regenerate:
                self.regenerate([sid])
            return {"kind": "root", "skeletons": [sid], "new": sid}
        cw = transform_points(world_pose, curve)
        div, sids = self.classify(cw)
        kind = CONTAINED if div is None else div.kind
        if kind == DIVERGING:
            spacing = polyline_length(cw) / max(len(cw) - 1, 1)
            pts = [p for p in div.points if self._far_run(div, p.tip, spacing) >= self.params.min_diverge_len
                   and self._leaves_at_angle(cw, p, sids)]
            if pts:
                dp = pts[0]
                parent = sids[dp.skeleton]
                frame_w = self._frame_on(parent, dp.xy)
                frame = relative(self.world_frame(parent), frame_w)
                sid = self._new_skeleton(parent, frame, (k,))
                self.owner[k] = (sid, relative(frame_w, world_pose))
                if regenerate:
                    self.regenerate([sid])
                log.debug("node %d diverges from skeleton %d: new skeleton %d at %s", k, parent, sid, np.round(frame_w, 2))
                return {"kind": DIVERGING, "skeletons": [sid], "new": sid}
            kind = EXTENDING if div.extending_tips else CONTAINED
        targets = self._join(k, world_pose, self.overlapped_skeletons(cw))
        if regenerate:
            self.regenerate(targets)
        return {"kind": kind, "skeletons": targets, "new": None}

    def _join(self, k: int, world_pose, over) -> list:
        """Membership rule (7.2.3): node k joins the most junior of the overlapped skeletons
        ``over`` (the newest skeleton if none) and is owned by the last of them."""
        if not over:
            over = [max(self.skeletons)]
        targets = self.most_junior(over)
        for sid in targets:
            s = self.skeletons[sid]
            self.skeletons[sid] = replace(s, members=tuple(sorted(set(s.members) | {k})))
        own = targets[-1]
        self.owner[k] = (own, relative(self.world_frame(own), np.asarray(world_pose, float)))
        return targets

    def _leaves_at_angle(self, cw: np.ndarray, dp, sids) -> bool:
        """The diverging part leaves the skeleton at more than DIV_ANG (7.1): a curve running
        parallel to a skeleton at an offset (a pose error) is no branch."""
        tip = cw[0] if dp.tip == "start" else cw[-1]
        v = tip - cw[dp.curve_index]
        if np.hypot(*v) < 1e-9:
            return False
        th = self._frame_on(sids[dp.skeleton], dp.xy)[2]
        d = abs(float(wrap_angle(math.atan2(v[1], v[0]) - th)))
        d = min(d, math.pi - d)
        return d > self.div.div_ang

    def _new_skeleton(self, parent, frame, members) -> int:
        sid = self.next_id
        self.next_id += 1
        self.skeletons[sid] = Skeleton(sid, parent, np.asarray(frame, float), tuple(members), None)
        self._invalidate()
        return sid

    def _frame_on(self, sid: int, xy) -> np.ndarray:
        """World pose on skeleton ``sid`` at its point closest to ``xy``, θ along its polyline."""
        g = self.world_geometry(sid)
        best = None
        for _, _, pl in g.edges:
            if len(pl) < 2:
                continue
            d = np.hypot(*(pl - np.asarray(xy)[:2]).T)
            i = int(np.argmin(d))
            if best is None or d[i] < best[0]:
                a, b = max(i - 1, 0), min(i + 1, len(pl) - 1)
                v = pl[b] - pl[a]
                best = (d[i], np.array([pl[i, 0], pl[i, 1], math.atan2(v[1], v[0])]))
        if best is None:
            return np.array([*np.asarray(xy)[:2], 0.0])
        return best[1]

    # ------------------------------------------------------------------ merging (8.12)
    def _reparent_members(self, src: int, dst: int) -> None:
        for k, (sid, lp) in list(self.owner.items()):
            if sid == src:
                self.owner[k] = (dst, relative(self.world_frame(dst), compose(self.world_frame(src), lp)))
        for cid in self.children(src):
            c = self.skeletons[cid]
            wf = self.world_frame(cid)
            self.skeletons[cid] = replace(c, parent=dst, frame=relative(self.world_frame(dst), wf), host=None)
        d, s = self.skeletons[dst], self.skeletons[src]
        self.skeletons[dst] = replace(d, members=tuple(sorted(set(d.members) | set(s.members))))
        del self.skeletons[src]
        self._invalidate()

    def _near_fraction(self, pts: np.ndarray, other: np.ndarray, dist: float) -> float:
        if not len(pts) or not len(other):
            return 0.0
        d, _ = cKDTree(other).query(pts)
        return float(np.mean(d <= dist))

    def merge_skeletons(self) -> list[tuple[int, int]]:
        """Section 8.12: merge a child contained in its parent into it (parent–child
        comparison), and two children of one parent that are the same arm (sibling
        comparison). Returns the (merged, into) pairs."""
        merged = []
        changed = True
        while changed:
            changed = False
            for sid in sorted(self.skeletons):
                s = self.skeletons[sid]
                if s.parent is None or self.world_geometry(sid) is None:
                    continue
                pg = self.world_geometry(s.parent)
                if pg is None:
                    continue
                cp, pp = self.world_geometry(sid).points(), pg.points()
                if self._near_fraction(cp, pp, self.div.div_dist) >= self.params.contained_frac:
                    into = s.parent
                    self._reparent_members(sid, into)
                    self.regenerate([into])
                    merged.append((sid, into))
                    changed = True
                    break
                for oid in self.children(s.parent):
                    if oid >= sid or self.world_geometry(oid) is None:
                        continue
                    op = self.world_geometry(oid).points()
                    a = cp[cKDTree(pp).query(cp)[0] > self.div.div_dist]
                    b = op[cKDTree(pp).query(op)[0] > self.div.div_dist]
                    if len(a) < 3 or len(b) < 3:
                        continue
                    f = max(self._near_fraction(a, b, self.div.div_dist), self._near_fraction(b, a, self.div.div_dist))
                    if f >= self.params.sibling_frac:
                        self._reparent_members(sid, oid)
                        self.regenerate([oid])
                        merged.append((sid, oid))
                        changed = True
                        break
                if changed:
                    break
        return merged

    # ------------------------------------------------------------------ output

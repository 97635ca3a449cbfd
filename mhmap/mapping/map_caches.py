"""The skeleton map's exact caches (issue 17): placed member hulls, hull-union prefixes and world
geometry, kept by their exact inputs in a dict that copies of a map share (``_shared``), so the
work of a node is the work its new member brings, not a rebuild of the map. A mixin of
:class:`mhmap.mapping.skeleton_map.SkeletonMap`; nothing here changes a result."""
from __future__ import annotations

import hashlib

import numpy as np
from shapely.geometry import Polygon

from ..geometry.poses import transform_points
from .bounded_cache import bounded_put
from .skeleton import (MemberCurve, SkeletonError, SkeletonGeometry, align_to_curves, as_polygon, closed_shape,
                       skeleton_of_shape, transform_polygon)

PLACED_CACHE = 8192      # placed hulls and placed curves kept, each (per family of map copies)
GEOMETRY_CACHE = 256     # generated skeleton geometries kept
UNION_CACHE = 1024       # member-hull union prefixes kept


def new_shared() -> dict:
    """The empty shared caches of a family of map copies."""
    return {"hulls": {}, "curves": {}, "aligned": {}, "geometry": {}, "unions": {}, "world": {}}


class MapCaches:
    """Cached placement, union and transform of :class:`~mhmap.mapping.skeleton_map.SkeletonMap`."""

    def _generated(self, members, rels) -> SkeletonGeometry:
        """Algorithm 9 on the members' hulls placed at ``rels`` (their poses in the skeleton's
        frame), kept by the exact members, poses and skeleton parameters."""
        key = (self.params.skeleton, tuple((k, r.tobytes()) for k, r in zip(members, rels)))
        src = tuple(self.nodes[k].hull for k in members)
        hit = self._shared["geometry"].get(key)
        if hit is not None and all(a is b for a, b in zip(hit[0], src)):
            return hit[1]
        u = self._member_union(members, rels)
        geom = skeleton_of_shape(closed_shape(u, self.params.skeleton.closing), self.params.skeleton, splices=False)
        geom = align_to_curves(geom, [self._placed_curve(k, r) for k, r in zip(members, rels)], self.params.skeleton,
                               self._shared["aligned"])
        bounded_put(self._shared["geometry"], key, (src, geom), GEOMETRY_CACHE)
        return geom

    def _transformed(self, g: SkeletonGeometry, frame: np.ndarray) -> SkeletonGeometry:
        """``g.transformed(frame)``, kept by the geometry object and the exact frame: after a node
        only the regenerated skeletons (and moved frames) are transformed again, not the map."""
        cache = self._shared["world"]
        key = (id(g), frame.tobytes())
        hit = cache.get(key)
        if hit is not None and hit[0] is g:
            return hit[1]
        w = g.transformed(frame)
        bounded_put(cache, key, (g, w), GEOMETRY_CACHE)
        return w

    def _member_union(self, members, rels):
        """The union of the members' placed hulls as a left fold in member order (one hull at a
        time: U_j = U_{j−1} ∪ h_j, the same set as one unary union), each prefix kept by a chained
        digest of its (node, pose) items: a skeleton that gains a member pays one union with the
        previous prefix instead of a union of all its hulls (issue 17: 2 ms against 160 ms at 200
        members). The result does not depend on what is cached."""
        digests, d = [], b""
        for k, r in zip(members, rels):
            d = hashlib.blake2b(d + int(k).to_bytes(8, "little", signed=True) + r.tobytes(), digest_size=16).digest()
            digests.append(d)
        cache = self._shared["unions"]
        j, u = len(members), None
        while j > 0:
            hit = cache.get(digests[j - 1])
            if hit is not None:
                u = hit
                break
            j -= 1
        for i in range(j, len(members)):
            h = as_polygon(self._placed_hull(members[i], rels[i]))
            if not h.is_empty and h.area > 0:
                u = h if u is None else u.union(h)
            if u is not None:
                bounded_put(cache, digests[i], u, UNION_CACHE)
        if u is None:
            raise SkeletonError("no non-empty hulls to build a skeleton from")
        return u

    def _placed_curve(self, k: int, rel: np.ndarray) -> MemberCurve:
        """Node ``k``'s spatial curve placed at ``rel``, with its tangents (the alignment reads
        every member's on each regeneration)."""
        return self._placed("curves", k, rel, self.nodes[k].curve,
                            lambda key, curve: MemberCurve.of(key, transform_points(rel, curve)))

    def _placed_hull(self, k: int, rel: np.ndarray) -> Polygon:
        """Node ``k``'s hull placed at ``rel`` (a skeleton regenerates from all its members every
        time one joins)."""
        return self._placed("hulls", k, rel, self.nodes[k].hull, lambda key, hull: transform_polygon(rel, hull))

    def _placed(self, cache: str, k: int, rel: np.ndarray, source, place):
        """``place((k, rel bytes), source)``: node ``k``'s ``source`` placed at ``rel`` (its pose in
        a skeleton's frame), kept in the shared ``cache`` by the exact pose and checked against
        the node's own object."""
        key = (k, rel.tobytes())
        hit = self._shared[cache].get(key)
        if hit is not None and hit[0] is source:
            return hit[1]
        placed = place(key, source)
        bounded_put(self._shared[cache], key, (source, placed), PLACED_CACHE)
        return placed

"""Branch-location grids of a map hypothesis (section 8.15), scored and chosen: a mixin of
:class:`mhmap.filter.mapper.ParticleFilterMapper` (it reads the mapper's particles, windows,
weights and configuration)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..config import ICPConfig
from ..geometry.curves import tangent_angles
from ..geometry.poses import compose, transform_points
from ..mapping import kernels as K
from ..mapping.icp import tangent_period
from ..mapping.skeleton import polyline_length
from ..mapping.skeleton_map import SkeletonMap
from .branches import make_grid_from_bins, windows
from .resampling import normalize_log_weights

if TYPE_CHECKING:
    from .mapper import Hypothesis


@dataclass(frozen=True)
class _BranchSite:
    """A child's branch grid, read once per scoring (:meth:`BranchScoring._site`)."""
    local: np.ndarray                 # the host splice in the parent's frame
    host: np.ndarray                  # the same in the world
    parent_frame: np.ndarray
    edges: np.ndarray | None          # the child's medial-axis edges stacked, in the child's frame
    tangents: np.ndarray = field(init=False)
    length: float = field(init=False)  # of the host splice: the grid's u-space

    def __post_init__(self):
        object.__setattr__(self, "tangents", tangent_angles(self.host))
        object.__setattr__(self, "length", polyline_length(self.host))

    def scores(self, frames: list, icp: ICPConfig) -> np.ndarray:
        """The 8.15 score of the child placed at each world frame (one numba call,
        :func:`mhmap.mapping.kernels.branch_scores`: only the host points near the placed child
        are matched, with the whole host's tangents — the late side arms of a 30 m parent
        compared the whole parent, mostly unmatched, bin after bin in Python)."""
        if self.edges is None or not frames:
            return np.zeros(len(frames))
        # cos and sin as transform_points takes them, so the placed points are its bits
        placements = np.array([[f[0], f[1], np.cos(f[2]), np.sin(f[2])] for f in frames], np.float64)
        return K.branch_scores(self.host, self.tangents, self.edges, placements, float(icp.match_dist),
                               float(icp.angle_gate), float(tangent_period(icp)))


class BranchScoring:
    """The 8.15 branch grids of :class:`~mhmap.filter.mapper.ParticleFilterMapper`."""

    def _parent_host(self, m: SkeletonMap, child: int) -> np.ndarray | None:
        """World polyline of the parent splice the child's branch point slides on (the u-space
        of the branch grid, :meth:`SkeletonMap.branch_host`)."""
        par = m.skeletons[child].parent
        g = m.skeletons[par].geometry
        if g is None or not g.splices:
            return None
        return transform_points(m.world_frame(par), m.branch_host(child))

    def _site(self, m: SkeletonMap, child: int) -> "_BranchSite | None":
        """What every bin of the child's grid reads, found once per scoring: the host splice
        (parent frame and world, its tangents and length), the parent's world frame and the
        child's medial-axis points in its own frame."""
        par = m.skeletons[child].parent
        g = m.skeletons[par].geometry
        if g is None or not g.splices:
            return None
        local = m.branch_host(child)
        parent_frame = m.world_frame(par)
        cg = m.skeletons[child].geometry
        edges = np.vstack([pl for _, _, pl in cg.edges]) if cg is not None and cg.edges else None
        return _BranchSite(local, transform_points(parent_frame, local), parent_frame, edges)

    def _bin_scores(self, h: Hypothesis, child: int, bins, site: "_BranchSite") -> np.ndarray:
        """Scores of the child's branch point at each of ``bins`` (cached per hypothesis and
        child until the child changes): the child's polylines with its branch point at the
        bin's arc, what m.with_branch(...)'s world geometry holds, without copying the map or
        moving the child's polygon and splices."""
        cache = h.bin_scores.setdefault(child, {})
        todo = sorted({int(b) for b in bins} - set(cache))
        frames = [compose(site.parent_frame, h.map.branch_on_parent(
            child, min(max(b * self.fcfg.branch_bin_width, 0.0), site.length), site.local)) for b in todo]
        for b, sc in zip(todo, site.scores(frames, self.cfg.mapping.icp)):
            cache[b] = float(sc)
        return np.array([cache[int(b)] for b in bins])

    def _grid(self, h: Hypothesis, child: int):
        idx = [i for i, p in enumerate(self.particles) if p.hyp == h.id and child in self.windows[i]]
        site = self._site(h.map, child)
        if not idx or site is None:
            return None, idx, site
        L = site.length
        max_bin = int(math.floor(L / self.fcfg.branch_bin_width + 1e-9))
        bins = windows([self.windows[i][child] for i in idx], self.fcfg.n_branch_bins, max_bin)
        g = make_grid_from_bins(child, h.map.skeletons[child].parent, bins, self.fcfg.branch_bin_width, L)
        before = len(h.bin_scores.get(child, {}))
        g.scores = self._bin_scores(h, child, g.unique, site)
        g.n_evaluations = len(h.bin_scores[child]) - before
        return g, idx, site

    def _chosen_bin(self, g, row: int, centre: int) -> int:
        """The bin a hypothesis moves its child to: the best slot of its most probable
        particle's window by overlap score (8.15) times a Gaussian prior (σ =
        FilterConfig.branch_prior_sigma) about that particle's own branch point ``centre``
        (the divergence point at its pose). Decision (not fixed by the text): the overlap score
        alone is nearly flat where the parent has been seen only up to the junction (T_side s0
        node 8: beliefs 0.080–0.098 over the window) and its argmax moved the branch — and the
        node with it — 0.45 m back along the parent; the prior keeps such a flat score from
        overriding the divergence point. With σ = 0.15 m a clear overlap peak still wins within
        about 2σ (0.3 m) of it; farther bins of the ±0.5 m window are effectively excluded."""
        sig = self.fcfg.branch_prior_sigma
        if sig <= 0:
            return g.best_bin(row)
        bins = g.bins[row]
        sc = g.row_scores()[row] * np.exp(-0.5 * ((bins - centre) * self.fcfg.branch_bin_width / sig) ** 2)
        return int(bins[int(np.argmax(sc))])

    def _score_branches(self, h: Hypothesis, children, record: dict) -> str | None:
        """(Re-)score the grids of ``children`` of ``h``; update particle branch factors and move
        each child to the best bin of the hypothesis' most probable particle. Returns a
        degeneracy reason or None."""
        w = normalize_log_weights(self.log_w)
        for child in children:
            if child not in h.map.skeletons:
                continue
            h.bin_scores.pop(child, None)
            g, idx, site = self._grid(h, child)
            if g is None:
                continue
            if g.scores.max() <= 0:
                return f"child skeleton {child} overlaps its parent at no branch location"
            lik = g.particle_likelihood()
            new = np.log(np.maximum(lik, 1e-12))
            for j, i in enumerate(idx):
                self.log_w[i] += new[j] - self.branch_factor[i].get(child, 0.0)
                self.branch_factor[i][child] = float(new[j])
            top = idx[int(np.argmax(w[idx]))]
            bb = self._chosen_bin(g, idx.index(top), self.windows[top][child])
            arc = min(bb * self.fcfg.branch_bin_width, site.length)
            h.map = h.map.with_branch(child, h.map.branch_on_parent(child, arc, site.local))
            h.members_seen[child] = len(h.map.skeletons[child].members)
            rec = g.to_record()
            rec.update(hyp=h.id, chosen_bin=int(bb), chosen_arc=float(arc), new_evaluations=g.n_evaluations)
            record.setdefault("branch_grids", []).append(rec)
        return None

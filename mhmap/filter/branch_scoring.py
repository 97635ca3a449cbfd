"""Branch-location grids of a map hypothesis (section 8.15), scored and chosen: a mixin of
:class:`mhmap.filter.mapper.ParticleFilterMapper` (it reads the mapper's particles, windows,
weights and configuration)."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..geometry.poses import compose, transform_points
from ..mapping.overlap import compare
from ..mapping.skeleton import polyline_length
from ..mapping.skeleton_map import SkeletonMap
from .branches import branch_score, make_grid_from_bins, window
from .resampling import normalize_log_weights

if TYPE_CHECKING:
    from .mapper import Hypothesis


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

    def _bin_score(self, h: Hypothesis, child: int, b: int, host: np.ndarray) -> float:
        cache = h.bin_scores.setdefault(child, {})
        if b in cache:
            return cache[b]
        m = h.map
        arc = min(max(b * self.fcfg.branch_bin_width, 0.0), polyline_length(host))
        # the child's polylines with its branch point at ``arc`` (what m.with_branch(...)'s world
        # geometry holds, without copying the map or moving the child's polygon and splices)
        g = m.skeletons[child].geometry
        score = 0.0
        if g is not None and g.edges:
            par = m.skeletons[child].parent
            frame = compose(m.world_frame(par), m.branch_on_parent(child, arc))
            pts = np.vstack([transform_points(frame, pl) for _, _, pl in g.edges])
            ov = compare(host, pts, (0.0, 0.0, 0.0), self.cfg.mapping.icp, self.cfg.mapping.divergence)
            score = branch_score(ov.n_matches, ov.overlap_mean, self.cfg.mapping.icp.match_dist)
        cache[b] = score
        return score

    def _grid(self, h: Hypothesis, child: int):
        idx = [i for i, p in enumerate(self.particles) if p.hyp == h.id and child in self.windows[i]]
        host = self._parent_host(h.map, child)
        if not idx or host is None:
            return None, idx
        L = polyline_length(host)
        max_bin = int(math.floor(L / self.fcfg.branch_bin_width + 1e-9))
        bins = np.stack([window(self.windows[i][child], self.fcfg.n_branch_bins, max_bin) for i in idx])
        g = make_grid_from_bins(child, h.map.skeletons[child].parent, bins, self.fcfg.branch_bin_width, L)
        before = len(h.bin_scores.get(child, {}))
        g.scores = np.array([self._bin_score(h, child, int(b), host) for b in g.unique])
        g.n_evaluations = len(h.bin_scores[child]) - before
        return g, idx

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
            g, idx = self._grid(h, child)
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
            host = self._parent_host(h.map, child)
            arc = min(bb * self.fcfg.branch_bin_width, polyline_length(host))
            h.map = h.map.with_branch(child, h.map.branch_on_parent(child, arc))
            h.members_seen[child] = len(h.map.skeletons[child].members)
            rec = g.to_record()
            rec.update(hyp=h.id, chosen_bin=int(bb), chosen_arc=float(arc), new_evaluations=g.n_evaluations)
            record.setdefault("branch_grids", []).append(rec)
        return None

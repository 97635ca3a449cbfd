"""ParticleFilterMapper: the multi-hypothesis mapper of sections 8.13–8.16.

State: a small set of map hypotheses (each a :class:`~mhmap.mapping.skeleton_map.SkeletonMap`,
cheap to copy), and N pose particles (8.14), each living in one map hypothesis and carrying,
for every branch of that map, its window of branch-location bins (8.15). Per node k:

1. Every particle is re-attached to the closest splice of its map (splices change as the
   skeletons regenerate), then moved, ICP-localized on its local splices, evaluated and weighted
   (:func:`mhmap.filter.particles.pose_update`; costly steps in parallel, identical for any n_jobs).
2. Each map hypothesis adds the node at one pose. By default (``FilterConfig.refine_motion``)
   it is the junction mapper's motion fit (Algorithm 11, full-pose ICP with the 8.6 prior)
   about that hypothesis' previous node pose ⊕ the motion estimate, and an in-place node keeps
   the previous pose; the hypothesis' particles move rigidly with it (measured in
   experiments/results/filter_table.md, round 3: topology 30 -> 33 of 35 runs). Without it,
   the weighted mean of its particles (``node_pose = 'mean'``; measured on T_side seed 0 with 40
   particles: ATE 0.11 m against 0.89 m for the single most probable particle, 'best').
   The 8.6 terms of steps 1–2 (the particles' motion bias and ICP prior, the motion and 8.10
   fit gates) are scaled by the node's own motion σ (:mod:`mhmap.mapping.motion_noise`).
3. A diverging node forks the hypothesis (8.16): *branch* (a new child skeleton, with a
   branch-location grid of ``n_branch_bins`` bins around each particle's branch point, scored
   once per distinct bin by the child-on-parent overlap, 8.15) and *no-branch* (the node
   localized on the existing arms by the 8.10 localization and made a member there). Both keep
   the particles (weights halved) until the next resampling brings the population back to N.
4. When a child skeleton gains members (a second observation of the junction) its distinct bins
   are re-scored; each particle's weight carries its window's branch likelihood; the child is
   placed at the best bin of the map's most probable particle.
5. Weights normalized; systematic resampling when ESS < ess_fraction·N (:mod:`.resampling`).
6. Decisions of :mod:`.decisions`: degenerate / improbable hypotheses dropped, never the last.
7. The population is recorded (:mod:`.population`).

The maximum-likelihood map (the hypothesis of highest weight share) is ``to_map_dict()``.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..config import MhmapConfig
from ..geometry.poses import compose, inverse, relative, transform_points
from ..mapping.divergence import DIVERGING
from ..mapping.localize import LocalizeParams, best, contained_fit, localize, motion_fit
from ..mapping.motion_noise import node_filter, node_params
from ..mapping.overlap import compare
from ..mapping.skeleton import SkeletonError, polyline_length
from ..mapping.skeleton_map import SkeletonMap, SkeletonMapParams, node_geometry
from . import decisions
from .branches import branch_score, make_grid_from_bins, window
from .particles import PoseParticle, motion_log_lik, pose_update, splice_distance, splice_utheta, to_curves
from .population import PopulationLog
from .resampling import effective_sample_size, normalize_log_weights, systematic_resample

log = logging.getLogger(__name__)


@dataclass
class Hypothesis:
    id: int
    map: SkeletonMap
    origin: str                               # root | branch | no-branch
    parent: int | None = None
    born: int = 0                             # node at which it was created
    bin_scores: dict = field(default_factory=dict)    # child sid -> {bin: score}
    members_seen: dict = field(default_factory=dict)  # child sid -> member count at last scoring
    splices: list = field(default_factory=list)


class ParticleFilterMapper:
    kind = "pf"

    def __init__(self, cfg: MhmapConfig = MhmapConfig(), rng: np.random.Generator | None = None,
                 map_params: SkeletonMapParams = SkeletonMapParams(), localize_params: LocalizeParams | None = None,
                 population_path=None):
        self.cfg = cfg
        self.fcfg = cfg.filter
        if self.fcfg.n_particles < 1:
            raise ValueError(f"filter.n_particles must be >= 1, got {self.fcfg.n_particles}")
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.entropy = int(self.rng.integers(0, 2 ** 63 - 1))
        self.map_params = map_params
        # the 8.10 gates and priors of the configuration (MhmapConfig.localize; its fits in
        # (x, y, θ) were measured in experiments/results/filter_table.md, round 3)
        self.loc_params = localize_params or cfg.localize
        self.origin = np.zeros(3)
        self.hyps: dict[int, Hypothesis] = {}
        self.next_hyp = 0
        self.particles: list[PoseParticle] = []
        self.windows: list[dict] = []            # per particle: child sid -> centre bin
        self.log_w = np.zeros(0)
        self.branch_factor: list[dict] = []      # per particle: child sid -> current log branch likelihood
        self.low_counts: dict = {}
        self.order: list[int] = []
        self.population = PopulationLog(population_path)
        self._node_f = self.fcfg                 # the current node's σ-scaled 8.6 terms (add_node)
        self._node_lp = self.loc_params
        self.timings: list[dict] = []

    # ------------------------------------------------------------------ protocol
    def set_origin(self, pose) -> None:
        self.origin = np.asarray(pose, float).reshape(3)

    @property
    def ml_hyp(self) -> Hypothesis:
        shares = self.shares()
        hid = max(shares, key=lambda h: (shares[h], -h))
        return self.hyps[hid]

    @property
    def poses(self) -> np.ndarray:
        m = self.ml_hyp.map
        return np.array([m.node_pose(k) for k in self.order]).reshape(-1, 3)

    @property
    def node_ids(self) -> list[int]:
        return list(self.order)

    def to_map_dict(self) -> dict:
        h = self.ml_hyp
        shares = self.shares()
        hyps = {"ml": h.id, "n_particles": len(self.particles),
                "alive": [{"id": g.id, "origin": g.origin, "parent": g.parent, "born": g.born,
                           "share": round(float(shares[g.id]), 6), "junctions": len(g.map.junctions())}
                          for g in self.hyps.values()]}
        return h.map.to_map_dict(hypotheses=hyps)

    def write_artifacts(self, run_dir) -> None:
        """Write population.jsonl (all node records so far) into ``run_dir``."""
        from pathlib import Path
        from .population import FILENAME, record_line
        p = Path(run_dir) / FILENAME
        tmp = p.with_name(p.name + ".tmp")
        tmp.write_text("".join(record_line(r) + "\n" for r in self.population.records))
        tmp.replace(p)

    # ------------------------------------------------------------------ helpers
    def shares(self) -> dict:
        w = normalize_log_weights(self.log_w) if len(self.log_w) else np.zeros(0)
        out = {h: 0.0 for h in self.hyps}
        for p, wi in zip(self.particles, w):
            out[p.hyp] += float(wi)
        return out

    def _splices(self, h: Hypothesis) -> list:
        try:
            h.splices = to_curves(h.map.global_splices())
        except SkeletonError:
            h.splices = []
        return h.splices

    def _reattach(self, p: PoseParticle) -> PoseParticle:
        sp = self.hyps[p.hyp].splices
        if not sp:
            return p
        d = [splice_distance(s, p.pose) for s in sp]
        s = int(np.argmin(d))
        if 0 <= p.splice < len(sp) and d[p.splice] <= d[s] + 1e-6:
            s = p.splice
        u, th = splice_utheta(sp[s], p.pose)
        return replace(p, splice=s, arc=u, dtheta=th)

    def _parent_host(self, m: SkeletonMap, child: int) -> np.ndarray | None:
        """World polyline of the parent's longest splice (the u-space of the branch grid)."""
        par = m.skeletons[child].parent
        g = m.skeletons[par].geometry
        if g is None or not g.splices:
            return None
        host = max((s[2] for s in g.splices), key=polyline_length)
        return transform_points(m.world_frame(par), host)

    def _bin_score(self, h: Hypothesis, child: int, b: int, host: np.ndarray) -> float:
        cache = h.bin_scores.setdefault(child, {})
        if b in cache:
            return cache[b]
        m = h.map
        arc = min(max(b * self.fcfg.branch_bin_width, 0.0), polyline_length(host))
        cand = m.with_branch(child, m.branch_on_parent(child, arc))
        g = cand.world_geometry(child)
        score = 0.0
        if g is not None and g.edges:
            pts = np.vstack(g.polylines)
            ov = compare(host, pts, (0.0, 0.0, 0.0), self.cfg.icp, self.cfg.divergence)
            score = branch_score(ov.n_matches, ov.overlap_mean, self.cfg.icp.match_dist)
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

    # ------------------------------------------------------------------ the update
    def add_node(self, record, sensed) -> np.ndarray:
        import time
        t0 = time.perf_counter()
        f = self.fcfg
        ng = node_geometry(record, sensed, self.cfg.robot, self.cfg.gpac)
        k = ng.node
        rec: dict = {"node": k, "action": record.action, "sweep": record.sweep}
        # this node's 8.6 terms, scaled by its own motion σ (mhmap.mapping.motion_noise): the
        # particles' motion bias and ICP prior, and the hypotheses' motion / 8.10 fit gates
        self._node_f = node_filter(record, self.cfg)
        self._node_lp = node_params(record, self.cfg, self.loc_params)
        if not self.hyps:
            if f.align_start:   # as the junction mapper: the start pose's heading is the pipe axis
                from ..mapping.junction import start_heading_offset
                off = start_heading_offset(ng.curve)
                self.origin = self.origin - np.array([0.0, 0.0, off])
                rec["start_offset"] = round(float(off), 4)
            m = SkeletonMap(self.cfg.divergence, self.cfg.icp, self.map_params)
            m.add_pose(k, self.origin, ng.curve, ng.hull)
            self.hyps[0] = Hypothesis(0, m, "root")
            self.next_hyp = 1
            self.particles = [PoseParticle(0, 0, 0.0, 0.0, self.origin.copy(), i) for i in range(f.n_particles)]
            self.windows = [dict() for _ in self.particles]
            self.branch_factor = [dict() for _ in self.particles]
            self.log_w = np.zeros(f.n_particles)
            self.order.append(k)
            self._finish(rec, resampled=False, ess=float(f.n_particles), dropped=[], t0=t0)
            return self.ml_hyp.map.node_pose(k)

        for h in self.hyps.values():
            self._splices(h)
        self.particles = [self._reattach(p) for p in self.particles]
        t1 = time.perf_counter()
        if record.action == "0":
            # in place (the other sweep of the same rest posture): the GPAC frame did not move
            # (the in-place constraint of 6.2.3); the particles keep their poses
            rec["n_icp"] = 0
            rec["in_place"] = True
        else:
            up = pose_update(self.particles, record.motion, ng.curve, {h: g.splices for h, g in self.hyps.items()},
                             self.rng, entropy=self.entropy, node=k, cfg=self._node_f, icp=self.cfg.icp, div=self.cfg.divergence,
                             loc=self.cfg.localization)
            self.particles = up.particles
            self.log_w = self.log_w + up.log_lik
            self.log_w -= self.log_w.max()
            rec["n_icp"] = len(up.jobs)
            rec["fits"] = [b.to_record() if b is not None else None for b in up.best]
        t2 = time.perf_counter()

        # 2–3: add the node to every hypothesis at its most probable particle's pose; fork on divergence
        w = normalize_log_weights(self.log_w)
        degenerate = {}
        for hid in sorted(self.hyps):
            h = self.hyps[hid]
            idx = [i for i, p in enumerate(self.particles) if p.hyp == hid]
            if not idx:
                continue
            x = self._node_pose(idx, w)
            if f.refine_motion and self.order:
                x = self._refine(h, x, compose(h.map.node_pose(self.order[-1]), record.motion), ng, idx, rec,
                                 fit=record.action != "0")
            before = h.map.copy()
            try:
                res = h.map.add_pose(k, x, ng.curve, ng.hull, regenerate=False)
                if res["kind"] == DIVERGING and res["new"] is not None:
                    self._fork(h, before, res, k, x, ng, idx, rec, degenerate)
                else:
                    if f.relocalize and res["kind"] == "contained":
                        self._relocalize(h, k, x, ng, idx, rec)
                    h.map.regenerate(res["skeletons"])
                    h.map.merge_skeletons()
                    for c in [c for c in h.members_seen if c not in h.map.skeletons]:   # merged away (8.12)
                        h.members_seen.pop(c)
                        h.bin_scores.pop(c, None)
                    grown = [c for c in (res["skeletons"] or []) if c in h.members_seen
                             and len(h.map.skeletons[c].members) > h.members_seen[c]]
                    if grown:
                        reason = self._score_branches(h, grown, rec)
                        if reason:
                            degenerate[hid] = reason
            except SkeletonError as exc:
                degenerate[hid] = f"skeleton regeneration failed ({exc})"
                h.map = before
        self.order.append(k)

        # 5: weights, resampling
        w = normalize_log_weights(self.log_w)
        ess = effective_sample_size(w)
        resampled = False
        n = f.n_particles
        if ess < f.ess_fraction * len(w) or len(w) != n:
            idx = systematic_resample(w, self.rng, n)
            self._select(idx)
            self.log_w = np.zeros(n)
            resampled = True

        # 6: decisions
        verdict = decisions.judge(self.shares(), self.low_counts, degenerate, f)
        self.low_counts = verdict.low_counts
        gone = [d["hyp"] for d in verdict.dropped if not d.get("kept")]
        if gone:
            keep_idx = [i for i, p in enumerate(self.particles) if p.hyp not in gone]
            for hid in gone:
                self.hyps.pop(hid, None)
            if keep_idx:
                wk = normalize_log_weights(self.log_w[keep_idx])
                idx = np.asarray(keep_idx)[systematic_resample(wk, self.rng, n)]
            else:   # only the kept-last hypothesis had particles removed: restart its particles
                idx = np.arange(len(self.particles))
            self._select(idx)
            self.log_w = np.zeros(n)
            resampled = True
        self._finish(rec, resampled=resampled, ess=ess, dropped=verdict.dropped, t0=t0, t_update=t2 - t1)
        return self.ml_hyp.map.node_pose(k)

    def _fork(self, h: Hypothesis, before: SkeletonMap, res, k, x, ng, idx, rec, degenerate) -> None:
        """8.16: keep the branching map in ``h`` and add a no-branch hypothesis when the node
        localizes on an existing arm; build the new branch's grid (8.15)."""
        child = res["new"]
        h.map.regenerate([child])
        # branch grid windows: each particle's own branch point on the parent
        m = h.map
        bw = m.world_frame(child)
        rel = relative(x, bw)
        host = self._parent_host(m, child)
        if host is not None:
            from ..geometry.curves import Curve
            hc = Curve(host, spline=False, samples=len(host))
            for i in idx:
                bi = compose(self.particles[i].pose, rel)
                _, d, _ = hc.closest(bi[:2])
                self.windows[i][child] = int(round(d / self.fcfg.branch_bin_width))
            h.members_seen[child] = 0
            reason = self._score_branches(h, [child], rec)
            if reason:
                degenerate[h.id] = reason
        # the no-branch alternative: localize the node on the existing arms (8.10)
        alt = before
        try:
            cands = localize(ng.curve, x, alt.global_splices(), icp=self.cfg.icp, div=self.cfg.divergence,
                             loc=self.cfg.localization, params=self.loc_params, spaced=True, neighbourhood=True,
                             allow_extension=False)
        except SkeletonError:
            cands = []
        b = best(cands)
        fork = {"hyp": h.id, "child": child, "node": k}
        if not self.fcfg.no_branch_hypotheses:
            fork["no_branch"] = "not created: no-branch hypotheses disabled (FilterConfig.no_branch_hypotheses)"
        elif b is None:
            fork["no_branch"] = "not created: no fit on the existing arms passes the 8.10.5 filter"
        else:
            targets = alt.add_pose(k, b.pose, ng.curve, ng.hull, regenerate=False, force_member=True)["skeletons"]
            try:
                alt.regenerate(targets)
            except SkeletonError as exc:
                fork["no_branch"] = f"not created: regeneration failed ({exc})"
                rec.setdefault("forks", []).append(fork)
                return
            nid = self.next_hyp
            self.next_hyp += 1
            self.hyps[nid] = Hypothesis(nid, alt, "no-branch", parent=h.id, born=k,
                                        bin_scores={c: {} for c in h.bin_scores if c != child},
                                        members_seen={c: v for c, v in h.members_seen.items() if c != child})
            shift = relative(x, b.pose)
            # the no-branch pose is a jump from the pose the particles agreed on: it pays the 8.6
            # motion bias of that jump (otherwise a fit 1 m away on the old arm competes freely)
            jump = motion_log_lik(b.pose, x, self._node_f)
            fork["no_branch_jump_loglik"] = round(float(jump), 3)
            for i in idx:   # duplicate this hypothesis' particles into the alternative, weights halved
                p = self.particles[i]
                self.particles.append(replace(p, hyp=nid, pose=compose(p.pose, shift)))
                self.windows.append({c: v for c, v in self.windows[i].items() if c != child})
                self.branch_factor.append({c: v for c, v in self.branch_factor[i].items() if c != child})
                self.log_w = np.append(self.log_w, self.log_w[i] - math.log(2.0) + jump)
                self.log_w[i] -= math.log(2.0)
            fork["no_branch"] = f"hypothesis {nid}"
            fork["no_branch_fit"] = {"utility": b.utility, "pos_dist": b.pos_dist, "contig": b.contig_frac}
        rec.setdefault("forks", []).append(fork)

    def _refine(self, h: Hypothesis, x, pred, ng, idx, rec, fit: bool = True) -> np.ndarray:
        """MOTIONONSKELETONS (Algorithm 11) per hypothesis, as the junction mapper's step 2: one
        ICP of the node's curve on every splice of ``h`` from ``pred`` (the hypothesis' previous
        node pose ⊕ the motion estimate) with the 8.6 motion prior, extensions allowed, gated by
        the motion gate; the accepted fit (else ``pred``) becomes the node pose and the
        hypothesis' particles move rigidly with it from their best pose ``x`` (their spread is
        kept). An in-place node (``fit`` False) takes ``pred`` — the previous node's pose, as the
        junction mapper — so resampling between the two sweeps does not move the rest posture."""
        b = None
        if fit:
            try:
                b = motion_fit(ng.curve, pred, h.map.global_splices(), self.cfg, self._node_lp)
            except SkeletonError:
                pass
        new = np.asarray(pred if b is None else b.pose, float)
        self._move_particles(idx, x, new)
        rec.setdefault("refined", []).append({"hyp": h.id, "fit": b is not None,
                                              "shift": round(float(np.hypot(*(new[:2] - x[:2]))), 4),
                                              "dtheta": round(float(new[2] - x[2]), 4)})
        return new

    def _move_particles(self, idx, x, new) -> None:
        """Moves particles ``idx`` rigidly by the world-frame correction taking ``x`` to ``new``."""
        shift = compose(new, inverse(x))
        for i in idx:
            self.particles[i] = replace(self.particles[i], pose=compose(shift, self.particles[i].pose))

    def _relocalize(self, h: Hypothesis, k: int, x, ng, idx, rec) -> None:
        """8.10 for a node contained in hypothesis ``h``'s map (as the junction mapper): ICP from
        spaced initial poses on the neighbourhood's splices with the 8.6 motion prior about the
        node pose ``x``; the best accepted fit becomes the node pose and the hypothesis'
        particles move rigidly with it (their spread is kept). Along a straight pipe the pose
        particles and the motion estimate drift together; the spaced starts find the fit the
        local ICP cannot reach."""
        try:
            b = contained_fit(ng.curve, x, h.map.global_splices(), self.cfg, self._node_lp)
        except SkeletonError:
            return
        if b is None:
            return
        h.map.set_node_pose(k, b.pose)
        self._move_particles(idx, x, b.pose)
        rec.setdefault("relocalized", []).append({"hyp": h.id, "shift": round(float(np.hypot(*(b.pose[:2] - x[:2]))), 4),
                                                  "dtheta": round(float(b.pose[2] - x[2]), 4)})

    def _node_pose(self, idx, w) -> np.ndarray:
        """The pose a hypothesis adds the node at: its most probable particle ('best'), or the
        weighted mean of its particles ('mean', circular mean of θ)."""
        if self.fcfg.node_pose == "best":
            return self.particles[idx[int(np.argmax(w[idx]))]].pose.copy()
        if self.fcfg.node_pose != "mean":
            raise ValueError(f"filter.node_pose must be 'best' or 'mean', got {self.fcfg.node_pose!r}")
        P = np.array([self.particles[i].pose for i in idx])
        ww = w[idx] / w[idx].sum()
        th = math.atan2(float(ww @ np.sin(P[:, 2])), float(ww @ np.cos(P[:, 2])))
        return np.array([float(ww @ P[:, 0]), float(ww @ P[:, 1]), th])

    def _select(self, idx) -> None:
        idx = [int(i) for i in idx]
        self.particles = [replace(self.particles[i], ident=j) for j, i in enumerate(idx)]
        self.windows = [dict(self.windows[i]) for i in idx]
        self.branch_factor = [dict(self.branch_factor[i]) for i in idx]
        self.log_w = self.log_w[idx]

    def _finish(self, rec, *, resampled, ess, dropped, t0, t_update=0.0) -> None:
        import time
        w = normalize_log_weights(self.log_w)
        shares = self.shares()
        ml = max(shares, key=lambda h: (shares[h], -h))
        rec.update(
            particles=[dict(p.to_record(), weight=float(wi), windows={str(c): b for c, b in win.items()})
                       for p, wi, win in zip(self.particles, w, self.windows)],
            ess=ess, resampled=resampled, dropped=dropped, ml_hyp=ml,
            hypotheses=[{"id": h.id, "origin": h.origin, "parent": h.parent, "born": h.born,
                         "share": shares[h.id], "skeletons": len(h.map.skeletons),
                         "junctions": [j["xy"] for j in h.map.junctions()]} for h in self.hyps.values()],
            survivors=sorted({p.hyp for p in self.particles}),
            pose=self.hyps[ml].map.node_pose(rec["node"]).tolist(),
            seconds=time.perf_counter() - t0, update_seconds=t_update)
        self.population.append(rec)


def make_pf_mapper(cfg: MhmapConfig | None = None, rng: np.random.Generator | None = None, **kw) -> ParticleFilterMapper:
    """Factory hook used by :func:`mhmap.mapping.factory.make_mapper` ('pf')."""
    return ParticleFilterMapper(cfg or MhmapConfig(), rng, **kw)

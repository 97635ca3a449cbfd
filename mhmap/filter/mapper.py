"""ParticleFilterMapper: the multi-hypothesis mapper of sections 8.13–8.16.

State: a small set of map hypotheses (each a :class:`~mhmap.mapping.skeleton_map.SkeletonMap`,
cheap to copy), and N pose particles (8.14), each living in one map hypothesis and carrying,
for every branch of that map, its window of branch-location bins (8.15). Per node k:

1. Every particle is re-attached to the closest splice of its map (splices change as the
   skeletons regenerate), then moved, ICP-localized on its local splices, evaluated and weighted
   (:func:`mhmap.filter.particles.pose_update`; costly steps in parallel, identical for any n_jobs).
2. Each map hypothesis adds the node at one pose: the junction mapper's motion fit (Algorithm 11, full-pose ICP with the 8.6 prior)
   about that hypothesis' previous node pose ⊕ the motion estimate, and an in-place node keeps
   the previous pose; the hypothesis' particles move rigidly with it (measured in
   experiments/results/filter_table.md, round 3: topology 30 -> 33 of 35 runs), started at the
   weighted mean of its particles.
   The 8.6 terms of steps 1–2 (the particles' motion bias and ICP prior, the motion and 8.10
   fit gates) are scaled by the node's own motion σ (:mod:`mhmap.mapping.motion_noise`), and
   a motion fit that extends the map is weighed against the prediction by the gain
   K = σθ² / (σθ² + σ_fit²) of that σ (``LocalizeConfig.fit_sigma_theta``; 4/5 at the nominal σ,
   0 with exact odometry). A moving node whose motion fit was refused keeps the prediction; when
   the other sweep of its rest posture is then relocalized in the map (8.10), it moves with that
   sweep (the in-place constraint of 6.2.3), so its hull does not turn the frontier.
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
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..config import MhmapConfig
from ..geometry.poses import compose, relative
from ..mapping.divergence import DIVERGING
from ..mapping.localize import best, localize
from ..mapping.motion_noise import fit_gain, node_filter, node_params
from ..mapping.skeleton import SkeletonError
from ..mapping.node_geometry import node_geometry
from ..mapping.skeleton_map import SkeletonMap
from . import decisions
from .branch_scoring import BranchScoring
from .placement import NodePlacement
from .curves import to_curves
from .fits import motion_log_lik
from .particles import PoseParticle, pose_update
from .splice_frames import splice_distance, splice_utheta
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
    splices: list = field(default_factory=list)          # this node's splices: Curves, and the
    splice_arrays: list = field(default_factory=list)    # polylines (world) they came from
    last_unfitted: int | None = None                     # the latest moving node whose motion fit was refused


def fit_records(fits) -> list:
    """The record of each particle's best fit (None for none); particles sharing a fit share
    its record, made once."""
    made: dict = {}
    out = []
    for b in fits:
        if b is not None and id(b) not in made:
            made[id(b)] = b.to_record()
        out.append(None if b is None else made[id(b)])
    return out


class ParticleFilterMapper(BranchScoring, NodePlacement):
    kind = "pf"

    def __init__(self, cfg: MhmapConfig = MhmapConfig(), rng: np.random.Generator | None = None,
                 population_path=None):
        self.cfg = cfg
        self.fcfg = cfg.filter
        if self.fcfg.n_particles < 1:
            raise ValueError(f"filter.n_particles must be >= 1, got {self.fcfg.n_particles}")
        if not self.fcfg.splice_window > 0:
            raise ValueError(f"filter.splice_window must be > 0 m, got {self.fcfg.splice_window}")
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.rng.integers(0, 2 ** 63 - 1)   # (was the per-item seed root; drawn so seeded runs keep their stream)
        self.map_params = cfg.mapping.skeleton_map
        # the 8.10 gates and priors of the configuration (its fits in (x, y, θ) were measured in
        # experiments/results/filter_table.md, round 3)
        self.loc_params = cfg.mapping.localize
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
        self._fit_gain = 1.0                     # the current node's motion-fit weight (add_node)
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

    def _splices(self, h: Hypothesis, motion) -> None:
        """This node's splices of ``h``: its map's within ``splice_window`` (+ its particles' spread
        and the motion) of its previous node pose (8.10.2; experiments/results/speed.md)."""
        c = h.map.node_pose(self.order[-1])
        spread = max((math.hypot(p.pose[0] - c[0], p.pose[1] - c[1]) for p in self.particles if p.hyp == h.id),
                     default=0.0)
        radius = self.fcfg.splice_window + spread + math.hypot(float(motion[0]), float(motion[1]))
        try:
            h.splice_arrays = h.map.local_splices(c, radius, self.cfg.mapping.localize.dedupe_dist)
        except SkeletonError:
            h.splice_arrays = []
        h.splices = to_curves(h.splice_arrays)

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

    # ------------------------------------------------------------------ the update
    def add_node(self, record, sensed) -> np.ndarray:
        """One node, the steps of the module docstring: the particle update (1), the node added
        to every hypothesis, forking on divergence (2–3), resampling (5) and the decisions (6)."""
        t0 = time.perf_counter()
        ng = node_geometry(record, sensed, self.cfg.robot, self.cfg.gpac)
        k = ng.node
        rec: dict = {"node": k, "action": record.action, "sweep": record.sweep}
        # this node's 8.6 terms, scaled by its own motion σ (mhmap.mapping.motion_noise): the
        # particles' motion bias and ICP prior, and the hypotheses' motion / 8.10 fit gates
        self._node_f = node_filter(record, self.cfg)
        self._node_lp = node_params(record, self.cfg, self.loc_params)
        self._fit_gain = fit_gain(record, self.cfg)
        if not self.hyps:
            self._first_node(k, ng.curve, ng.hull, [ng.curve], rec)
            self.order.append(k)
            self._finish(rec, resampled=False, ess=float(self.fcfg.n_particles), dropped=[], t0=t0)
            return self.ml_hyp.map.node_pose(k)
        if self.cfg.mapping.align_start and record.action == "0" and len(self.order) == 1:
            # the start posture's other sweep: the root placed again, its heading from both sweeps' axis
            first = self.hyps[0].map.nodes[self.order[0]]
            self._first_node(first.node, first.curve, first.hull, [first.curve, ng.curve], rec)
        for h in self.hyps.values():
            self._splices(h, record.motion)
        self.particles = [self._reattach(p) for p in self.particles]
        t1 = time.perf_counter()
        self._update_particles(record, ng, k, rec)
        t2 = time.perf_counter()
        degenerate = self._add_to_hypotheses(record, ng, k, rec)
        self.order.append(k)
        resampled, ess, dropped = self._resample_and_decide(degenerate)
        self._finish(rec, resampled=resampled, ess=ess, dropped=dropped, t0=t0, t_update=t2 - t1)
        return self.ml_hyp.map.node_pose(k)

    def _first_node(self, k: int, curve, hull, sweeps: list, rec: dict) -> None:
        """The root hypothesis with node ``k`` (``curve``, ``hull``) at the known start pose;
        every particle there. With ``align_start`` the start heading is the pipe axis of the
        start posture's ``sweeps`` (their curves, :func:`mhmap.mapping.junction.pipe_axis`)."""
        f = self.fcfg
        x0 = self.origin.copy()
        if self.cfg.mapping.align_start:   # as the junction mapper: the start pose's heading is the pipe axis
            from ..mapping.junction import pipe_axis
            off = pipe_axis(sweeps)
            x0[2] -= off
            rec["start_offset"] = round(float(off), 4)
        m = SkeletonMap(self.cfg.mapping.divergence, self.cfg.mapping.icp, self.map_params)
        m.add_pose(k, x0, curve, hull)
        self.hyps[0] = Hypothesis(0, m, "root")
        self.next_hyp = 1
        self.particles = [PoseParticle(0, 0, 0.0, 0.0, x0.copy(), i) for i in range(f.n_particles)]
        self.windows = [dict() for _ in self.particles]
        self.branch_factor = [dict() for _ in self.particles]
        self.log_w = np.zeros(f.n_particles)

    def _update_particles(self, record, ng, k: int, rec: dict) -> None:
        """Step 1: move, localize and weigh the particles (none for an in-place node)."""
        if record.action == "0":
            # in place (the other sweep of the same rest posture): the GPAC frame did not move
            # (the in-place constraint of 6.2.3); the particles keep their poses
            rec["n_icp"] = 0
            rec["in_place"] = True
            return
        up = pose_update(self.particles, record.motion, ng.curve, {h: g.splices for h, g in self.hyps.items()},
                         self.rng, cfg=self._node_f, icp=self.cfg.mapping.icp,
                         div=self.cfg.mapping.divergence, loc=self.cfg.mapping.localize)
        self.particles = up.particles
        self.log_w = self.log_w + up.log_lik
        self.log_w -= self.log_w.max()
        rec["n_icp"] = up.n_icp
        rec["fits"] = fit_records(up.best)

    def _add_to_hypotheses(self, record, ng, k: int, rec: dict) -> dict:
        """Steps 2–3: add the node to every hypothesis (about its particles' mean pose, refined by
        the motion fit); fork on divergence. Returns {hyp: reason} of the degenerate ones."""
        w = normalize_log_weights(self.log_w)
        degenerate = {}
        for hid in sorted(self.hyps):
            h = self.hyps[hid]
            idx = [i for i, p in enumerate(self.particles) if p.hyp == hid]
            if not idx:
                continue
            x = self._node_pose(idx, w)
            if self.order:
                x = self._refine(h, x, compose(h.map.node_pose(self.order[-1]), record.motion), ng, idx, rec,
                                 fit=record.action != "0")
            before = h.map.copy()
            try:
                res = h.map.add_pose(k, x, ng.curve, ng.hull, regenerate=False)
                if res["kind"] == DIVERGING and res["new"] is not None:
                    self._fork(h, before, res, k, x, ng, idx, rec, degenerate)
                else:
                    reason = self._join(h, res, k, x, ng, idx, rec)
                    if reason:
                        degenerate[hid] = reason
            except SkeletonError as exc:
                degenerate[hid] = f"skeleton regeneration failed ({exc})"
                h.map = before
        return degenerate

    def _join(self, h: Hypothesis, res, k: int, x, ng, idx, rec: dict) -> str | None:
        """A node that did not diverge: relocalized when contained (8.10), the touched skeletons
        regenerated and merged (8.12), grown children's branch grids rescored (8.15)."""
        sids = list(res["skeletons"] or [])
        if self.cfg.mapping.relocalize and res["kind"] == "contained":
            # the in-place node's partner (the other sweep of the same rest posture, 6.2.3) whose
            # motion fit was refused: its pose is the odometry's alone and moves with this one
            partner = self.order[-1] if rec.get("in_place") and self.order and self.order[-1] == h.last_unfitted else None
            moved = self._relocalize(h, k, x, ng, idx, rec, partner)
            if moved is not None and moved not in sids:   # else its grid would be scored twice
                sids.append(moved)
        h.map.regenerate(sids)
        h.map.merge_skeletons()
        for c in [c for c in h.members_seen if c not in h.map.skeletons]:   # merged away (8.12)
            h.members_seen.pop(c)
            h.bin_scores.pop(c, None)
        grown = [c for c in sids if c in h.members_seen
                 and len(h.map.skeletons[c].members) > h.members_seen[c]]
        return self._score_branches(h, grown, rec) if grown else None

    def _resample_and_decide(self, degenerate: dict) -> tuple[bool, float, list]:
        """Steps 5–6: systematic resampling below the ESS threshold; the hypothesis decisions
        of 8.16 (improbable or degenerate hypotheses dropped, their particles resampled)."""
        f = self.fcfg
        w = normalize_log_weights(self.log_w)
        ess = effective_sample_size(w)
        resampled = False
        n = f.n_particles
        if ess < f.ess_fraction * len(w) or len(w) != n:
            idx = systematic_resample(w, self.rng, n)
            self._select(idx)
            self.log_w = np.zeros(n)
            resampled = True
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
        return resampled, ess, verdict.dropped

    def _fork(self, h: Hypothesis, before: SkeletonMap, res, k, x, ng, idx, rec, degenerate) -> None:
        """8.16: keep the branching map in ``h`` and add a no-branch hypothesis when the node
        localizes on an existing arm; build the new branch's grid (8.15)."""
        child = res["new"]
        h.map.regenerate([child])
        self._branch_windows(h, child, x, idx, rec, degenerate)
        # the no-branch alternative: localize the node on the existing arms (8.10)
        alt = before
        try:
            cands = localize(ng.curve, x, h.splice_arrays, icp=self.cfg.mapping.icp, div=self.cfg.mapping.divergence,
                             loc=self.cfg.mapping.localize, params=self.loc_params, spaced=True, neighbourhood=True,
                             allow_extension=False)
        except SkeletonError:
            cands = []
        b = best(cands)
        fork = {"hyp": h.id, "child": child, "node": k}
        if b is None:
            fork["no_branch"] = "not created: no fit on the existing arms passes the 8.10.5 filter"
        else:
            targets = alt.add_pose(k, b.pose, ng.curve, ng.hull, regenerate=False, force_member=True)["skeletons"]
            try:
                alt.regenerate(targets)
            except SkeletonError as exc:
                fork["no_branch"] = f"not created: regeneration failed ({exc})"
                rec.setdefault("forks", []).append(fork)
                return
            self._no_branch(h, alt, child, k, x, b, idx, fork)
        rec.setdefault("forks", []).append(fork)

    def _branch_windows(self, h: Hypothesis, child: int, x, idx, rec, degenerate) -> None:
        """Branch grid windows (8.15): each particle's own branch point on the parent, then the
        first scoring of the new child's grid."""
        m = h.map
        rel = relative(x, m.world_frame(child))
        host = self._parent_host(m, child)
        if host is None:
            return
        m.fix_branch_host(child)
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

    def _no_branch(self, h: Hypothesis, alt: SkeletonMap, child: int, k: int, x, b, idx, fork: dict) -> None:
        """The no-branch hypothesis (8.16): ``h``'s particles duplicated onto the node's fit ``b``
        on the existing arms, the weights halved."""
        nid = self.next_hyp
        self.next_hyp += 1
        self.hyps[nid] = Hypothesis(nid, alt, "no-branch", parent=h.id, born=k,
                                    bin_scores={c: {} for c in h.bin_scores if c != child},
                                    members_seen={c: v for c, v in h.members_seen.items() if c != child},
                                    last_unfitted=h.last_unfitted)
        shift = relative(x, b.pose)
        # the no-branch pose is a jump from the pose the particles agreed on: it pays the 8.6
        # motion bias of that jump (otherwise a fit 1 m away on the old arm competes freely)
        jump = motion_log_lik(b.pose, x, self._node_f)
        fork["no_branch_jump_loglik"] = round(float(jump), 3)
        for i in idx:
            p = self.particles[i]
            self.particles.append(replace(p, hyp=nid, pose=compose(p.pose, shift)))
            self.windows.append({c: v for c, v in self.windows[i].items() if c != child})
            self.branch_factor.append({c: v for c, v in self.branch_factor[i].items() if c != child})
            self.log_w = np.append(self.log_w, self.log_w[i] - math.log(2.0) + jump)
            self.log_w[i] -= math.log(2.0)
        fork["no_branch"] = f"hypothesis {nid}"
        fork["no_branch_fit"] = {"utility": b.utility, "pos_dist": b.pos_dist, "contig": b.contig_frac}

    def _select(self, idx) -> None:
        idx = [int(i) for i in idx]
        self.particles = [replace(self.particles[i], ident=j) for j, i in enumerate(idx)]
        self.windows = [dict(self.windows[i]) for i in idx]
        self.branch_factor = [dict(self.branch_factor[i]) for i in idx]
        self.log_w = self.log_w[idx]

    def _finish(self, rec, *, resampled, ess, dropped, t0, t_update=0.0) -> None:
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


"""Pose particles on skeleton splices (section 8.14, update steps of 8.14.1).

A particle is a hypothesis (u, θ, s) of the current node pose *given a map hypothesis*: splice
``s`` of that map, arc length ``u`` [m] of the node-frame origin along it and heading offset
``θ`` from the splice tangent (8.14: the pose is restricted to a point on a splice). It also
keeps the full (x, y, θ) world pose its last ICP fit gave.

Update (8.14.1):

1. **Move** (:func:`move`): the previous pose composed with the motion estimate gives the
   predicted pose; it is projected onto the particle's splice, displaced along it by
   N(0, σ_u) and its heading offset perturbed by N(0, σ_θ) — "displace by arc distance +
   random(), align angle only". Draws come from the filter's Generator in particle order.
2. **ICP on all local splices** (:func:`icp_jobs`, :func:`fit_job_pair`): every splice of the map
   hypothesis that passes within ``local_splice_dist`` of the moved pose is a candidate; ICP in
   the (u, θ) form (6.2.1) starts from the moved pose. Starts closer than the quanta
   (``icp_arc_quantum``, ``icp_theta_quantum``) on one splice run once, from the quantized
   start, so the result does not depend on which particle asked first. The start itself,
   unmoved, and the start with the ICP fit's heading ("align angle only") are evaluated beside
   the ICP result (ICP slides along straight pipes).
3. **Evaluate** each fit (:func:`evaluate_fit`) with the metrics of 8.10.5: contiguity,
   angle difference, position displacement from the moved pose, extension/divergence; the
   8.10.5 rejections contigFrac ≤ 0.5, posDist ≥ 3.0 and angDiff > 0.7 apply. Extension and
   divergence are *not* rejections here (the filter runs before the node is added, so a node
   entering unexplored pipe must extend); they cost 0.5 of utility as in 8.10.5.
4. **Best fit per particle**: the accepted fit of highest likelihood (step 5), utility breaking ties.
5. **Likelihood**: log L = −½(overlap_mean/σ_fit)² − ½(angDiff/σ_fa)² + log contigFrac − ½(posDist/σ_p)²
   − ½(Δθ/σ_a)² — the fit quality times the Gaussian bias towards the motion estimate of 8.6.
   A particle with no accepted fit gets log L = ``REJECTED_LOGL`` (very unlikely, never
   impossible, so the filter can always keep its last hypothesis).
6. Weights and resampling: :mod:`mhmap.filter.resampling`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ..config import DivergenceConfig, FilterConfig, ICPConfig, LocalizeConfig
from ..geometry.curves import Curve, ExactCurve
from ..geometry.poses import compose, wrap_angle
from ..mapping.icp import host_frame
from . import fit_kernel as FK
from .batch import best_of_rows, fit_rows
from .fits import REJECTED_LOGL, Fit, FitContext, best_fits, fit_jobs, icp_jobs, motion_log_lik
from .packed import PackedSplices
from .splice_frames import beyond, lateral, splice_utheta


@dataclass(frozen=True)
class PoseParticle:
    hyp: int                 # map hypothesis the particle lives in
    splice: int              # splice index in that hypothesis' splice list
    arc: float               # u [m]
    dtheta: float            # θ offset from the splice tangent [rad]
    pose: np.ndarray         # (x, y, θ) world pose of the node frame
    ident: int = 0           # stable id (lineage) for the population record

    def to_record(self) -> dict:
        return {"id": self.ident, "hyp": self.hyp, "splice": self.splice, "u": self.arc,
                "theta": self.dtheta, "pose": [float(v) for v in self.pose]}


def move(particles: Sequence[PoseParticle], motion, splices: dict, rng: np.random.Generator,
         cfg: FilterConfig = FilterConfig(), packed: PackedSplices | None = None) -> tuple[list[PoseParticle], np.ndarray]:
    """Step 1: predicted pose = pose ∘ motion, projected on the particle's splice, displaced by
    N(0, σ_u) along it, heading offset + N(0, σ_θ). ``splices``: hyp → list of Curves; ``packed``
    (the same splices as arrays, packed here when not given) runs the arithmetic in
    :func:`mhmap.filter.fit_kernel.move_batch`, bit for bit :func:`move_ref`'s loop; splices
    the kernel was not written for go through that loop. Returns the moved particles and the
    (N, 3) predicted (noise-free) poses."""
    preds, noise = _predict(particles, motion, rng)
    packed = PackedSplices.of(splices) if packed is None else packed
    if packed is None:
        return _move_loop(particles, preds, noise, splices.__getitem__, cfg), preds
    return _move_packed(particles, preds, noise, splices.__getitem__, cfg, packed), preds


def move_ref(particles: Sequence[PoseParticle], motion, splices: dict, rng: np.random.Generator,
             cfg: FilterConfig = FilterConfig()) -> tuple[list[PoseParticle], np.ndarray]:
    """:func:`move` in Python loops (the kernel's reference)."""
    preds, noise = _predict(particles, motion, rng)
    return _move_loop(particles, preds, noise, splices.__getitem__, cfg), preds


def _predict(particles, motion, rng) -> tuple[np.ndarray, np.ndarray]:
    """The (N, 3) predicted poses and the (N, 2) move noise, drawn in particle order."""
    motion = np.asarray(motion, float).reshape(3)
    preds = np.array([compose(p.pose, motion) for p in particles]).reshape(-1, 3)
    return preds, rng.normal(size=(len(particles), 2))


def _move_loop(particles, preds, noise, splices_of, cfg) -> list[PoseParticle]:
    out = []
    for p, pred, (nu, nt) in zip(particles, preds, noise):
        splices = splices_of(p.hyp)
        if not splices:
            out.append(replace(p, pose=pred.copy()))
            continue
        s = p.splice if 0 <= p.splice < len(splices) else 0
        sp = splices[s]
        u, th = splice_utheta(sp, pred)
        # carry the predicted arc past a splice end (extension) along the end tangent
        along = beyond(sp, pred, u)
        u = u + along + cfg.move_sigma_arc * nu
        th = th + cfg.move_sigma_theta * nt
        h = host_frame(sp, u)
        # keep the predicted lateral offset from the splice (align angle only)
        lat = lateral(sp, pred, u - cfg.move_sigma_arc * nu)
        c, sn = math.cos(h[2]), math.sin(h[2])
        pose = np.array([h[0] - sn * lat, h[1] + c * lat, float(wrap_angle(h[2] + th))])
        out.append(PoseParticle(p.hyp, s, float(u), float(th), pose, p.ident))
    return out


def _move_packed(particles, preds, noise, splices_of, cfg, packed) -> list[PoseParticle]:
    keys = []
    for p in particles:
        n = len(splices_of(p.hyp))
        keys.append((p.hyp, p.splice if 0 <= p.splice < n else 0) if n else None)
    rows = packed.rows(keys)
    u, th, pose = np.zeros(len(particles)), np.zeros(len(particles)), np.zeros((len(particles), 3))
    FK.move_batch(packed.pts, packed.dist, packed.unw, packed.offsets, rows, preds, noise,
                  float(cfg.move_sigma_arc), float(cfg.move_sigma_theta), u, th, pose)
    return [replace(p, pose=preds[i].copy()) if keys[i] is None else
            PoseParticle(p.hyp, keys[i][1], float(u[i]), float(th[i]), pose[i].copy(), p.ident)
            for i, p in enumerate(particles)]


def apply_fits(moved: Sequence[PoseParticle], fits: Sequence[Fit | None], splices: dict, predicted=None,
               cfg: FilterConfig = FilterConfig(), packed: PackedSplices | None = None) -> tuple[list[PoseParticle], np.ndarray]:
    """Particles placed at their best fit (u, θ re-read on the fit's splice, through
    :func:`mhmap.filter.fit_kernel.splice_reads` on the ``packed`` splices, packed here when not
    given) and their log L (fit quality + motion bias against each particle's own ``predicted``
    pose, if given)."""
    packed = PackedSplices.of(splices) if packed is None else packed
    if packed is None:
        return apply_fits_ref(moved, fits, splices, predicted, cfg)
    placed = [(i, p.hyp, f) for i, (p, f) in enumerate(zip(moved, fits)) if f is not None]
    m = len(placed)
    d, uu, tt = np.zeros(m), np.zeros(m), np.zeros(m)
    if m:
        FK.splice_reads(packed.pts, packed.dist, packed.unw, packed.offsets,
                        packed.rows([(h, f.splice) for _, h, f in placed]),
                        np.ascontiguousarray(np.array([f.pose for _, _, f in placed], np.float64).reshape(m, 3)),
                        d, uu, tt)
    ut = {i: (float(uu[k]), float(tt[k])) for k, (i, _, _) in enumerate(placed)}
    return _landed(moved, fits, ut, predicted, cfg)


def apply_fits_ref(moved: Sequence[PoseParticle], fits: Sequence[Fit | None], splices: dict, predicted=None,
                   cfg: FilterConfig = FilterConfig()) -> tuple[list[PoseParticle], np.ndarray]:
    """:func:`apply_fits` with the (u, θ) read in Python (the kernel's reference)."""
    ut = {i: splice_utheta(splices[p.hyp][f.splice], f.pose) for i, (p, f) in enumerate(zip(moved, fits)) if f is not None}
    return _landed(moved, fits, ut, predicted, cfg)


def _landed(moved, fits, ut: dict, predicted, cfg) -> tuple[list[PoseParticle], np.ndarray]:
    out, ll = [], np.empty(len(moved))
    for i, (p, f) in enumerate(zip(moved, fits)):
        if f is None:
            out.append(p)
            ll[i] = REJECTED_LOGL
            continue
        u, th = ut[i]
        out.append(PoseParticle(p.hyp, f.splice, u, th, f.pose.copy(), p.ident))
        ll[i] = f.log_lik
        if predicted is not None and f.accepted:
            ll[i] += motion_log_lik(f.pose, predicted[i], cfg)
    return out, ll


@dataclass
class PoseUpdate:
    """Result of steps 1–5 for one node."""
    particles: list            # particles at their best fits
    log_lik: np.ndarray        # (N,) log-likelihood of each particle's best fit
    moved: list                # particles after the move step
    predicted: np.ndarray      # (N, 3) noise-free predicted poses
    n_icp: int                 # distinct ICP starts over all particles
    best: list                 # best Fit (or None) of each particle


def pose_update(particles: Sequence[PoseParticle], motion, curve, splices: dict, rng: np.random.Generator,
                *, cfg: FilterConfig = FilterConfig(), icp: ICPConfig = ICPConfig(),
                div: DivergenceConfig = DivergenceConfig(), loc: LocalizeConfig = LocalizeConfig()) -> PoseUpdate:
    """Steps 1–5 of 8.14.1 for all particles. ``splices``: hyp → list of world-frame Curves;
    ``curve``: the node's spatial curve, (n, 2) in the node frame. The distinct ICP starts of all
    particles are fitted in one GIL-free numba batch shared by ``cfg.n_jobs`` threads
    (:func:`mhmap.filter.batch.fit_rows`, the best fits chosen from its rows by
    :func:`mhmap.filter.batch.best_of_rows`; :func:`fit_jobs` and :func:`best_fits` are the Python reference); a fit
    depends only on its start, so the result is identical for any n_jobs. Moving the particles
    and choosing their best fits stay in this thread."""
    pts = np.asarray(curve.points if isinstance(curve, Curve) else curve, float)
    packed = PackedSplices.of(splices)
    moved, pred = move(particles, motion, splices, rng, cfg, packed)
    jobs, per = icp_jobs(moved, splices, cfg, packed)
    icp = replace(icp, max_iter=min(icp.max_iter, cfg.icp_max_iter))
    src = ExactCurve(pts) if len(pts) >= 2 and np.all(np.isfinite(pts)) else pts   # else curve_arrays refuses it
    ctx = FitContext(src, splices, cfg, icp, div, loc)
    rows = fit_rows(ctx, jobs, cfg.n_jobs, packed) if jobs else None
    if rows is not None:                   # the kernel's rows, judged as numbers, the best made Fits
        best = best_of_rows(ctx, jobs, rows[0], rows[1], per, pred, cfg)
    else:
        fits = [f for pr in fit_jobs(ctx, jobs) for f in pr]
        per2 = [[3 * j + e for j in js for e in (0, 1, 2)] for js in per]
        best = best_fits(fits, per2, pred, cfg)
    placed, ll = apply_fits(moved, best, splices, pred, cfg, packed)
    return PoseUpdate(placed, ll, moved, pred, len(jobs), best)

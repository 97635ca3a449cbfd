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
from .fits import REJECTED_LOGL, Fit, FitContext, best_fits, fit_jobs, icp_jobs, icp_starts, motion_log_lik
from .packed import PackedSplices
from .pose_particle import ParticleArrays, PoseParticle  # noqa: F401 (PoseParticle: this module's name for it)
from .splice_frames import beyond, lateral, splice_utheta


def move(particles: Sequence[PoseParticle], motion, splices: dict, rng: np.random.Generator,
         cfg: FilterConfig = FilterConfig(), packed: PackedSplices | None = None) -> tuple[list[PoseParticle], np.ndarray]:
    """Step 1: predicted pose = pose ∘ motion, projected on the particle's splice, displaced by
    N(0, σ_u) along it, heading offset + N(0, σ_θ). ``splices``: hyp → list of Curves; ``packed``
    (the same splices as arrays, packed here when not given) runs the arithmetic in
    :func:`mhmap.filter.fit_kernel.move_batch`, bit for bit :func:`move_ref`'s loop; splices
    the kernel was not written for go through that loop. Returns the moved particles and the
    (N, 3) predicted (noise-free) poses."""
    packed = PackedSplices.of(splices) if packed is None else packed
    if packed is None:
        return move_ref(particles, motion, splices, rng, cfg)
    moved, preds = move_arrays(ParticleArrays.of(particles), motion, rng, splices, cfg, packed)
    return moved.particles(), preds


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


def move_arrays(pa: ParticleArrays, motion, rng: np.random.Generator, splices: dict, cfg: FilterConfig,
                packed: PackedSplices) -> tuple[ParticleArrays, np.ndarray]:
    """:func:`move` of the particles as arrays (:func:`mhmap.filter.fit_kernel.move_batch`)."""
    n = len(pa)
    noise = rng.normal(size=(n, 2))
    counts, first = packed.extents(pa.hyp)
    has = counts > 0
    own = np.where((pa.splice >= 0) & (pa.splice < counts), pa.splice, 0)
    rows = np.where(has, first + own, -1)
    preds, u, th, pose = np.empty((n, 3)), np.zeros(n), np.zeros(n), np.empty((n, 3))
    FK.move_batch(packed.pts, packed.dist, packed.unw, packed.offsets, rows, np.ascontiguousarray(pa.pose),
                  np.asarray(motion, np.float64).reshape(3), noise, float(cfg.move_sigma_arc),
                  float(cfg.move_sigma_theta), preds, u, th, pose)
    return ParticleArrays(pa.hyp, np.where(has, own, pa.splice), np.where(has, u, pa.arc), np.where(has, th, pa.dtheta),
                          pose, pa.ident), preds


def place_arrays(moved: ParticleArrays, starts, out_f: np.ndarray, best_j: np.ndarray, best_c: np.ndarray,
                 packed: PackedSplices) -> ParticleArrays:
    """The particles at their chosen candidates (``best_j``, ``best_c`` into the rows ``out_f`` of
    the ``starts``; −1: none, the particle stays), (u, θ) re-read on the fit's splice: what
    :func:`apply_fits` places."""
    has = best_j >= 0
    j, c = best_j[has], best_c[has]
    poses = np.ascontiguousarray(out_f[j, c, :3])
    m = len(j)
    u, th = np.zeros(m), np.zeros(m)
    if m:
        FK.utheta_reads(packed.pts, packed.dist, packed.unw, packed.offsets, starts.row[j], poses, u, th)
    splice, arc, dtheta, pose = moved.splice.copy(), moved.arc.copy(), moved.dtheta.copy(), moved.pose.copy()
    splice[has], arc[has], dtheta[has], pose[has] = starts.splice[j], u, th, poses
    return ParticleArrays(moved.hyp, splice, arc, dtheta, pose, moved.ident)


def apply_fits(moved: Sequence[PoseParticle], fits: Sequence[Fit | None], splices: dict, predicted=None,
               cfg: FilterConfig = FilterConfig()) -> tuple[list[PoseParticle], np.ndarray]:
    """Particles placed at their best fit (u, θ re-read on the fit's splice; a particle without
    one stays) and their log L (fit quality + motion bias against each particle's own
    ``predicted`` pose, if given). The Python reference of :func:`place_arrays` and of the log L
    :func:`mhmap.filter.batch.best_of_rows` gives."""
    out, ll = [], np.empty(len(moved))
    for i, (p, f) in enumerate(zip(moved, fits)):
        if f is None:
            out.append(p)
            ll[i] = REJECTED_LOGL
            continue
        u, th = splice_utheta(splices[p.hyp][f.splice], f.pose)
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
    predicted: np.ndarray      # (N, 3) noise-free predicted poses
    n_icp: int                 # distinct ICP starts over all particles
    best: list                 # best Fit (or None) of each particle


def pose_update(particles: Sequence[PoseParticle], motion, curve, splices: dict, rng: np.random.Generator,
                *, cfg: FilterConfig = FilterConfig(), icp: ICPConfig = ICPConfig(),
                div: DivergenceConfig = DivergenceConfig(), loc: LocalizeConfig = LocalizeConfig()) -> PoseUpdate:
    """Steps 1–5 of 8.14.1 for all particles. ``splices``: hyp → list of world-frame Curves;
    ``curve``: the node's spatial curve, (n, 2) in the node frame. The particles go through the
    update as arrays (:class:`ParticleArrays`): moved (:func:`move_arrays`), their distinct ICP
    starts found (:func:`mhmap.filter.fits.icp_starts`), every start's candidates fitted and
    judged in one GIL-free numba batch shared by ``cfg.n_jobs`` threads
    (:func:`mhmap.filter.batch.fit_rows`), each particle's best chosen
    (:func:`mhmap.filter.batch.best_of_rows`) and the particles placed there
    (:func:`place_arrays`). A fit depends only on its start, so the result is identical for any
    n_jobs. Splices or a curve the kernels were not written for go through the Python reference
    (:func:`move`, :func:`mhmap.filter.fits.icp_jobs`, :func:`fit_jobs`, :func:`best_fits`,
    :func:`apply_fits`), which the tests hold the kernels to, bit for bit."""
    pts = np.asarray(curve.points if isinstance(curve, Curve) else curve, float)
    icp = replace(icp, max_iter=min(icp.max_iter, cfg.icp_max_iter))
    src = ExactCurve(pts) if len(pts) >= 2 and np.all(np.isfinite(pts)) else pts   # else curve_arrays refuses it
    ctx = FitContext(src, splices, cfg, icp, div, loc)
    packed = PackedSplices.of(splices)
    if packed is not None and isinstance(src, ExactCurve):   # the particles as arrays through the kernels
        moved, pred = move_arrays(ParticleArrays.of(particles), motion, rng, splices, cfg, packed)
        starts = icp_starts(moved, splices, cfg, packed)
        if len(starts):
            rows = fit_rows(ctx, starts, packed, cfg.n_jobs)
            best, ll, bj, bc = best_of_rows(ctx, starts, rows, pred, cfg)
            moved = place_arrays(moved, starts, rows[0], bj, bc, packed)
        else:
            best, ll = [None] * len(moved), np.full(len(moved), REJECTED_LOGL)
        return PoseUpdate(moved.particles(), ll, pred, len(starts), best)
    moved, pred = move(particles, motion, splices, rng, cfg, packed)   # the Python reference
    jobs, per = icp_jobs(moved, splices, cfg, packed)
    fits = [f for pr in fit_jobs(ctx, jobs) for f in pr]
    best = best_fits(fits, [[3 * j + e for j in js for e in (0, 1, 2)] for js in per], pred, cfg)
    placed, ll = apply_fits(moved, best, splices, pred, cfg)
    return PoseUpdate(placed, ll, pred, len(jobs), best)

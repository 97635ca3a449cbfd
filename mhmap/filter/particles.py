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
from ..mapping import kernels as K
from ..mapping.divergence import CONTAINED, divergence_kind
from ..mapping.icp import ICPError, host_frame, icp_utheta
from ..mapping.localize import utility  # 8.10.5 utilVal
from ..mapping.overlap import compare
from . import fit_kernel as FK
from .curves import SpliceCurve
from .packed import PackedSplices

REJECTED_LOGL = -200.0
_ORIGIN = np.zeros(3)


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


def splice_utheta(splice: Curve, pose) -> tuple[float, float]:
    """(u, θ) of a node-frame pose on a splice: arc of the closest splice sample to the frame
    origin, heading offset from the splice tangent there (unbounded arc beyond the ends is
    clamped: the move step extrapolates with :func:`host_frame`)."""
    _, d, _ = splice.closest(np.asarray(pose, float)[:2])
    return float(d), float(wrap_angle(pose[2] - host_frame(splice, d)[2]))


def splice_distance(splice: Curve, xy) -> float:
    xy = np.asarray(xy, float)
    if isinstance(splice, SpliceCurve):
        return float(K.min_distance(splice.points, float(xy[0]), float(xy[1])))
    return float(np.min(np.hypot(*(splice.points - xy[:2]).T)))


def move(particles: Sequence[PoseParticle], motion, splices_of, rng: np.random.Generator,
         cfg: FilterConfig = FilterConfig(), packed: PackedSplices | None = None) -> tuple[list[PoseParticle], np.ndarray]:
    """Step 1: predicted pose = pose ∘ motion, projected on the particle's splice, displaced by
    N(0, σ_u) along it, heading offset + N(0, σ_θ). ``splices_of(hyp)`` → list of Curves.
    Returns the moved particles and the (N, 3) predicted (noise-free) poses. With ``packed``
    (the same splices as arrays) the arithmetic runs in :func:`mhmap.filter.fit_kernel.move_batch`,
    bit for bit this loop's."""
    motion = np.asarray(motion, float).reshape(3)
    out = []
    preds = np.array([compose(p.pose, motion) for p in particles]).reshape(-1, 3)
    noise = rng.normal(size=(len(particles), 2))
    if packed is not None:
        return _move_packed(particles, preds, noise, splices_of, cfg, packed), preds
    for p, (nu, nt) in zip(particles, noise):
        splices = splices_of(p.hyp)
        pred = compose(p.pose, motion)
        if not splices:
            out.append(replace(p, pose=pred))
            continue
        s = p.splice if 0 <= p.splice < len(splices) else 0
        sp = splices[s]
        u, th = splice_utheta(sp, pred)
        # carry the predicted arc past a splice end (extension) along the end tangent
        along = _beyond(sp, pred, u)
        u = u + along + cfg.move_sigma_arc * nu
        th = th + cfg.move_sigma_theta * nt
        h = host_frame(sp, u)
        # keep the predicted lateral offset from the splice (align angle only)
        lat = _lateral(sp, pred, u - cfg.move_sigma_arc * nu)
        c, sn = math.cos(h[2]), math.sin(h[2])
        pose = np.array([h[0] - sn * lat, h[1] + c * lat, float(wrap_angle(h[2] + th))])
        out.append(PoseParticle(p.hyp, s, float(u), float(th), pose, p.ident))
    return out, preds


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


def _beyond(sp: Curve, pose, u: float) -> float:
    """Signed distance of ``pose`` past the splice end nearest to u along the end tangent."""
    if 0.0 < u < sp.length:
        return 0.0
    h = host_frame(sp, u)
    d = (pose[0] - h[0]) * math.cos(h[2]) + (pose[1] - h[1]) * math.sin(h[2])
    return d if (u >= sp.length and d > 0) or (u <= 0.0 and d < 0) else 0.0


def _lateral(sp: Curve, pose, u: float) -> float:
    h = host_frame(sp, u)
    return float(-(pose[0] - h[0]) * math.sin(h[2]) + (pose[1] - h[1]) * math.cos(h[2]))


# ---------------------------------------------------------------- ICP jobs (steps 2–3)

@dataclass(frozen=True)
class FitJob:
    """One distinct ICP start: map hypothesis, splice, quantized start pose."""
    hyp: int
    splice: int
    start: tuple            # (x, y, θ) quantized start pose in the world frame
    predicted: tuple        # (x, y, θ) the moved pose the fit is compared with (quantized)


@dataclass(frozen=True)
class Fit:
    hyp: int
    splice: int
    pose: np.ndarray
    arc: float
    dtheta: float
    n_matches: int
    overlap_mean: float
    contig_frac: float
    ang_diff: float
    pos_dist: float
    heading_diff: float
    kind: str
    accepted: bool
    reason: str
    utility: float
    log_lik: float

    def to_record(self) -> dict:
        return {"hyp": self.hyp, "splice": self.splice, "pose": [float(v) for v in self.pose],
                "n_matches": self.n_matches, "overlap_mean": self.overlap_mean, "contig": self.contig_frac,
                "ang_diff": self.ang_diff, "pos_dist": self.pos_dist, "kind": self.kind,
                "accepted": self.accepted, "reason": self.reason, "utility": self.utility, "log_lik": self.log_lik}


def _q(v: float, q: float) -> float:
    return float(np.round(v / q) * q) if q > 0 else float(v)


def icp_jobs(moved: Sequence[PoseParticle], splices_of, cfg: FilterConfig = FilterConfig(),
             packed: PackedSplices | None = None):
    """Distinct ICP starts over all particles and their local splices (with ``packed``, each
    particle's distance to and (u, θ) on its splices from one call of
    :func:`mhmap.filter.fit_kernel.splice_reads`).

    Returns (jobs, per_particle) where per_particle[i] lists the job indices of particle i."""
    index: dict = {}
    jobs: list[FitJob] = []
    per = []
    reads = _reads(moved, splices_of, packed) if packed is not None else None
    for i, p in enumerate(moved):
        splices = splices_of(p.hyp)
        mine = []
        for s, sp in enumerate(splices):
            if reads is not None:
                d, ru, rth = reads[i][s]
            if s != p.splice and (d if reads is not None else splice_distance(sp, p.pose)) > cfg.local_splice_dist:
                continue
            if s == p.splice:
                u, th = p.arc, p.dtheta
            elif reads is not None:
                u, th = ru, rth
            else:
                u, th = splice_utheta(sp, p.pose)
            key = (p.hyp, s, round(u / cfg.icp_arc_quantum) if cfg.icp_arc_quantum > 0 else u,
                   round(th / cfg.icp_theta_quantum) if cfg.icp_theta_quantum > 0 else th)
            if key not in index:
                uq, tq = _q(u, cfg.icp_arc_quantum), _q(th, cfg.icp_theta_quantum)
                h = host_frame(sp, uq)
                start = (float(h[0]), float(h[1]), float(wrap_angle(h[2] + tq)))
                index[key] = len(jobs)
                jobs.append(FitJob(p.hyp, s, start, start))
            mine.append(index[key])
        per.append(mine)
    return jobs, per


def _reads(particles, splices_of, packed: PackedSplices) -> list[list[tuple[float, float, float]]]:
    """Per particle, per splice of its hypothesis: (distance, u, θ) of its pose."""
    keys, poses, counts = [], [], []
    for p in particles:
        n = len(splices_of(p.hyp))
        counts.append(n)
        keys += [(p.hyp, s) for s in range(n)]
        poses += [p.pose] * n
    m = len(keys)
    d, u, th = np.zeros(m), np.zeros(m), np.zeros(m)
    if m:
        FK.splice_reads(packed.pts, packed.dist, packed.unw, packed.offsets, packed.rows(keys),
                        np.ascontiguousarray(np.array(poses, np.float64).reshape(m, 3)), d, u, th)
    rows = list(zip(d.tolist(), u.tolist(), th.tolist()))
    out, k = [], 0
    for n in counts:
        out.append(rows[k:k + n])
        k += n
    return out


@dataclass(frozen=True)
class FitContext:
    """What a worker needs: the source curve (node frame) and every hypothesis' splices."""
    curve: Curve                      # the spatial curve in the node frame (ExactCurve)
    splices: dict                     # hyp -> list of Curves (world frame)
    filter: FilterConfig
    icp: ICPConfig
    div: DivergenceConfig
    loc: LocalizeConfig


def evaluate_fit(ctx: FitContext, job: FitJob, pose, arc, dtheta) -> Fit:
    """Step 3: the 8.10.5 metrics, filter and utility of a fitted pose, and its log-likelihood."""
    sp = ctx.splices[job.hyp][job.splice]
    ov = compare(sp, ctx.curve, pose, ctx.icp, ctx.div)
    kind = divergence_kind(sp, ctx.curve, pose, ctx.div, ctx.icp)
    return judge_fit(ctx, job, pose, arc, dtheta, ov.n_matches, ov.overlap_mean, ov.contig_frac, ov.ang_diff, kind)


def judge_fit(ctx: FitContext, job: FitJob, pose, arc, dtheta, n_matches, overlap_mean, contig_frac, ang_diff,
              kind) -> Fit:
    """The 8.10.5 filter and utility of a fit from its overlap metrics and divergence kind, and
    its log-likelihood (fit quality; the motion bias is added per particle in apply_fits)."""
    f, loc = ctx.filter, ctx.loc
    pred = job.predicted
    pos_dist = float(math.hypot(pose[0] - pred[0], pose[1] - pred[1]))
    hd = float(abs(wrap_angle(pose[2] - pred[2])))
    ang = ang_diff if math.isfinite(ang_diff) else math.pi
    reason = ""
    if n_matches == 0:
        reason = "no overlap"
    elif contig_frac <= loc.min_contig_frac:
        reason = f"contigFrac {contig_frac:.2f} <= {loc.min_contig_frac}"
    elif pos_dist >= loc.max_pos_dist:
        reason = f"posDist {pos_dist:.2f} >= {loc.max_pos_dist}"
    elif ang > loc.max_ang_diff:
        reason = f"angDiff {ang:.2f} > {loc.max_ang_diff}"
    util = utility(ang, contig_frac, pos_dist, kind != CONTAINED)
    if reason:
        ll = REJECTED_LOGL
    else:
        ll = (-0.5 * (overlap_mean / f.fit_sigma) ** 2 - 0.5 * (ang / f.fit_sigma_ang) ** 2
              + math.log(max(contig_frac, 1e-9)))
    return Fit(job.hyp, job.splice, np.asarray(pose, float), float(arc), float(dtheta), int(n_matches),
               float(overlap_mean), float(contig_frac), float(ang), pos_dist, hd, kind,
               not reason, reason, float(util), float(ll))


def fit_job(ctx: FitContext, job: FitJob, rng=None) -> Fit:
    """Steps 2–3 for one distinct start: ICP on the splice in the (u, θ) form of 6.2.1 (the full
    (x, y, θ) form was measured worse for the particles and deleted:
    experiments/results/filter_table.md), then :func:`evaluate_fit`.
    (Deterministic: ``rng`` is unused, accepted for :func:`mhmap.filter.parallel.evaluate`.)"""
    sp = ctx.splices[job.hyp][job.splice]
    f = ctx.filter
    prior = f.icp_prior_sigma_arc > 0 and f.icp_prior_sigma_theta > 0   # 8.6 prior about the start
    try:
        kw = dict(prior_sigma=(f.icp_prior_sigma_arc, f.icp_prior_sigma_theta)) if prior else {}
        r = icp_utheta(sp, ctx.curve, init_pose=np.asarray(job.start), ref_index=None, cfg=ctx.icp, **kw)
        pose, arc, dth = r.pose, r.arc, r.dtheta
    except ICPError:
        pose, arc, dth = np.asarray(job.start), math.nan, math.nan
    if not np.all(np.isfinite(pose)):
        pose = np.asarray(job.start)
    return evaluate_fit(ctx, job, pose, arc, dth)


def fit_job_pair(ctx: FitContext, job: FitJob, rng=None) -> tuple[Fit, ...]:
    """Candidates of one start: the ICP fit; the start itself, unmoved; and the start at its own
    arc with the heading (and lateral offset) of the ICP fit — "align angle only" (8.14.1).
    ICP on a straight pipe is unconstrained along it and slides towards fewer matches; the
    other two let the arc displacement come from the motion estimate and the particles' spread
    while the fit still aligns the angle. The motion bias chooses among them."""
    sp = ctx.splices[job.hyp][job.splice]
    start = np.asarray(job.start, float)
    u0, th0 = splice_utheta(sp, start)
    f_icp = fit_job(ctx, job)
    out = [f_icp, evaluate_fit(ctx, job, start, u0, th0)]
    if f_icp.n_matches > 0:
        u1, th1 = splice_utheta(sp, f_icp.pose)
        lat = _lateral(sp, f_icp.pose, u1)
        h = host_frame(sp, u0)
        c, sn = math.cos(h[2]), math.sin(h[2])
        aligned = np.array([h[0] - sn * lat, h[1] + c * lat, float(wrap_angle(h[2] + th1))])
        out.append(evaluate_fit(ctx, job, aligned, u0, th1))
    else:
        out.append(out[1])
    return tuple(out)


def best_fits(fits: Sequence[Fit], per_particle, predicted=None, cfg: FilterConfig = FilterConfig()) -> list[Fit | None]:
    """Step 4: per particle, the accepted fit of highest likelihood — fit quality plus the
    motion bias against the particle's own predicted pose (8.6); 8.10.5 utility breaks ties.
    With no accepted fit, the rejected fit of highest utility (it carries REJECTED_LOGL)."""
    out = []
    for i, jobs in enumerate(per_particle):
        cand = [fits[j] for j in jobs]
        if not cand:
            out.append(None)
            continue
        acc = [f for f in cand if f.accepted]
        if acc:
            if predicted is None:
                key = lambda f: (f.log_lik, f.utility, -f.splice)
            else:
                key = lambda f: (f.log_lik + motion_log_lik(f.pose, predicted[i], cfg), f.utility, -f.splice)
            out.append(max(acc, key=key))
        else:
            out.append(max(cand, key=lambda f: (f.utility, -f.splice)))
    return out


def motion_log_lik(pose, predicted, cfg: FilterConfig) -> float:
    """The Gaussian bias towards the motion estimate (8.6): −½(posDist/σ_p)² − ½(Δθ/σ_a)²."""
    d = math.hypot(pose[0] - predicted[0], pose[1] - predicted[1])
    a = abs(float(wrap_angle(pose[2] - predicted[2])))
    return -0.5 * (d / cfg.motion_sigma_pos) ** 2 - 0.5 * (a / cfg.motion_sigma_ang) ** 2


def apply_fits(moved: Sequence[PoseParticle], fits: Sequence[Fit | None], splices_of, predicted=None,
               cfg: FilterConfig = FilterConfig(), packed: PackedSplices | None = None) -> tuple[list[PoseParticle], np.ndarray]:
    """Particles placed at their best fit (u, θ re-read on the fit's splice) and their log L
    (fit quality + motion bias against each particle's own ``predicted`` pose, if given)."""
    out, ll = [], np.empty(len(moved))
    ut = None
    if packed is not None:
        placed = [(i, p.hyp, f) for i, (p, f) in enumerate(zip(moved, fits)) if f is not None]
        m = len(placed)
        d, uu, tt = np.zeros(m), np.zeros(m), np.zeros(m)
        if m:
            FK.splice_reads(packed.pts, packed.dist, packed.unw, packed.offsets,
                            packed.rows([(h, f.splice) for _, h, f in placed]),
                            np.ascontiguousarray(np.array([f.pose for _, _, f in placed], np.float64).reshape(m, 3)),
                            d, uu, tt)
        ut = {i: (float(uu[k]), float(tt[k])) for k, (i, _, _) in enumerate(placed)}
    for i, (p, f) in enumerate(zip(moved, fits)):
        if f is None:
            out.append(p)
            ll[i] = REJECTED_LOGL
            continue
        if ut is not None:
            u, th = ut[i]
        else:
            u, th = splice_utheta(splices_of(p.hyp)[f.splice], f.pose)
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


def fit_jobs(ctx: FitContext, jobs: Sequence[FitJob]) -> list[tuple[Fit, ...]]:
    """:func:`fit_job_pair` of each job (one worker's chunk of the distinct starts)."""
    return [fit_job_pair(ctx, j) for j in jobs]


def pose_update(particles: Sequence[PoseParticle], motion, curve, splices: dict, rng: np.random.Generator,
                *, cfg: FilterConfig = FilterConfig(), icp: ICPConfig = ICPConfig(),
                div: DivergenceConfig = DivergenceConfig(), loc: LocalizeConfig = LocalizeConfig(),
                n_jobs: int | None = None) -> PoseUpdate:
    """Steps 1–5 of 8.14.1 for all particles. ``splices``: hyp → list of world-frame Curves;
    ``curve``: the node's spatial curve, (n, 2) in the node frame. The distinct ICP starts of all
    particles are fitted in one GIL-free numba batch shared by ``n_jobs`` threads
    (:func:`mhmap.filter.batch.fit_all`; :func:`fit_jobs` is its Python reference); a fit
    depends only on its start, so the result is identical for any n_jobs. Moving the particles
    and choosing their best fits stay in this thread."""
    from .batch import fit_all

    pts = np.asarray(curve.points if isinstance(curve, Curve) else curve, float)
    splices_of = splices.__getitem__
    packed = PackedSplices.of(splices)
    moved, pred = move(particles, motion, splices_of, rng, cfg, packed)
    jobs, per = icp_jobs(moved, splices_of, cfg, packed)
    icp = replace(icp, max_iter=min(icp.max_iter, cfg.icp_max_iter))
    src = ExactCurve(pts) if len(pts) >= 2 and np.all(np.isfinite(pts)) else pts   # else curve_arrays refuses it
    ctx = FitContext(src, splices, cfg, icp, div, loc)
    pairs = fit_all(ctx, jobs, cfg.n_jobs if n_jobs is None else n_jobs, packed)
    fits = [f for pr in pairs for f in pr]
    per2 = [[3 * j + e for j in js for e in (0, 1, 2)] for js in per]
    best = best_fits(fits, per2, pred, cfg)
    placed, ll = apply_fits(moved, best, splices_of, pred, cfg, packed)
    return PoseUpdate(placed, ll, moved, pred, len(jobs), best)

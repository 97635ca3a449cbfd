"""Steps 2–4 of the particle-filter update (section 8.14.1): the distinct ICP starts of all
particles on their local splices (:func:`icp_jobs`), each start's fit and its 8.10.5 evaluation
(:func:`fit_job_pair`, :func:`evaluate_fit`, :func:`judge_fit`; run in numba by
:mod:`mhmap.filter.batch`, these Python functions are its reference) and each particle's best
fit with the 8.6 motion bias (:func:`best_fits`). The module docstring of
:mod:`mhmap.filter.particles` describes the whole update."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..config import DivergenceConfig, FilterConfig, ICPConfig, LocalizeConfig
from ..geometry.curves import Curve
from ..geometry.poses import wrap_angle
from ..mapping.divergence import CONTAINED, divergence_kind
from ..mapping.icp import ICPError, host_frame, icp_utheta
from ..mapping.localize import utility  # 8.10.5 utilVal
from ..mapping.overlap import compare
from . import fit_kernel as FK
from .packed import PackedSplices
from .pose_particle import ParticleArrays
from .splice_frames import lateral, splice_distance, splice_utheta

REJECTED_LOGL = -200.0

@dataclass(slots=True)
class FitJob:
    """One distinct ICP start: map hypothesis, splice, quantized start pose. (FitJob, Fit: slots,
    not frozen, for a 5× cheaper ``__init__``, as :class:`PoseParticle`; nothing changes them.)"""
    hyp: int
    splice: int
    start: tuple            # (x, y, θ) quantized start pose in the world frame
    predicted: tuple        # (x, y, θ) the moved pose the fit is compared with (quantized)


@dataclass(slots=True)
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
    return float(round(v / q) * q) if q > 0 else float(v)      # round: half to even, as np.round


@dataclass(frozen=True)
class Starts:
    """The distinct ICP starts of an update as arrays: start j on splice ``splice[j]`` of
    hypothesis ``hyp[j]`` (packed row ``row[j]``) from the quantized pose ``start[j]``; particle
    i asked for the starts ``idx[ptr[i]:ptr[i + 1]]`` (in its splices' order)."""
    hyp: np.ndarray          # (k,) int64
    splice: np.ndarray       # (k,) int64
    row: np.ndarray          # (k,) int64, −1 when the splices are not packed
    start: np.ndarray        # (k, 3)
    ptr: np.ndarray          # (n + 1,) int64
    idx: np.ndarray          # (ptr[-1],) int64

    def __len__(self) -> int:
        return len(self.hyp)

    def job(self, j: int) -> FitJob:
        st = tuple(self.start[j].tolist())
        return FitJob(int(self.hyp[j]), int(self.splice[j]), st, st)

    def jobs(self) -> list[FitJob]:
        return [self.job(j) for j in range(len(self))]

    def per_particle(self) -> list[list[int]]:
        idx, ptr = self.idx.tolist(), self.ptr.tolist()
        return [idx[a:b] for a, b in zip(ptr[:-1], ptr[1:])]

    @classmethod
    def of_jobs(cls, jobs: Sequence[FitJob], per_particle, packed: PackedSplices | None = None) -> "Starts":
        ptr = np.zeros(len(per_particle) + 1, np.int64)
        ptr[1:] = np.cumsum([len(js) for js in per_particle])
        row = packed.rows([(j.hyp, j.splice) for j in jobs]) if packed is not None else np.full(len(jobs), -1, np.int64)
        return cls(np.array([j.hyp for j in jobs], np.int64), np.array([j.splice for j in jobs], np.int64), row,
                   np.array([j.start for j in jobs], np.float64).reshape(-1, 3), ptr,
                   np.fromiter((j for js in per_particle for j in js), np.int64, int(ptr[-1])))


def icp_jobs(moved: Sequence, splices: dict, cfg: FilterConfig = FilterConfig(),
             packed: PackedSplices | None = None):
    """Distinct ICP starts over all particles and their local splices (:func:`icp_starts` as
    :class:`FitJob` lists). Returns (jobs, per_particle) where per_particle[i] lists the job
    indices of particle i."""
    packed = PackedSplices.of(splices) if packed is None else packed
    if packed is None:
        return icp_jobs_ref(moved, splices, cfg)
    st = icp_starts(ParticleArrays.of(moved), splices, cfg, packed)
    return st.jobs(), st.per_particle()


def icp_starts(moved: ParticleArrays, splices: dict, cfg: FilterConfig, packed: PackedSplices) -> Starts:
    """The distinct starts of :func:`icp_jobs_ref` for the particles as arrays, found by
    :func:`mhmap.filter.fit_kernel.start_table` on the ``packed`` splices; the same starts in
    the same order. Quanta ≤ 0 (unquantized keys) go through :func:`icp_jobs_ref`."""
    if not (cfg.icp_arc_quantum > 0 and cfg.icp_theta_quantum > 0):
        return Starts.of_jobs(*icp_jobs_ref(moved.particles(), splices, cfg), packed)
    n = len(moved)
    counts, first = packed.extents(moved.hyp)
    owner = np.repeat(np.arange(n), counts)                    # the (particle, splice) pairs, particle by particle
    sp = np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts)
    pair_row = first[owner] + sp
    job_of_pair, job_pair, job_start = np.empty(len(owner), np.int64), np.empty(len(owner), np.int64), np.empty((len(owner), 3))
    k = FK.start_table(packed.pts, packed.dist, packed.unw, packed.offsets, pair_row, moved.splice[owner] == sp,
                       np.column_stack([moved.arc, moved.dtheta])[owner], moved.pose[owner],
                       float(cfg.local_splice_dist), float(cfg.icp_arc_quantum), float(cfg.icp_theta_quantum),
                       job_of_pair, job_pair, job_start)
    keep = job_of_pair >= 0
    ptr = np.zeros(n + 1, np.int64)
    ptr[1:] = np.cumsum(np.bincount(owner[keep], minlength=n))
    jp = job_pair[:k]
    return Starts(moved.hyp[owner[jp]], sp[jp], pair_row[jp], job_start[:k], ptr, job_of_pair[keep])


def icp_jobs_ref(moved: Sequence, splices: dict, cfg: FilterConfig = FilterConfig()):
    """:func:`icp_jobs` with the splice reads in Python (the kernel's reference)."""
    reads = [[(splice_distance(sp, p.pose), *splice_utheta(sp, p.pose)) for sp in splices[p.hyp]] for p in moved]
    return _starts(moved, splices, cfg, reads)


def _starts(moved, splices: dict, cfg: FilterConfig, reads):
    index: dict = {}
    jobs: list[FitJob] = []
    per = []
    for p, mine_reads in zip(moved, reads):
        mine = []
        for s, (sp, (d, ru, rth)) in enumerate(zip(splices[p.hyp], mine_reads)):
            if s != p.splice and d > cfg.local_splice_dist:
                continue
            u, th = (p.arc, p.dtheta) if s == p.splice else (ru, rth)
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


@dataclass(frozen=True)
class FitContext:
    """What the fits read: the source curve (node frame) and every hypothesis' splices."""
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


REASONS = ("", "no overlap", "contigFrac {contig:.2f} <= {limit}", "posDist {pos:.2f} >= {limit}",
           "angDiff {ang:.2f} > {limit}")


def judge_scalars(f: FilterConfig, loc: LocalizeConfig, pred, pose, n_matches, overlap_mean, contig_frac, ang_diff,
                  extends: bool) -> tuple:
    """The numbers of :func:`judge_fit`: (pos_dist, heading_diff, ang, reason code — an index
    of ``REASONS``, 0 = accepted —, utility, log-likelihood)."""
    pos_dist = float(math.hypot(pose[0] - pred[0], pose[1] - pred[1]))
    hd = float(abs(wrap_angle(pose[2] - pred[2])))
    ang = ang_diff if math.isfinite(ang_diff) else math.pi
    code = 0
    if n_matches == 0:
        code = 1
    elif contig_frac <= loc.min_contig_frac:
        code = 2
    elif pos_dist >= loc.max_pos_dist:
        code = 3
    elif ang > loc.max_ang_diff:
        code = 4
    util = utility(ang, contig_frac, pos_dist, extends)
    if code:
        ll = REJECTED_LOGL
    else:
        ll = (-0.5 * (overlap_mean / f.fit_sigma) ** 2 - 0.5 * (ang / f.fit_sigma_ang) ** 2
              + math.log(max(contig_frac, 1e-9)))
    return pos_dist, hd, ang, code, util, ll


def judge_fit(ctx: FitContext, job: FitJob, pose, arc, dtheta, n_matches, overlap_mean, contig_frac, ang_diff,
              kind) -> Fit:
    """The 8.10.5 filter and utility of a fit from its overlap metrics and divergence kind, and
    its log-likelihood (fit quality; the motion bias is added per particle in apply_fits)."""
    pos_dist, hd, ang, code, util, ll = judge_scalars(ctx.filter, ctx.loc, job.predicted, pose, n_matches,
                                                      overlap_mean, contig_frac, ang_diff, kind != CONTAINED)
    return judged_fit(ctx.loc, job, pose, arc, dtheta, n_matches, overlap_mean, contig_frac, kind, pos_dist, hd, ang, code,
                      util, ll)


def judged_fit(loc: LocalizeConfig, job: FitJob, pose, arc, dtheta, n_matches, overlap_mean, contig_frac, kind,
               pos_dist, hd, ang, code, util, ll) -> Fit:
    """The :class:`Fit` of a candidate and its judgement (:func:`judge_scalars`)."""
    limit = (None, None, loc.min_contig_frac, loc.max_pos_dist, loc.max_ang_diff)[code]
    reason = REASONS[code].format(contig=contig_frac, pos=pos_dist, ang=ang, limit=limit) if code else ""
    return Fit(job.hyp, job.splice, np.asarray(pose, float), float(arc), float(dtheta), int(n_matches),
               float(overlap_mean), float(contig_frac), float(ang), float(pos_dist), float(hd), kind,
               not reason, reason, float(util), float(ll))


def fit_job(ctx: FitContext, job: FitJob) -> Fit:
    """Steps 2–3 for one distinct start: ICP on the splice in the (u, θ) form of 6.2.1 (the full
    (x, y, θ) form was measured worse for the particles and deleted:
    experiments/results/filter_table.md), then :func:`evaluate_fit`."""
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


def fit_job_pair(ctx: FitContext, job: FitJob) -> tuple[Fit, ...]:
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
        lat = lateral(sp, f_icp.pose, u1)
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


def fit_jobs(ctx: FitContext, jobs: Sequence[FitJob]) -> list[tuple[Fit, ...]]:
    """:func:`fit_job_pair` of each job (one worker's chunk of the distinct starts)."""
    return [fit_job_pair(ctx, j) for j in jobs]

"""Steps 2–3 of 8.14.1 for all distinct ICP starts of an update through the numba kernel
:func:`mhmap.filter.fit_kernel.fit_batch`: the splices and starts packed into arrays, the
kernel run in ``n_jobs`` threads (it releases the GIL), its rows read back as :class:`Fit`.

The result equals :func:`mhmap.filter.fits.fit_jobs` (the Python reference) bit for bit;
curves the kernel was not written for (a node curve that is not an ``ExactCurve``, a splice that
is not a ``SpliceCurve``) go through the reference."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..geometry.curves import ExactCurve
from ..geometry.poses import inverse
from ..mapping.divergence import CONTAINED, DIVERGING, EXTENDING
from ..mapping.icp import prior_weights, reference_point, tangent_period
from . import fit_kernel as FK
from .packed import PackedSplices
from .parallel import run_strided
from .fits import Fit, FitContext, FitJob, fit_jobs, judge_fit, judge_scalars, motion_log_lik

_KINDS = (CONTAINED, EXTENDING, DIVERGING)


def _fit(ctx: FitContext, job: FitJob, of: np.ndarray, oi: np.ndarray) -> Fit:
    return judge_fit(ctx, job, of[:3].copy(), of[FK.ARC], of[FK.DTHETA], int(oi[FK.MATCHES]), float(of[FK.OVERLAP]),
                     float(of[FK.CONTIG]), float(of[FK.ANG]), _KINDS[int(oi[FK.KIND])])


def fit_all(ctx: FitContext, jobs: Sequence[FitJob], n_jobs: int = 1,
            packed: PackedSplices | None = None) -> list[tuple[Fit, ...]]:
    """:func:`mhmap.filter.fits.fit_job_pair` of every job, the kernel's work shared by
    ``n_jobs`` threads (interleaved starts: neighbouring starts cost alike). ``packed``: the
    context's splices as arrays (packed here when not given)."""
    if not jobs:
        return []
    rows = fit_rows(ctx, jobs, n_jobs, packed)
    if rows is None:
        return fit_jobs(ctx, jobs)
    out_f, out_i = rows
    return [tuple(_fit(ctx, j, out_f[r, c], out_i[r, c]) for c in range(3)) for r, j in enumerate(jobs)]


def fit_rows(ctx: FitContext, jobs: Sequence[FitJob], n_jobs: int = 1,
             packed: PackedSplices | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """The kernel's rows of every job's three candidates, (k, 3, N_FLOAT) and (k, 3, N_INT); None
    for curves the kernel was not written for (then :func:`mhmap.filter.fits.fit_jobs`)."""
    if packed is None:
        packed = PackedSplices.of(ctx.splices)
    if packed is None or not isinstance(ctx.curve, ExactCurve):
        return None
    offsets, pts, ang, dist, unw = packed.offsets, packed.pts, packed.ang, packed.dist, packed.unw
    job_splice = packed.rows([(j.hyp, j.splice) for j in jobs])
    job_start = np.array([j.start for j in jobs], np.float64).reshape(-1, 3)
    f, icp, div = ctx.filter, ctx.icp, ctx.div
    b = np.ascontiguousarray(ctx.curve.points, np.float64)
    ang_b = np.ascontiguousarray(ctx.curve.angles, np.float64)
    _, ref = reference_point(ctx.curve)
    inv_ref = inverse(ref)
    prior = f.icp_prior_sigma_arc > 0 and f.icp_prior_sigma_theta > 0
    prior_w = prior_weights((f.icp_prior_sigma_arc, f.icp_prior_sigma_theta), 2, "gn") if prior else np.zeros(2)
    icp_p = np.array([icp.match_dist, icp.angle_gate, tangent_period(icp), icp.cov_along, icp.cov_across], np.float64)
    div_p = np.array([div.contig_gate, div.div_dist, div.div_ang], np.float64)
    out_f = np.zeros((len(jobs), 3, FK.N_FLOAT), np.float64)
    out_i = np.zeros((len(jobs), 3, FK.N_INT), np.int64)
    order = FK.by_splice(job_splice)

    def share(first: int, step: int) -> None:
        FK.fit_batch(pts, ang, dist, unw, offsets, job_splice, job_start, b, ang_b, ref, inv_ref, icp_p,
                     int(icp.max_iter), float(icp.cost_tol), prior_w, div_p, order, first, step, out_f, out_i)

    run_strided(share, n_jobs)
    return out_f, out_i


def best_of_rows(ctx: FitContext, jobs: Sequence[FitJob], out_f: np.ndarray, out_i: np.ndarray, per_particle,
                 predicted, cfg) -> list[Fit | None]:
    """:func:`mhmap.filter.fits.best_fits` of the rows of :func:`fit_rows` (``per_particle``:
    each particle's job indices), without a :class:`Fit` for every candidate: each candidate is
    judged as numbers once (:func:`mhmap.filter.fits.judge_scalars`) and only the
    chosen ones become Fits (:func:`_fit`). The same choice and the same Fits."""
    F = out_f.tolist()
    I = out_i.tolist()
    f, loc = ctx.filter, ctx.loc
    judged = [[judge_scalars(f, loc, job.predicted, F[r][c], I[r][c][FK.MATCHES], F[r][c][FK.OVERLAP],
                             F[r][c][FK.CONTIG], F[r][c][FK.ANG], _KINDS[I[r][c][FK.KIND]] != CONTAINED)
               for c in range(3)] for r, job in enumerate(jobs)]
    out = []
    for i, js in enumerate(per_particle):
        best = best_key = None
        for j in js:
            for c in range(3):
                _, _, _, code, util, ll = judged[j][c]
                if code:
                    continue
                m = ll if predicted is None else ll + motion_log_lik(F[j][c], predicted[i], cfg)
                key = (m, util, -jobs[j].splice)
                if best_key is None or key > best_key:
                    best, best_key = (j, c), key
        if best is None:                       # no accepted fit: the rejected one of highest utility
            for j in js:
                for c in range(3):
                    key = (judged[j][c][4], -jobs[j].splice)
                    if best_key is None or key > best_key:
                        best, best_key = (j, c), key
        out.append(None if best is None else _fit(ctx, jobs[best[0]], out_f[best[0], best[1]], out_i[best[0], best[1]]))
    return out

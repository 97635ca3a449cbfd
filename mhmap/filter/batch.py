"""Steps 2–4 of 8.14.1 for all distinct ICP starts of an update through the numba kernels of
:mod:`mhmap.filter.fit_kernel`: :func:`fit_rows` fits and judges every start's three candidates
in ``n_jobs`` threads (``fit_batch`` releases the GIL), :func:`best_of_rows` chooses each
particle's best in ``choose_best`` and makes only the chosen ones :class:`Fit`.

The result equals :func:`mhmap.filter.fits.fit_jobs` and :func:`mhmap.filter.fits.best_fits`
(the Python reference) bit for bit; curves the kernels were not written for (a node curve that is
not an ``ExactCurve``, a splice that is not a ``SpliceCurve``) go through the reference."""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..geometry.curves import ExactCurve
from ..geometry.poses import inverse, wrap_angle
from ..mapping.divergence import CONTAINED, DIVERGING, EXTENDING
from ..mapping.icp import prior_weights, reference_point, tangent_period
from . import fit_kernel as FK
from .packed import PackedSplices
from .parallel import run_strided
from .fits import Fit, FitContext, FitJob, Starts, fit_jobs, judged_fit

_KINDS = (CONTAINED, EXTENDING, DIVERGING)


def _judged(ctx: FitContext, job: FitJob, of: np.ndarray, oi: np.ndarray, oj: np.ndarray) -> Fit:
    """The :class:`Fit` of one kernel row (``of``, ``oi``) and its judgement ``oj`` (only the
    heading difference, which no choice reads, is computed here)."""
    f, i, j = of.tolist(), oi.tolist(), oj.tolist()
    ang = f[FK.ANG] if math.isfinite(f[FK.ANG]) else math.pi
    hd = abs(wrap_angle(f[FK.TH] - job.predicted[2]))
    return judged_fit(ctx.loc, job, of[:3].copy(), f[FK.ARC], f[FK.DTHETA], i[FK.MATCHES], f[FK.OVERLAP], f[FK.CONTIG],
                      _KINDS[i[FK.KIND]], j[FK.POS], hd, ang, int(j[FK.CODE]), j[FK.UTIL], j[FK.LOGL])


def fit_all(ctx: FitContext, jobs: Sequence[FitJob], n_jobs: int = 1,
            packed: PackedSplices | None = None) -> list[tuple[Fit, ...]]:
    """:func:`mhmap.filter.fits.fit_job_pair` of every job, the kernel's work shared by
    ``n_jobs`` threads (interleaved starts: neighbouring starts cost alike). ``packed``: the
    context's splices as arrays (packed here when not given)."""
    if not jobs:
        return []
    if packed is None:
        packed = PackedSplices.of(ctx.splices)
    rows = fit_rows(ctx, Starts.of_jobs(jobs, [], packed), packed, n_jobs) if packed is not None else None
    if rows is None:
        return fit_jobs(ctx, jobs)
    out_f, out_i, out_j = rows
    return [tuple(_judged(ctx, j, out_f[r, c], out_i[r, c], out_j[r, c]) for c in range(3)) for r, j in enumerate(jobs)]


def fit_rows(ctx: FitContext, starts: Starts, packed: PackedSplices,
             n_jobs: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The kernel's rows of every start's three candidates (``starts.row`` indexes the ``packed``
    splices), (k, 3, N_FLOAT) and (k, 3, N_INT), and their judgement (k, 3, N_JUDGE:
    :func:`mhmap.filter.fits.judge_scalars` against the start); None for a node curve the
    kernel was not written for (then :func:`mhmap.filter.fits.fit_jobs`)."""
    if not isinstance(ctx.curve, ExactCurve):
        return None
    offsets, pts, ang, dist, unw = packed.offsets, packed.pts, packed.ang, packed.dist, packed.unw
    job_splice, job_start = starts.row, np.ascontiguousarray(starts.start)
    k = len(starts)
    f, icp, div = ctx.filter, ctx.icp, ctx.div
    b = np.ascontiguousarray(ctx.curve.points, np.float64)
    ang_b = np.ascontiguousarray(ctx.curve.angles, np.float64)
    _, ref = reference_point(ctx.curve)
    inv_ref = inverse(ref)
    prior = f.icp_prior_sigma_arc > 0 and f.icp_prior_sigma_theta > 0
    prior_w = prior_weights((f.icp_prior_sigma_arc, f.icp_prior_sigma_theta), 2, "gn") if prior else np.zeros(2)
    icp_p = np.array([icp.match_dist, icp.angle_gate, tangent_period(icp), icp.cov_along, icp.cov_across], np.float64)
    div_p = np.array([div.contig_gate, div.div_dist, div.div_ang], np.float64)
    loc = ctx.loc
    jp = np.array([loc.min_contig_frac, loc.max_pos_dist, loc.max_ang_diff, f.fit_sigma, f.fit_sigma_ang, 2.0])
    out_f = np.zeros((k, 3, FK.N_FLOAT), np.float64)
    out_i = np.zeros((k, 3, FK.N_INT), np.int64)
    out_j = np.zeros((k, 3, FK.N_JUDGE), np.float64)
    order = FK.by_splice(job_splice)

    def share(first: int, step: int) -> None:
        FK.fit_batch(pts, ang, dist, unw, offsets, job_splice, job_start, b, ang_b, ref, inv_ref, icp_p,
                     int(icp.max_iter), float(icp.cost_tol), prior_w, div_p, jp, order, first, step, out_f, out_i, out_j)

    run_strided(share, n_jobs)
    return out_f, out_i, out_j


def best_of_rows(ctx: FitContext, starts: Starts, rows, predicted, cfg) -> tuple[list[Fit | None], np.ndarray, np.ndarray, np.ndarray]:
    """:func:`mhmap.filter.fits.best_fits` of the ``rows`` of :func:`fit_rows` (each particle's
    candidates: those of its ``starts``) chosen in :func:`mhmap.filter.fit_kernel.choose_best`, and each
    particle's log L (its fit's, plus the motion bias against its ``predicted`` pose when
    accepted: what :func:`mhmap.filter.particles.apply_fits` gives), and the chosen start and
    candidate of each (−1: none). Only the chosen candidates
    become :class:`Fit` (:func:`_judged`), once each. The same choice and the same Fits."""
    out_f, out_i, out_j = rows
    n = len(starts.ptr) - 1
    has_pred = predicted is not None
    pred = np.ascontiguousarray(predicted, np.float64).reshape(n, 3) if has_pred else np.zeros((n, 3))
    mp = np.array([cfg.motion_sigma_pos, cfg.motion_sigma_ang, 2.0])
    best_j, best_c, total = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n)
    FK.choose_best(out_f, out_j, starts.splice, starts.ptr, starts.idx, pred, has_pred, mp, best_j, best_c, total)
    made: dict = {}
    out = []
    for j, c in zip(best_j.tolist(), best_c.tolist()):
        if j < 0:
            out.append(None)
            continue
        f = made.get((j, c))
        if f is None:
            f = made[(j, c)] = _judged(ctx, starts.job(j), out_f[j, c], out_i[j, c], out_j[j, c])
        out.append(f)
    return out, total, best_j, best_c

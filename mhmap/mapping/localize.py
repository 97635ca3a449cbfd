"""Localization of a pose on the skeleton map (section 8.10) and motion on all splices
(Algorithm 11).

Steps of 8.10.1: (1) choose the splices (8.10.2), (2) spaced initial poses on each (8.10.3),
(3) ICP from each (in the full (x, y, θ), :func:`mhmap.mapping.icp.icp_full`, started at the
spaced (u, θ) poses), (4) collate, filter and score (8.10.5), (5) keep the best.

Decisions:

* **Neighbourhood rule (8.10.2).** A junction farther than the neighbourhood from the pose is
  treated as a terminal. Equivalently, and without enumerating junctions, every global splice is
  cropped to its stretch within ``crop_radius`` of the pose and crops that coincide (within
  ``dedupe_dist``) are kept once: splices that differ only beyond the neighbourhood collapse to
  one, those that differ at a nearby junction stay distinct.
* **Initial poses (8.10.3).** On each splice, from the arc closest to the predicted pose, at
  spacing S_d = ``init_spacing`` while within D_n = ``init_radius`` of the prediction.
* **Filter and utility (8.10.5)** exactly as listed there (LocalizeConfig). For motion
  estimation at the frontier every fit extends the map, so :func:`best` can accept extensions
  (``allow_extension``), still subject to the contiguity, distance and angle gates.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import DivergenceConfig, ICPConfig, LocalizeConfig
from ..geometry.curves import Curve, ExactCurve
from ..geometry.poses import wrap_angle
from . import kernels as K
from .divergence import CONTAINED, DIVERGING, EXTENDING, divergence_kind
from .icp import ICPResult, curve_arrays, icp_full, pose_from_utheta, reference_point, utheta_from_pose
from .overlap import compare


@dataclass(frozen=True)
class Candidate:
    pose: np.ndarray
    splice: int
    arc: float
    cost: float
    n_matches: int
    contig_frac: float
    ang_diff: float
    overlap_sum: float
    pos_dist: float
    ang_dist: float
    kind: str
    utility: float
    rejected: str | None          # reason or None


def utility(ang_diff: float, contig_frac: float, pos_dist: float, ext_or_div: bool) -> float:
    """utilVal of 8.10.5."""
    return (0.5 - ang_diff) / 0.5 + (contig_frac - 0.5) / 0.5 + (3.0 - pos_dist) / 3.0 + 1.0 - (0.5 if ext_or_div else 0.0)


def crop_splice(splice: np.ndarray, xy, radius: float) -> np.ndarray | None:
    """The contiguous stretch of ``splice`` within ``radius`` of ``xy`` around its closest point."""
    d = np.hypot(*(splice - np.asarray(xy)[:2]).T)
    i = int(np.argmin(d))
    if d[i] > radius:
        return None
    a = i
    while a > 0 and d[a - 1] <= radius:
        a -= 1
    b = i
    while b < len(splice) - 1 and d[b + 1] <= radius:
        b += 1
    return splice[a:b + 1]


def _same(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Two crops are one splice when each one's mean distance to the other is below ``tol``
    (8.10.2's dedupe; the closest distances by the numba brute force, the same values as a
    k-d tree's on these ~100-point crops, without building two trees per pair)."""
    if abs(len(a) - len(b)) > max(3, 0.1 * len(a)):     # the cheap half of the test first
        return False
    a = np.ascontiguousarray(a, np.float64)
    b = np.ascontiguousarray(b, np.float64)
    _, da = K.closest_indices(a, b)
    _, db = K.closest_indices(b, a)
    return max(float(da.mean()), float(db.mean())) < tol


def choose_splices(splices, pose, params: LocalizeConfig = LocalizeConfig()) -> list[np.ndarray]:
    """Splices for localizing near ``pose`` under the neighbourhood rule (8.10.2)."""
    out: list[np.ndarray] = []
    for s in splices:
        c = crop_splice(np.asarray(s, float), pose, params.crop_radius)
        if c is None or len(c) < 3 or np.sum(np.hypot(*np.diff(c, axis=0).T)) < params.min_splice_len:
            continue
        if any(_same(c, o, params.dedupe_dist) for o in out):
            continue
        out.append(c)
    return out


def initial_arcs(host: Curve, pred_pose, ref, params: LocalizeConfig, spaced: bool = True) -> tuple[list[float], float]:
    arc0, dth0 = utheta_from_pose(host, pred_pose, ref)
    if not spaced:
        return [arc0], dth0
    arcs = [arc0]
    n = int(params.init_radius / params.init_spacing)
    for j in range(1, n + 1):
        for sgn in (1, -1):
            arcs.append(arc0 + sgn * j * params.init_spacing)
    return arcs, dth0


def evaluate(host, curve, pose, pred_pose, splice_index: int, arc: float, res_cost: float,
             icp: ICPConfig, div: DivergenceConfig, loc: LocalizeConfig, allow_extension: bool) -> Candidate:
    """Metrics, filter and utility of 8.10.5 for ``curve`` placed at ``pose`` on ``host``."""
    ov = compare(host, curve, pose, icp, div)
    kind = divergence_kind(host, curve, pose, div, icp)
    pos_dist = float(np.hypot(pose[0] - pred_pose[0], pose[1] - pred_pose[1]))
    ang_dist = abs(float(wrap_angle(pose[2] - pred_pose[2])))
    ext_div = kind != CONTAINED
    ang = ov.ang_diff if math.isfinite(ov.ang_diff) else math.pi
    u = utility(ang, ov.contig_frac, pos_dist, ext_div)
    reason = None
    if kind == EXTENDING and not allow_extension:
        reason = "extension"
    elif kind == DIVERGING and not allow_extension:
        reason = "divergence"
    elif ov.contig_frac <= loc.min_contig_frac:
        reason = "contiguity"
    elif pos_dist >= loc.max_pos_dist:
        reason = "position"
    elif ang > loc.max_ang_diff:
        reason = "angle"
    return Candidate(np.asarray(pose, float), splice_index, float(arc), float(res_cost), ov.n_matches, ov.contig_frac,
                     ang, ov.overlap_sum, pos_dist, ang_dist, kind, u, reason)


def localize(curve: np.ndarray, pred_pose, splices, *, icp: ICPConfig = ICPConfig(),
             div: DivergenceConfig = DivergenceConfig(), loc: LocalizeConfig = LocalizeConfig(),
             params: LocalizeConfig = LocalizeConfig(), spaced: bool = True, neighbourhood: bool = True,
             allow_extension: bool = False, motion_prior: bool = False) -> list[Candidate]:
    """ICP of ``curve`` (points in its own frame, the node's GPAC frame) on each splice (world)
    from initial poses near ``pred_pose`` (world); every result evaluated (8.10.5).

    ``motion_prior``: every ICP carries the Gaussian motion prior of 8.6 about ``pred_pose``
    (σ = ``params.prior_sigma_arc`` / ``prior_sigma_theta``) as a MAP term, so in a featureless
    pipe the fit stays near the prediction along the pipe and the overlap sets the heading."""
    pred_pose = np.asarray(pred_pose, float)
    # the node curve and each host as given, their tangents computed once for every start's ICP
    # and evaluation (the arrays curve_arrays would give each call)
    curve = ExactCurve(curve_arrays(np.asarray(curve, float), "source")[0])
    hosts = choose_splices(splices, pred_pose, params) if neighbourhood else [np.asarray(s, float) for s in splices]
    _, ref = reference_point(curve)
    out = []
    for si, h in enumerate(hosts):
        host = Curve(h, spline=False, samples=len(h))
        exact = None          # made (and checked, as compare checks it) at the first evaluation
        arcs, dth0 = initial_arcs(host, pred_pose, ref, params, spaced)
        kw = {}
        if motion_prior:
            kw = dict(prior=pred_pose, prior_sigma=(params.prior_sigma_arc, params.prior_sigma_arc,
                                                    params.prior_sigma_theta))
        for a0 in arcs:
            init = pred_pose if a0 == arcs[0] else pose_from_utheta(host, a0, dth0, ref)
            r: ICPResult = icp_full(host, curve, init, cfg=icp, **kw)
            arc = utheta_from_pose(host, r.pose, ref)[0]
            if r.n_matches == 0:
                continue
            if exact is None:
                exact = ExactCurve(curve_arrays(h, "curve_a")[0])
            out.append(evaluate(exact, curve, r.pose, pred_pose, si, arc, r.cost, icp, div, loc, allow_extension))
    return out


def best(cands: list[Candidate], params: LocalizeConfig | None = None, motion: bool = False) -> Candidate | None:
    """Sort by utility and take the best unrejected result (8.10.5). With ``motion`` (motion
    estimation, 8.6) the utility is biased by a Gaussian of the distance from the motion
    prediction and fits beyond ``motion_gate`` are refused: along a featureless pipe ICP slides
    freely and the odometry is the better estimate."""
    ok = [c for c in cands if c.rejected is None]
    if motion:
        p = params or LocalizeConfig()
        ok = [c for c in ok if c.ang_dist <= p.motion_gate_theta and c.pos_dist <= p.motion_gate]
        if not ok:
            return None
        return max(ok, key=lambda c: (c.utility - 0.5 * (c.pos_dist / p.motion_sigma) ** 2
                                      - 0.5 * (c.ang_dist / p.motion_sigma_theta) ** 2, -c.pos_dist))
    if not ok:
        return None
    return max(ok, key=lambda c: (c.utility, -c.pos_dist))


def motion_fit(curve, pred_pose, splices, cfg, params: LocalizeConfig = LocalizeConfig(),
               motion_prior: bool = True) -> Candidate | None:
    """MOTIONONSKELETONS (Algorithm 11): one ICP of ``curve`` on every splice from the motion
    prediction ``pred_pose`` with the 8.6 prior, extensions allowed (at the frontier every fit
    extends the map), the best by :func:`best` with the motion gate; None if none passes.
    ``motion_prior`` False drops the 8.6 term inside the ICP (the gate stays). ``cfg`` is the :class:`~mhmap.config.MhmapConfig` (its icp / divergence / localization)."""
    cands = localize(curve, pred_pose, splices, icp=cfg.mapping.icp, div=cfg.mapping.divergence, loc=cfg.mapping.localize,
                     params=params, spaced=False, neighbourhood=True, allow_extension=True, motion_prior=motion_prior)
    return best(cands, params, motion=True)


def contained_fit(curve, pose, splices, cfg, params: LocalizeConfig = LocalizeConfig(),
                  motion_prior: bool = True) -> Candidate | None:
    """8.10 localization of a node contained in the map: ICP from spaced initial poses about
    ``pose`` with the 8.6 prior, extensions and divergences rejected, the best by :func:`best`
    with the motion gate; None if none passes."""
    cands = localize(curve, pose, splices, icp=cfg.mapping.icp, div=cfg.mapping.divergence, loc=cfg.mapping.localize,
                     params=params, spaced=True, neighbourhood=True, allow_extension=False, motion_prior=motion_prior)
    return best(cands, params, motion=True)

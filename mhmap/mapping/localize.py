"""Localization of a pose on the skeleton map (section 8.10) and motion on all splices
(Algorithm 11).

Steps of 8.10.1: (1) choose the splices (8.10.2), (2) spaced initial poses on each (8.10.3),
(3) ICP in (u, θ) from each (:func:`mhmap.mapping.icp.icp_utheta`), (4) collate, filter and
score (8.10.5), (5) keep the best.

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

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..config import DivergenceConfig, ICPConfig, LocalizeConfig
from ..geometry.curves import Curve
from ..geometry.poses import wrap_angle
from .divergence import compute_divergence
from .icp import ICPResult, icp_full, icp_utheta, pose_from_utheta, reference_point, utheta_from_pose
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
    along_dist: float = math.nan  # |offset from the prediction| along the host tangent [m]
    across_dist: float = math.nan  # ... and across it [m]
    host_turn: float = 0.0         # tangent range of the host near the prediction [rad]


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
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return max(float(da.mean()), float(db.mean())) < tol and abs(len(a) - len(b)) <= max(3, 0.1 * len(a))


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


def evaluate(host: np.ndarray, curve: np.ndarray, pose, pred_pose, splice_index: int, arc: float, res_cost: float,
             icp: ICPConfig, div: DivergenceConfig, loc: LocalizeConfig, allow_extension: bool,
             bend_radius: float | None = None) -> Candidate:
    """Metrics, filter and utility of 8.10.5 for ``curve`` placed at ``pose`` on ``host``; with
    ``bend_radius`` also the along/across split and host turn of the bend-aware gate."""
    ov = compare(host, curve, pose, icp, div)
    dv = compute_divergence(host, curve, pose, div, icp)
    pos_dist = float(np.hypot(pose[0] - pred_pose[0], pose[1] - pred_pose[1]))
    ang_dist = abs(float(wrap_angle(pose[2] - pred_pose[2])))
    ext_div = dv.is_extension or dv.is_divergence
    ang = ov.ang_diff if math.isfinite(ov.ang_diff) else math.pi
    u = utility(ang, ov.contig_frac, pos_dist, ext_div)
    reason = None
    if dv.is_extension and not allow_extension:
        reason = "extension"
    elif dv.is_divergence and not allow_extension:
        reason = "divergence"
    elif ov.contig_frac <= loc.min_contig_frac:
        reason = "contiguity"
    elif pos_dist >= loc.max_pos_dist:
        reason = "position"
    elif ang > loc.max_ang_diff:
        reason = "angle"
    c = Candidate(np.asarray(pose, float), splice_index, float(arc), float(res_cost), ov.n_matches, ov.contig_frac,
                  ang, ov.overlap_sum, pos_dist, ang_dist, dv.kind, u, reason)
    if bend_radius is None:       # the bend-aware gate is off: no along/across split needed
        return c
    along, across = split_offset(host, pose, pred_pose)
    return dataclasses.replace(c, along_dist=along, across_dist=across,
                               host_turn=host_turn(host, pred_pose, bend_radius))


def curve_turn(curve: np.ndarray, smooth: float = 0.1) -> float:
    """Range of the tangent along a node's own curve [rad], after averaging tangents over
    ``smooth`` metres: the bend the body lies in (at the frontier the host has not seen it yet)."""
    pts = np.asarray(curve, float)[:, :2]
    d = np.diff(pts, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    d, seg = d[seg > 0], seg[seg > 0]
    if len(d) < 3:
        return 0.0
    a = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    k = max(1, int(round(smooth / max(float(np.median(seg)), 1e-9))))
    if len(a) > k:
        a = np.convolve(a, np.ones(k) / k, mode="valid")
    return float(a.max() - a.min())


def host_turn(host: np.ndarray, xy, radius: float) -> float:
    """Range of the host's (unwrapped) tangent over its stretch within ``radius`` of ``xy``
    [rad]: ~0 on a straight pipe, the bend angle where the host bends nearby."""
    c = crop_splice(np.asarray(host, float), xy, radius)
    if c is None or len(c) < 3:
        return 0.0
    d = np.diff(c, axis=0)
    a = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    return float(a.max() - a.min())


def split_offset(host: np.ndarray, pose, pred_pose) -> tuple[float, float]:
    """|Offset of ``pose`` from ``pred_pose``| along and across the host's tangent at the host
    point closest to the prediction (positions only)."""
    h = np.asarray(host, float)
    q = np.asarray(pred_pose, float)[:2]
    i = int(np.argmin(np.hypot(*(h - q).T)))
    a, b = h[max(i - 1, 0)], h[min(i + 1, len(h) - 1)]
    t = b - a
    n = float(np.hypot(*t))
    d = np.asarray(pose, float)[:2] - q
    if n == 0.0:
        return float(np.hypot(*d)), 0.0
    t = t / n
    return abs(float(d @ t)), abs(float(d[0] * t[1] - d[1] * t[0]))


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
    curve = np.asarray(curve, float)
    hosts = choose_splices(splices, pred_pose, params) if neighbourhood else [np.asarray(s, float) for s in splices]
    _, ref = reference_point(curve)
    out = []
    bends = params.bend_turn is not None
    own_turn = curve_turn(curve) if bends else 0.0
    for si, h in enumerate(hosts):
        host = Curve(h, spline=False, samples=len(h))
        arcs, dth0 = initial_arcs(host, pred_pose, ref, params, spaced)
        kw = {}
        if motion_prior and params.full_pose:
            kw = dict(prior=pred_pose, prior_sigma=(params.prior_sigma_arc, params.prior_sigma_arc,
                                                    params.prior_sigma_theta))
        elif motion_prior:
            kw = dict(prior=(arcs[0], dth0), prior_sigma=(params.prior_sigma_arc, params.prior_sigma_theta))
        for a0 in arcs:
            if params.full_pose:
                init = pred_pose if a0 == arcs[0] else pose_from_utheta(host, a0, dth0, ref)
                r: ICPResult = icp_full(host, curve, init, cfg=icp, **kw)
                arc = utheta_from_pose(host, r.pose, ref)[0]
            else:
                r = icp_utheta(host, curve, arc0=a0, dtheta0=dth0, cfg=icp, **kw)
                arc = r.arc
            if r.n_matches == 0:
                continue
            c = evaluate(h, curve, r.pose, pred_pose, si, arc, r.cost, icp, div, loc, allow_extension,
                         params.bend_radius if bends else None)
            out.append(dataclasses.replace(c, host_turn=max(c.host_turn, own_turn)) if bends else c)
    return out


def best(cands: list[Candidate], params: LocalizeConfig | None = None, motion: bool = False) -> Candidate | None:
    """Sort by utility and take the best unrejected result (8.10.5). With ``motion`` (motion
    estimation, 8.6) the utility is biased by a Gaussian of the distance from the motion
    prediction and fits beyond ``motion_gate`` are refused: along a featureless pipe ICP slides
    freely and the odometry is the better estimate."""
    ok = [c for c in cands if c.rejected is None]
    if motion:
        p = params or LocalizeConfig()
        bend = lambda c: p.bend_turn is not None and c.host_turn > p.bend_turn

        def gated(c) -> bool:
            if bend(c):
                return (c.ang_dist <= p.bend_gate_theta and c.along_dist <= p.motion_gate
                        and c.across_dist <= p.bend_gate_across)
            return c.ang_dist <= p.motion_gate_theta and c.pos_dist <= p.motion_gate

        def pos_pen(c) -> float:
            if bend(c):
                return 0.5 * (c.along_dist / p.motion_sigma) ** 2 + 0.5 * (c.across_dist / p.bend_sigma_across) ** 2
            return 0.5 * (c.pos_dist / p.motion_sigma) ** 2

        ok = [c for c in ok if gated(c)]
        if not ok:
            return None
        return max(ok, key=lambda c: (c.utility - pos_pen(c) - 0.5 * (c.ang_dist / p.motion_sigma_theta) ** 2,
                                      -c.pos_dist))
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

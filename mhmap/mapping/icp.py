"""Curve ICP of section 6.2.2 with the generalized-ICP cost (eqs. 6.4–6.5), in full (x, y, θ)
form and in the (u, θ) form along a host curve used by the overlap function (6.2.1, Algorithm 6)
and by ``overlapAxis`` (6.3.2).

Each iteration (section 6.2.2): match closest points both ways with the distance gate D and the
tangent gate (:func:`match`), then minimize the cost of eq. 6.5 over the pose with those matches
fixed; stop when the cost changes by less than ``ICPConfig.cost_tol`` between iterations, or
after ``max_iter`` iterations.

The inner minimization is chosen by ``method``:

* ``"gn"`` (default): Levenberg–Marquardt / Gauss-Newton steps with analytic Jacobians, the
  generalized-ICP weights (C_a + R C_b Rᵀ)⁻¹ held fixed within an iteration; the whole loop
  runs in one numba call (:func:`mhmap.mapping.kernels.icp_gn`). It also stops (not
  converged) on an exact 2-cycle of the match set, which noisy curves produce and which
  otherwise runs to ``max_iter`` without changing the pose by more than micrometres.
* ``"gn_ref"``: the same loop in plain numpy (:mod:`mhmap.mapping.kernels_ref`), for tests and
  the benchmark's speed ratio.
* ``"nm"``: scipy Nelder-Mead on the exact eq. 6.5 cost (weights re-evaluated with θ), the
  original implementation; 10–20× slower.

Decisions (not fixed by the text):

* **Tangent comparison.** Tangents are compared modulo π by default
  (``ICPConfig.directed_tangents = False``): skeleton splices and medial axes have no intrinsic
  direction (a terminal-to-terminal path may run either way), and the cost of eq. 6.5 is itself
  blind to direction. Set ``directed_tangents=True`` to compare modulo 2π when both curves are
  known to run the same way (e.g. two tail→head spatial curves).
* **Covariance.** Eq. 6.4 prints the rotation once; the covariance used is the symmetric
  R(ε) diag(0.05, 0.001) R(ε)ᵀ of generalized ICP.
* **(u, θ) pose.** ``u`` is arc length in metres along the host (as ``Curve.point_at``), θ the
  heading offset of the source curve's reference tangent from the host tangent at u. The host
  heading is interpolated between the sampled tangents (smooth in u) and the host is extended
  straight past its ends so a curve can be placed partly beyond them (extension).
* Pairs involving an end point of either curve are left out of the minimization
  (:func:`interior_pairs`): otherwise the part of a curve that runs past the other's end is
  tied to that end point and drags the fit back (about 8 cm on a 0.6 m extension in tests).
* The reported ``cost``/``n_matches`` are re-evaluated with fresh matches (all pairs, as the
  overlap metrics count them) at the final pose.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ..config import ICPConfig
from ..geometry.curves import Curve, tangent_angles
from ..geometry.poses import compose, inverse, wrap_angle
from . import kernels as K
from . import kernels_ref as KR
from ..errors import MhmapError

METHODS = ("gn", "gn_ref", "nm")


class ICPError(MhmapError, ValueError):
    pass


@dataclass(frozen=True)
class ICPResult:
    """Outcome of one ICP run. ``pose`` = (x, y, θ) of the source curve's frame in the target
    (host) frame. ``arc``/``dtheta`` are set by :func:`icp_utheta` only."""
    pose: np.ndarray
    cost: float
    n_matches: int
    iterations: int
    converged: bool
    arc: float | None = None
    dtheta: float | None = None


def curve_arrays(curve, name: str = "curve") -> tuple[np.ndarray, np.ndarray]:
    """(points, tangent angles) of a :class:`Curve` or an ordered (n, 2) point array."""
    if isinstance(curve, Curve):
        return np.ascontiguousarray(curve.points, np.float64), np.ascontiguousarray(curve.angles, np.float64)
    pts = np.asarray(curve, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ICPError(f"{name}: expected an (n, 2) point array with n >= 2, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ICPError(f"{name}: points contain non-finite values")
    return np.ascontiguousarray(pts), np.ascontiguousarray(tangent_angles(pts), np.float64)


def as_curve(curve, name: str = "host") -> Curve:
    """A :class:`Curve` for ``curve``; arrays become polyline curves resampled with as many points."""
    if isinstance(curve, Curve):
        return curve
    pts, _ = curve_arrays(curve, name)
    return Curve(pts, spline=False, samples=len(pts))


def tangent_period(cfg: ICPConfig) -> float:
    return 2.0 * math.pi if cfg.directed_tangents else math.pi


def transform(pose, pts, angles) -> tuple[np.ndarray, np.ndarray]:
    """Points and tangents given in frame ``pose`` expressed in the parent frame."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(th), math.sin(th)
    out = np.empty_like(pts)
    out[:, 0] = x + c * pts[:, 0] - s * pts[:, 1]
    out[:, 1] = y + s * pts[:, 0] + c * pts[:, 1]
    return out, angles + th


def match(a, ang_a, b, ang_b, cfg: ICPConfig = ICPConfig()) -> np.ndarray:
    """Bidirectional gated closest-point pairs (i_a, i_b) of section 6.2.2 (curves in one frame)."""
    return K.match_pairs(a, ang_a, b, ang_b, cfg.match_dist, cfg.angle_gate, tangent_period(cfg))


def interior_pairs(pairs: np.ndarray, na: int, nb: int) -> np.ndarray:
    """Pairs whose points are not an end point of either curve. A point beyond a curve's end has
    that end point as its closest point; such boundary pairs pull a partially overlapping curve
    back towards full overlap, so ICP drops them (the overlap metrics keep them)."""
    ia, ib = pairs[:, 0], pairs[:, 1]
    keep = (ia > 0) & (ia < na - 1) & (ib > 0) & (ib < nb - 1)
    return pairs[keep]


def cost_at(a, ang_a, b, ang_b, pose, cfg: ICPConfig = ICPConfig()) -> tuple[float, int]:
    """Eq. 6.5 cost and match count of source ``b`` (own frame) placed at ``pose`` on ``a``
    (one numba call: :func:`mhmap.mapping.kernels.placed_cost`)."""
    p = np.ascontiguousarray(pose, np.float64).reshape(3)
    cost, n = K.placed_cost(a, ang_a, b, ang_b, p, float(cfg.match_dist), float(cfg.angle_gate),
                            float(tangent_period(cfg)), float(cfg.cov_along), float(cfg.cov_across))
    return float(cost), int(n)


_NM_STEP = np.array([0.05, 0.05, 0.05])


def _run(a, ang_a, b, ang_b, to_pose, params0, steps, cfg: ICPConfig) -> tuple[np.ndarray, int, bool]:
    """Generic ICP loop over a parameter vector mapped to a pose by ``to_pose``."""
    params = np.asarray(params0, np.float64).copy()
    prev = None
    converged = False
    it = 0
    simplex_base = np.diag(steps)
    for it in range(1, cfg.max_iter + 1):
        pose = to_pose(params)
        tb, tang = transform(pose, b, ang_b)
        pairs = interior_pairs(match(a, ang_a, tb, tang, cfg), len(a), len(b))
        if len(pairs) == 0:
            break

        def f(p, pairs=pairs):
            return K.gicp_cost(a, ang_a, b, ang_b, to_pose(p), pairs, cfg.cov_along, cfg.cov_across)

        simplex = np.vstack([params, params + simplex_base])
        res = minimize(f, params, method="Nelder-Mead",
                       options={"initial_simplex": simplex, "xatol": 1e-6, "fatol": cfg.cost_tol * 0.1,
                                "maxiter": 400})
        params = res.x
        cost = float(res.fun)
        if prev is not None and abs(prev - cost) < cfg.cost_tol:
            converged = True
            break
        prev = cost
    return params, it, converged


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ICPError(f"ICP method {method!r}: expected one of {', '.join(METHODS)}")


_EMPTY = np.zeros(0, np.float64)


def _gn(method, a, ang_a, b, ang_b, starts, mode, host_dist, host_ang, inv_ref, cfg: ICPConfig,
        prior0=None, prior_w=None):
    """GN/LM ICP loop from each row of ``starts`` via the numba kernel or its numpy twin, with
    the MAP motion prior ``prior_w`` = 1/σ² about ``prior0`` when given."""
    mod = K if method == "gn" else KR
    starts = np.ascontiguousarray(starts, np.float64)
    k = starts.shape[1]
    p0 = np.zeros(k) if prior0 is None else np.ascontiguousarray(prior0, np.float64).reshape(k)
    pw = np.zeros(k) if prior_w is None else np.ascontiguousarray(prior_w, np.float64).reshape(k)
    return mod.icp_gn_many_prior(a, ang_a, b, ang_b, starts, mode, host_dist,
                                 host_ang, np.ascontiguousarray(inv_ref, np.float64), float(cfg.match_dist),
                                 float(cfg.angle_gate), float(tangent_period(cfg)), float(cfg.cov_along),
                                 float(cfg.cov_across), int(cfg.max_iter), float(cfg.cost_tol), p0, pw)


def prior_weights(prior_sigma, k: int, method: str) -> np.ndarray | None:
    """1/σ² per parameter from ``prior_sigma`` (k values; None = no prior; an entry of 0 or inf
    = no prior on that parameter). The prior needs a GN method."""
    if prior_sigma is None:
        return None
    sig = np.asarray(prior_sigma, np.float64).reshape(-1).tolist()     # a few floats: plain Python is faster
    if len(sig) != k or any(math.isnan(v) or v < 0 for v in sig):
        raise ICPError(f"prior_sigma: expected {k} non-negative σ values, got {prior_sigma!r}")
    if method == "nm":
        raise ICPError("prior_sigma: the motion prior is implemented for method 'gn'/'gn_ref' only")
    return np.array([1.0 / (v * v) if 0 < v < math.inf else 0.0 for v in sig])


def icp_full(target, source, init_pose=(0.0, 0.0, 0.0), cfg: ICPConfig = ICPConfig(), *,
             method: str = "gn", prior=None, prior_sigma=None) -> ICPResult:
    """ICP over the full pose (x, y, θ) of ``source`` (given in its own frame) on ``target``.
    ``method``: ``"gn"`` (numba Gauss-Newton/LM), ``"gn_ref"`` (its numpy twin) or ``"nm"``
    (Nelder-Mead), see the module docstring.

    ``prior_sigma`` = (σx, σy, σθ) adds the Gaussian motion prior of section 8.6 as a MAP term
    Σ ((p − p0)/σ)² to the cost, about ``prior`` (x, y, θ; default ``init_pose``). Off (None) by
    default."""
    _check_method(method)
    a, ang_a = curve_arrays(target, "target")
    b, ang_b = curve_arrays(source, "source")
    init = np.asarray(init_pose, np.float64).reshape(-1)
    if init.shape != (3,) or not np.all(np.isfinite(init)):
        raise ICPError(f"init_pose: expected finite (x, y, θ), got {init_pose!r}")

    def to_pose(p):
        return p

    pw = prior_weights(prior_sigma, 3, method)
    p0 = init if prior is None else np.asarray(prior, np.float64).reshape(3)
    if method == "nm":
        params, it, conv = _run(a, ang_a, b, ang_b, to_pose, init, _NM_STEP, cfg)
        pose = np.array([params[0], params[1], float(wrap_angle(params[2]))])
        cost, n = cost_at(a, ang_a, b, ang_b, pose, cfg)
    else:
        # the loop and the cost at its result in one call (kernels.icp_full_prior)
        mod = K if method == "gn" else KR
        pose, it, conv, cost, n = mod.icp_full_prior(
            a, ang_a, b, ang_b, init, float(cfg.match_dist), float(cfg.angle_gate), float(tangent_period(cfg)),
            float(cfg.cov_along), float(cfg.cov_across), int(cfg.max_iter), float(cfg.cost_tol), p0,
            np.zeros(3) if pw is None else pw)
    return ICPResult(pose=pose, cost=float(cost) if n else math.inf, n_matches=int(n), iterations=int(it),
                     converged=bool(conv))


# ---------------------------------------------------------------- (u, θ) form, section 6.2.1

def unwrapped_angles(host: Curve) -> np.ndarray:
    """``np.unwrap(host.angles)``, computed once per curve (curves are not changed after
    construction; host_frame is called per cost evaluation)."""
    u = host.__dict__.get("_unwrapped")
    if u is None:
        u = np.unwrap(host.angles)
        host._unwrapped = u
    return u


def host_frame(host: Curve, arc: float, unwrapped: np.ndarray | None = None) -> np.ndarray:
    """(x, y, heading) at arc length ``arc`` [m] on ``host``: position from ``Curve.point_at``,
    heading interpolated between sampled tangents; straight extension past either end.
    ``unwrapped`` = ``np.unwrap(host.angles)`` if already computed."""
    L = host.length
    ang = unwrapped_angles(host) if unwrapped is None else unwrapped
    if arc < 0.0:
        p = host.point_at(0.0)
        h = ang[0]
        return np.array([p[0] + arc * math.cos(h), p[1] + arc * math.sin(h), h])
    if arc > L:
        p = host.point_at(L)
        h = ang[-1]
        e = arc - L
        return np.array([p[0] + e * math.cos(h), p[1] + e * math.sin(h), h])
    p = host.point_at(arc)
    return np.array([p[0], p[1], float(np.interp(arc, host.dist, ang))])


def reference_point(curve, ref_index: int | None = None) -> tuple[int, np.ndarray]:
    """Index and (x, y, tangent) of the source curve's reference point: by default the point
    closest to its frame origin (Algorithm 6)."""
    pts, ang = curve_arrays(curve, "source")
    if ref_index is None:
        ref_index = int(np.argmin(np.sum(pts * pts, axis=1)))
    if not 0 <= ref_index < len(pts):
        raise ICPError(f"ref_index {ref_index} outside the source curve's {len(pts)} points")
    return ref_index, np.array([pts[ref_index, 0], pts[ref_index, 1], ang[ref_index]])


def pose_from_utheta(host: Curve, arc: float, dtheta: float, ref: np.ndarray,
                     unwrapped: np.ndarray | None = None) -> np.ndarray:
    """Pose of the source frame when its reference point ``ref`` (x, y, tangent in the source
    frame) sits at arc ``arc`` of the host with heading offset ``dtheta``."""
    h = host_frame(host, arc, unwrapped)
    h[2] = h[2] + dtheta
    return compose(h, inverse(ref))


def utheta_from_pose(host: Curve, pose, ref: np.ndarray) -> tuple[float, float]:
    """(arc, dtheta) of a source-frame pose: the host point closest to the placed reference."""
    p = compose(np.asarray(pose, float), ref)
    _, arc, _ = host.closest(p[:2])
    return float(arc), float(wrap_angle(p[2] - host_frame(host, arc)[2]))


def _utheta_prior(hc: Curve, ref, prior, default) -> np.ndarray:
    """(u0, θ0) of a prior given as (u, θ), as a source-frame pose (x, y, θ), or None (default)."""
    if prior is None:
        return np.asarray(default, np.float64)
    pr = np.asarray(prior, np.float64).reshape(-1)
    if pr.shape == (3,):
        return np.array(utheta_from_pose(hc, pr, ref))
    if pr.shape != (2,) or not np.all(np.isfinite(pr)):
        raise ICPError(f"prior: expected (u, θ) or a pose (x, y, θ), got {prior!r}")
    return pr


def icp_utheta(host, source, init_pose=None, *, arc0: float | None = None, dtheta0: float = 0.0,
               ref_index: int | None = None, cfg: ICPConfig = ICPConfig(), method: str = "gn",
               prior=None, prior_sigma=None) -> ICPResult:
    """ICP in the 2-parameter (u, θ) form along ``host`` (section 6.2.1).

    Give either ``init_pose`` (the source frame's pose guess in the host frame; converted to
    (u, θ) through the host point closest to the placed reference point) or ``arc0`` (metres)
    with ``dtheta0``. ``method`` as in :func:`icp_full`; the GN forms get ∂pose/∂(u, θ) by the
    chain rule through the host frame at arc u (:func:`mhmap.mapping.kernels.host_pose_jac`).

    ``prior_sigma`` = (σ_u, σ_θ) adds the Gaussian motion prior of section 8.6 ("bias likelihood
    with Gaussian curve representing motion estimated from last best pose") as the MAP term
    (u − u0)²/σ_u² + (θ − θ0)²/σ_θ², about ``prior`` ((u0, θ0), or a source-frame pose
    converted like ``init_pose``; default the start). Off (None) by default. In a featureless
    pipe u is otherwise free (the fit slides along the host); the prior holds it near the
    motion estimate while the overlap still sets θ."""
    if arc0 is None:
        if init_pose is None:
            raise ICPError("icp_utheta: give init_pose or arc0")
        start = np.asarray(init_pose, float).reshape(1, 3)     # converted to (u, θ) by icp_utheta_many
    else:
        if not (math.isfinite(arc0) and math.isfinite(dtheta0)):
            raise ICPError(f"icp_utheta: non-finite start (arc0={arc0}, dtheta0={dtheta0})")
        start = np.array([[arc0, dtheta0]], float)
    return icp_utheta_many(host, source, start, ref_index=ref_index, cfg=cfg, method=method,
                           prior=prior, prior_sigma=prior_sigma)[0]


def _utheta_result(a, ang_a, b, ang_b, to_pose, params, it, conv, cfg) -> ICPResult:
    pose = to_pose(params)
    cost, n = cost_at(a, ang_a, b, ang_b, pose, cfg)
    return ICPResult(pose=pose, cost=cost if n else math.inf, n_matches=n, iterations=it, converged=conv,
                     arc=float(params[0]), dtheta=float(wrap_angle(params[1])))


def icp_utheta_many(host, source, inits, *, ref_index: int | None = None, cfg: ICPConfig = ICPConfig(),
                    method: str = "gn", prior=None, prior_sigma=None) -> list[ICPResult]:
    """:func:`icp_utheta` of one source on one host from several starts. ``inits`` = (k, 2)
    rows (arc0 [m], dtheta0) — or (k, 3) rows of source-frame pose guesses, converted as in
    :func:`icp_utheta`. With ``method="gn"`` all starts run in one numba call; the results
    equal k separate :func:`icp_utheta` calls. ``prior``/``prior_sigma`` as in
    :func:`icp_utheta`, one prior for all starts (default centre: the first start)."""
    _check_method(method)
    hc = as_curve(host, "host")
    a, ang_a = hc.points, hc.angles
    b, ang_b = curve_arrays(source, "source")
    _, ref = reference_point(source, ref_index)
    starts = np.asarray(inits, np.float64)
    if starts.ndim != 2 or starts.shape[1] not in (2, 3) or not np.all(np.isfinite(starts)):
        raise ICPError(f"icp_utheta_many: inits must be a finite (k, 2) (arc, dtheta) or (k, 3) pose array, "
                       f"got shape {starts.shape}")
    if starts.shape[1] == 3:
        starts = np.array([utheta_from_pose(hc, p, ref) for p in starts]).reshape(-1, 2)
    unwrapped = unwrapped_angles(hc)
    inv_ref = inverse(ref)

    def to_pose(p):
        h = host_frame(hc, p[0], unwrapped)
        h[2] += p[1]
        return compose(h, inv_ref)

    pw = prior_weights(prior_sigma, 2, method)
    p0 = _utheta_prior(hc, ref, prior, starts[0]) if len(starts) else None
    if method == "nm":
        rows = [_run(a, ang_a, b, ang_b, to_pose, s, _NM_STEP[:2], cfg) for s in starts]
    else:
        ps, its, convs = _gn(method, a, ang_a, b, ang_b, starts, 1, hc.dist, unwrapped, inv_ref, cfg, p0, pw)
        rows = [(ps[k], int(its[k]), bool(convs[k])) for k in range(len(starts))]
    return [_utheta_result(a, ang_a, b, ang_b, to_pose, p, it, conv, cfg) for p, it, conv in rows]

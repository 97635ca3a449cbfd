"""Divergence classification of a curve against a host curve (section 7.1, COMPUTEDIVERGENCE,
Figure 7.3) and against a set of skeletons (section 7.2.3, getPointSoupDivergence).

Against one host (:func:`compute_divergence`), the new curve already placed in the host frame:

1. Every point of the new curve gets its closest host point.
2. A tip (first or last point) whose closest host point is a host end and which lies beyond
   that end (along the host's outward end tangent) by more than ``ext_tol`` *extends* the host.
3. Any other tip farther than DIV_DIST (0.3) from the host whose tangent differs from the host
   tangent at its closest point by more than DIV_ANG (π/6) *diverges*: the curve leaves the host
   sideways in its interior.
4. Diverging wins over extending, extending over contained.

Step 2 comes before 3 (the text tests divergence first): a curve leaving the host *past its end*,
even turning, runs off the end (the skeleton grows round a bend) rather than revealing a junction
inside it. The divergence point is found by walking from a diverging tip back along the curve to
the first point within the contiguity gate (0.2) of the host; its closest host point (index, arc,
xy) estimates where the branch leaves the host.

Against skeletons (:func:`point_soup_divergence`): all skeleton points form one soup (a scipy
KD-tree). Points of the curve farther than DIV_DIST from every skeleton are "far". A far tip
whose nearest soup point is a skeleton terminal extends; any other far tip diverges (distance
only, as in 7.2.3); a near tip at a terminal that lies more than ``ext_tol`` from it also extends.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.spatial import cKDTree

from ..config import DivergenceConfig, ICPConfig
from . import kernels as K
from .icp import curve_arrays, tangent_period, transform

CONTAINED, EXTENDING, DIVERGING = "contained", "extending", "diverging"


@dataclass(frozen=True)
class DivergencePoint:
    """Where the new curve leaves the host: ``tip`` ('start' | 'end') of the new curve that
    diverges, ``curve_index`` of the last on-host point walking from that tip, and the closest
    host point to it (``host_index``, ``host_arc`` [m], ``xy``). For point soups ``host_index``
    indexes the concatenated skeleton points and ``skeleton`` names the skeleton."""
    tip: str
    curve_index: int
    host_index: int
    host_arc: float
    xy: np.ndarray
    skeleton: int = 0


@dataclass(frozen=True)
class Divergence:
    kind: str                       # contained | extending | diverging
    points: tuple[DivergencePoint, ...]   # one per diverging tip
    extending_tips: tuple[str, ...]
    tip_dist: np.ndarray            # (2,) closest-host distance of the start and end tips
    tip_angle: np.ndarray           # (2,) tangent difference at the tips [rad] (nan for soups)
    dist: np.ndarray                # (n,) closest-host distance of every curve point
    far: np.ndarray                 # (n,) bool: farther than DIV_DIST from the host / every skeleton

    @property
    def is_extension(self) -> bool:
        return self.kind == EXTENDING

    @property
    def is_divergence(self) -> bool:
        return self.kind == DIVERGING



def _make(kind, points, ext, tip_dist, tip_angle, dist, far) -> Divergence:
    return Divergence(kind, tuple(points), tuple(ext), np.asarray(tip_dist, float), np.asarray(tip_angle, float),
                      dist, far)


def _kind(diverging, extending) -> str:
    return DIVERGING if diverging else EXTENDING if extending else CONTAINED


def _walk_in(dist, tip_k: int, gate: float) -> int:
    order = range(len(dist)) if tip_k == 0 else range(len(dist) - 1, -1, -1)
    for i in order:
        if dist[i] <= gate:
            return i
    return int(np.argmin(dist))


def _beyond_end(tip, host, j) -> float:
    """Signed distance of ``tip`` past host end ``j`` (0 or n−1) along the outward tangent."""
    if j == 0:
        out = host[0] - host[1]
    else:
        out = host[-1] - host[-2]
    nrm = math.hypot(out[0], out[1])
    if nrm == 0.0:
        return 0.0
    return float(np.dot(tip - host[j], out / nrm))


def compute_divergence(host, curve, pose=(0.0, 0.0, 0.0), cfg: DivergenceConfig = DivergenceConfig(),
                       icp: ICPConfig = ICPConfig(), ext_tol: float | None = None) -> Divergence:
    """Classify ``curve`` (its frame at ``pose`` in the host frame) as contained / extending /
    diverging on ``host`` (section 7.1). ``ext_tol`` [m] defaults to half the host's mean spacing."""
    h, ang_h = curve_arrays(host, "host")
    c0, ang_c0 = curve_arrays(curve, "curve")
    c, ang_c = transform(np.asarray(pose, float), c0, ang_c0)
    idx, dist = K.closest_indices(c, h)
    host_arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(h, axis=0).T))])
    if ext_tol is None:
        ext_tol = 0.5 * host_arc[-1] / (len(h) - 1)
    period = tangent_period(icp)
    nh = len(h)
    points, ext, tip_d, tip_a = [], [], [], []
    for tip_k, name in ((0, "start"), (len(c) - 1, "end")):
        j = int(idx[tip_k])
        dang = abs(float(K.wrap_period(ang_c[tip_k] - ang_h[j], period)))
        tip_d.append(float(dist[tip_k]))
        tip_a.append(dang)
        if j in (0, nh - 1) and _beyond_end(c[tip_k], h, j) > ext_tol:
            ext.append(name)
        elif dist[tip_k] > cfg.div_dist and dang > cfg.div_ang:
            k = _walk_in(dist, tip_k, cfg.contig_gate)
            hj = int(idx[k])
            points.append(DivergencePoint(name, int(k), hj, float(host_arc[hj]), h[hj].copy()))
    return _make(_kind(points, ext), points, ext, tip_d, tip_a, dist, dist > cfg.div_dist)


_KINDS = (CONTAINED, EXTENDING, DIVERGING)


def divergence_kind(host, curve, pose=(0.0, 0.0, 0.0), cfg: DivergenceConfig = DivergenceConfig(),
                    icp: ICPConfig = ICPConfig(), ext_tol: float | None = None) -> str:
    """The ``kind`` of :func:`compute_divergence` alone (one numba call:
    :func:`mhmap.mapping.kernels.divergence_code`), for callers that need no divergence point."""
    h, ang_h = curve_arrays(host, "host")
    c0, ang_c0 = curve_arrays(curve, "curve")
    code = K.divergence_code(h, ang_h, c0, ang_c0, np.ascontiguousarray(pose, np.float64).reshape(3),
                             float(cfg.div_dist), float(cfg.div_ang), float(tangent_period(icp)),
                             -1.0 if ext_tol is None else float(ext_tol))
    return _KINDS[int(code)]


def _polylines(skeleton) -> list[np.ndarray]:
    """A skeleton as a list of (n, 2) polylines (an (n, 2) array is one polyline)."""
    if isinstance(skeleton, np.ndarray) and skeleton.ndim == 2:
        return [np.asarray(skeleton, float)]
    out = [np.asarray(p, float) for p in skeleton]
    for k, p in enumerate(out):
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 1:
            raise ValueError(f"skeleton polyline {k}: expected (n, 2) points, got shape {p.shape}")
    return out


def default_terminals(skeletons, merge_dist: float) -> np.ndarray:
    """Polyline endpoints farther than ``merge_dist`` from every other polyline of the map
    (endpoints shared by polylines, i.e. joints of a skeleton tree, are not terminals)."""
    lines = [p for s in skeletons for p in _polylines(s)]
    ends = []
    for k, p in enumerate(lines):
        others = [q for m, q in enumerate(lines) if m != k]
        other = np.concatenate(others) if others else np.empty((0, 2))
        for e in (p[0], p[-1]):
            if len(other) == 0 or np.min(np.hypot(*(other - e).T)) > merge_dist:
                ends.append(e)
    return np.unique(np.array(ends).reshape(-1, 2), axis=0)


def point_soup_divergence(curve, skeletons: Sequence, terminals=None, cfg: DivergenceConfig = DivergenceConfig(),
                          ext_tol: float = 0.05, term_tol: float | None = None) -> Divergence:
    """Divergence of ``curve`` (global frame) from a set of skeletons (section 7.2.3).

    ``skeletons``: sequence of skeletons, each an (n, 2) polyline or a list of them.
    ``terminals``: (k, 2) global terminals; default :func:`default_terminals`. A tip "is at a
    terminal" when its nearest soup point lies within ``term_tol`` (default merge_dist / 2) of one.
    ``Divergence.far`` marks the curve points farther than DIV_DIST from every skeleton."""
    c, _ = curve_arrays(curve, "curve")
    if len(skeletons) == 0:
        raise ValueError("point_soup_divergence: no skeletons given")
    owners, pts = [], []
    for si, s in enumerate(skeletons):
        for p in _polylines(s):
            pts.append(p)
            owners.append(np.full(len(p), si))
    soup = np.concatenate(pts)
    owner = np.concatenate(owners)
    if terminals is None:
        terminals = default_terminals(skeletons, cfg.merge_dist)
    terminals = np.asarray(terminals, float).reshape(-1, 2)
    if term_tol is None:
        term_tol = 0.5 * cfg.merge_dist
    tree = cKDTree(soup)
    dist, idx = tree.query(c)
    far = dist > cfg.div_dist
    points, ext, tip_d = [], [], []
    for tip_k, name in ((0, "start"), (len(c) - 1, "end")):
        q = soup[idx[tip_k]]
        at_term = len(terminals) > 0 and np.min(np.hypot(*(terminals - q).T)) <= term_tol
        tip_d.append(float(dist[tip_k]))
        if at_term and dist[tip_k] > ext_tol:
            ext.append(name)
        elif far[tip_k]:
            k = _walk_in(dist, tip_k, cfg.contig_gate)
            j = int(idx[k])
            points.append(DivergencePoint(name, int(k), j, math.nan, soup[j].copy(), int(owner[j])))
    return _make(_kind(points, ext), points, ext, tip_d, [math.nan, math.nan], dist, far)

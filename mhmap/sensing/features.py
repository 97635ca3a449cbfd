"""Spatial features of a posture image (section 3.6): blooms, arches and bends.

All three are read off a spatial curve and the hull image around it:
  * the *width profile* w(s): at every curve sample, the length of the chord of the hull
    perpendicular to the curve through that sample;
  * the *nominal width* w₀: the median of w over the swept part of the curve (where w exceeds
    four cells — not the bare body of the anchored half); the pipe is assumed to have constant
    width, as the dissertation does for blooms and arches;
  * **bloom** — swelling at a tip: max w / w₀ ≥ ``bloom_ratio`` within ``tip_zone`` of a curve
    end (the swept tip met a void to one side: usually a junction);
  * **arch** — an internal swelling (same test, away from the tips);
  * **bend** — a sudden turn of the curve: the tangent turns by ≥ ``bend_angle`` over
    ± ``bend_window``; the crest (largest turn) is the bend point (permits varying width).
Each feature is a landmark point in the node frame with a confidence in (0, 1].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.curves import tangent_angles
from .posture_image import Grid


@dataclass
class Feature:
    kind: str                 # "bloom" | "arch" | "bend"
    xy: np.ndarray            # (2,) node frame
    confidence: float
    score: float              # width ratio (bloom/arch) or turning angle [rad] (bend)
    curve: int                # index of the spatial curve it was found on
    arc: float                # arc length along that curve [m]


def width_profile(points, hull_img, grid: Grid, max_half: float = 2.0) -> np.ndarray:
    """Perpendicular chord length of the hull through each curve sample (m,) [m]."""
    pts = np.asarray(points, float).reshape(-1, 2)
    if len(pts) < 2:
        return np.zeros(len(pts))
    th = tangent_angles(pts)
    nrm = np.column_stack([-np.sin(th), np.cos(th)])
    step = grid.cell / 2.0
    t = np.arange(1, int(max_half / step) + 1) * step
    total = np.zeros(len(pts))
    for sign in (1.0, -1.0):
        ray = pts[:, None, :] + sign * t[None, :, None] * nrm[:, None, :]       # (m, k, 2)
        idx = grid.to_index(ray)
        ok = grid.inside(idx)
        ins = np.zeros(ok.shape, bool)
        ins[ok] = hull_img[idx[..., 1][ok], idx[..., 0][ok]] > 0
        run = np.cumprod(ins, axis=1).sum(axis=1)                               # cells until first exit
        total += run * step
    return total + step


def _arc(points) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def _ratio_confidence(ratio: float, threshold: float) -> float:
    """0.5 at the threshold ratio, 1 when the excess over 1 is twice the threshold's."""
    return float(np.clip(0.5 * (ratio - 1.0) / (threshold - 1.0), 0.0, 1.0))


def swellings(points, hull_img, grid: Grid, curve: int, bloom_ratio=1.4, arch_ratio=1.4, tip_zone=1.5) -> list[Feature]:
    """Bloom and arch features of one curve."""
    pts = np.asarray(points, float)
    if len(pts) < 5:
        return []
    w = width_profile(pts, hull_img, grid)
    s = _arc(pts)
    length = s[-1]
    swept = w > 4.0 * grid.cell           # where the sweep filled more than the body's own width
    if swept.sum() < 5:
        return []
    w0 = float(np.median(w[swept]))
    ratio = w / w0
    out = []
    tip = (s <= tip_zone) | (s >= length - tip_zone)
    for kind, zone, thr in (("bloom", tip, bloom_ratio), ("arch", ~tip, arch_ratio)):
        if not zone.any():
            continue
        r = np.where(zone, ratio, 0.0)
        k = int(np.argmax(r))
        if r[k] >= thr:
            out.append(Feature(kind, pts[k].copy(), _ratio_confidence(r[k], thr), float(r[k]), curve, float(s[k])))
    return out


def bends(points, curve: int, window=0.5, angle=np.radians(35.0)) -> list[Feature]:
    """Bend feature of one curve: the crest of the largest turn over ± ``window``."""
    pts = np.asarray(points, float)
    if len(pts) < 5:
        return []
    s = _arc(pts)
    th = np.unwrap(tangent_angles(pts))
    before = np.interp(s - window, s, th)
    after = np.interp(s + window, s, th)
    valid = (s - window >= 0) & (s + window <= s[-1])
    if not valid.any():
        return []
    turn = np.where(valid, np.abs(after - before), 0.0)
    k = int(np.argmax(turn))
    if turn[k] < angle:
        return []
    return [Feature("bend", pts[k].copy(), float(np.clip(0.5 * turn[k] / angle, 0.0, 1.0)), float(turn[k]), curve, float(s[k]))]


def detect_features(curves, hull_img, grid: Grid, bloom_ratio=1.4, arch_ratio=1.4, tip_zone=1.5,
                    bend_window=0.5, bend_angle=np.radians(35.0), merge=0.3) -> list[Feature]:
    """Blooms, arches and bends over all spatial curves of a node; features of one kind closer
    than ``merge`` are merged (the most confident one is kept)."""
    found = []
    for i, c in enumerate(curves):
        pts = getattr(c, "points", c)
        found += swellings(pts, hull_img, grid, i, bloom_ratio, arch_ratio, tip_zone)
        found += bends(pts, i, bend_window, bend_angle)
    found.sort(key=lambda f: -f.confidence)
    kept: list[Feature] = []
    for f in found:
        if all(g.kind != f.kind or np.linalg.norm(g.xy - f.xy) >= merge for g in kept):
            kept.append(f)
    return kept

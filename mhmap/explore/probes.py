"""Probes: arms suspected from the sweeps' spatial features (sections 3.6 and 9.2).

A side arm is mapped only if a sweep's head goes into it; passing its mouth, the sweep mostly
swells into the void beside the pipe — a *bloom* or an *arch* of the posture image (3.6) — and
the map stays a straight pipe (the dissertation's "a robot that fails to map a 90 degree junction
is a robot that has not yet discovered the turn"; 9.2: "if there is a bulge in the spatial image
created by sweeping the environment, a detector is used to create a landmark that is indicative
of the center of a junction"). The explorer keeps every confident swelling as a landmark of the
node that felt it, and while the map does not explain it, asks the body to turn there.

A feature becomes a *probe* frontier in the most probable map when:

* its confidence is at least ``probe_confidence`` (0.7) — the diagonal of an L corner swells by about
  √2 (confidence ≈ 0.5), a junction's mouth by 2–3 (confidence 1);
* no map junction lies within ``probe_clear`` of its nearest skeleton point ``c`` (a known
  junction's arms have their own terminals);
* where the skeleton about ``c`` is a straight pipe (the skeleton points within ``probe_clear``
  lie within ``probe_straight`` of their principal line), the swelling lies at least
  ``probe_offset`` to one side of the skeleton (the side is the arm's); the probe's place is
  ``probe_reach`` beyond ``c`` on that side;
* where the skeleton bends, the swelling lies on the outer side of the turn, at least
  ``probe_offset`` from ``c``: the body that took one arm of a Y, or the side arm of a T, swells
  into the other arm's mouth there (explored report set, session 30: Y junctions 2006 and 2039
  ended ``complete`` with one arm never seen, their swellings 0.13–0.2 m outside the bend). An
  L corner swells outwards too, but by about √2 only, below ``probe_confidence``; on the inner
  side the turn itself explains a swelling. The probe's place is ``probe_reach`` from ``c``
  towards the swelling.

The route to the probe turns at ``c``, so the planner steers the leading tip into the mouth
(from ``probe_clearance`` before it, :mod:`mhmap.explore.planner`). A probe is closed when the
map has skeleton within ``probe_explained`` of that place (the arm is mapped) or when a landmark
explains it (the probe given up: a ``probed`` landmark, which does not make the exploration
``stuck``).
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from ..geometry.gpac import gpac_frame
from ..geometry.poses import inverse, transform_points
from ..mapping.skeleton import SkeletonError
from .frontier import Frontier, HypothesisView, Landmark, landmark_points, within

SWELLINGS = ("bloom", "arch")


def feature_landmarks(rec, sensed, robot, gcfg, min_confidence: float) -> list[Landmark]:
    """The confident swellings of one sensed node as ``feature`` landmarks in its GPAC frame."""
    feats = [f for f in getattr(sensed, "features", []) or []
             if f.kind in SWELLINGS and f.confidence >= min_confidence]
    if not feats:
        return []
    to_gpac = inverse(gpac_frame(rec.rest_phi, robot, gcfg))
    xy = transform_points(to_gpac, np.array([f.xy for f in feats], float).reshape(-1, 2))
    return [Landmark("feature", int(rec.node), (float(p[0]), float(p[1]))) for p in xy]


def _skeleton(view: HypothesisView):
    try:
        pts, _ = view.map.skeleton_points()
        junctions = [np.asarray(j["xy"], float) for j in view.map.junctions()]
    except SkeletonError:
        return np.zeros((0, 2)), []
    return np.asarray(pts, float).reshape(-1, 2), junctions


def probe_point(xy, pts: np.ndarray, tree: cKDTree, junctions, cfg) -> np.ndarray | None:
    """The probe's place for a swelling at world ``xy`` (see the module docstring), or None."""
    d, i = tree.query(xy)
    c = pts[int(i)]
    if any(np.hypot(*(j - c)) <= cfg.probe_clear for j in junctions):
        return None
    near = pts[tree.query_ball_point(c, cfg.probe_clear)]
    if len(near) < 5:
        return None
    centred = near - near.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    normal = vt[1]
    out = np.asarray(xy, float) - c
    if float(np.max(np.abs(centred @ normal))) > cfg.probe_straight:
        return _bend_probe(c, near, vt[0], out, cfg)
    side = float(out @ normal)
    if abs(side) < cfg.probe_offset:
        return None
    return c + np.sign(side) * cfg.probe_reach * normal


def _bend_probe(c: np.ndarray, near: np.ndarray, axis: np.ndarray, out: np.ndarray, cfg) -> np.ndarray | None:
    """A swelling where the skeleton bends (see the module docstring): a probe towards the
    swelling when it lies on the outer side of the turn, else None (the turn explains it)."""
    along = (near - c) @ axis
    if not (np.any(along < 0) and np.any(along > 0)):
        return None                      # a terminal, not a bend

    def arm(side: np.ndarray) -> np.ndarray:          # unit direction from c to one side's points
        v = near[side].mean(axis=0) - c
        return v / max(float(np.hypot(*v)), 1e-9)

    inner = arm(along < 0) + arm(along > 0)           # the bisector points into the turn
    d = float(np.hypot(*out))
    if d < cfg.probe_offset or float(out @ inner) >= 0:
        return None
    return c + cfg.probe_reach * out / d


def probe_frontiers(view: HypothesisView, features: list[Landmark], landmarks: list[Landmark], cfg) -> list[Frontier]:
    """The open probes of the most probable map ``view``: one per place (probes within ``same``
    of each other are one), weight ``probe_weight``."""
    if not features:
        return []
    pts, junctions = _skeleton(view)
    if len(pts) < 5:
        return []
    tree = cKDTree(pts)
    marks = landmark_points(view, landmarks)
    out: list[np.ndarray] = []
    for f in features:
        xy = f.world(view)
        if xy is None:
            continue
        p = probe_point(xy, pts, tree, junctions, cfg)
        if p is None or tree.query(p)[0] <= cfg.probe_explained or within(marks, p, cfg.explained):
            continue
        if within(np.array(out).reshape(-1, 2), p, cfg.same):
            continue
        out.append(p)
    return [Frontier((float(p[0]), float(p[1])), cfg.probe_weight, view.id, (view.id,), "probe") for p in out]

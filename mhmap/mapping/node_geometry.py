"""Node inputs: what every mapper takes from a sensed node — its spatial curve and alpha hull in
the node's GPAC frame (section 6.1: X_k is the pose of the GPAC frame; section 4.4)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy.ndimage import gaussian_filter1d
from scipy.spatial import cKDTree
from shapely.geometry import Polygon

from ..config import GPACConfig, RobotConfig
from ..errors import MhmapError
from ..geometry.curves import unit_tangents_normals
from ..geometry.gpac import gpac
from ..geometry.poses import inverse, transform_points
from .skeleton import as_polygon, polyline_length, transform_polygon


# A curve in the node
# (body) frame is moved to the GPAC frame by inverse(gpac_in_body), gpac_in_body =
# gpac_frame(rest_phi); node-frame geometry is placed in the world by
# compose(X_k, inverse(gpac_in_body)). Of the sensed spatial curves (all leaf-to-leaf splices)
# the mapper uses the one that follows the body: smallest mean distance from the rest posture's
# GPAC (the body lies in the pipe it senses), ties to the longest.


class NodeInputError(MhmapError, ValueError):
    pass


@dataclass(frozen=True)
class NodeGeometry:
    node: int
    action: str
    sweep: str
    gpac_in_body: np.ndarray     # pose of the GPAC frame in the node (body) frame
    curve: np.ndarray            # (n, 2) spatial curve, GPAC frame
    hull: Polygon                # alpha hull, GPAC frame


def _curve_points(c) -> np.ndarray:
    return np.asarray(getattr(c, "points", c), float).reshape(-1, 2)


def choose_curve(curves, body_curve: np.ndarray) -> np.ndarray:
    """The spatial curve closest (mean distance) to the body's GPAC points."""
    best, key = None, None
    tree = cKDTree(body_curve)
    for c in curves:
        p = _curve_points(c)
        if len(p) < 3:
            continue
        d = float(np.mean(tree.query(p)[0]))
        L = float(np.sum(np.hypot(*np.diff(p, axis=0).T)))
        k = (round(d, 3), -L)
        if key is None or k < key:
            best, key = p, k
    return best


SWEPT_OPEN_RADIUS = 0.06     # [m] opening radius that removes the bare (unswept) body from a hull
SWEPT_TOL = 0.05             # [m] curve points this close to the swept region still count as swept
SWEPT_MIN_LEN = 1.0          # [m] below this swept length the whole curve and hull are kept


def swept_part(curve: np.ndarray, hull, open_radius: float = SWEPT_OPEN_RADIUS, tol: float = SWEPT_TOL,
               min_len: float = SWEPT_MIN_LEN):
    """The swept region of a node's hull and the stretch of its spatial curve inside it.

    Decision (2.5, 4.4: a sweep moves only the free half; the anchored half lies still in its
    concertina wave): the alpha hull of the anchored half is the bare body (0.05 m wide, in
    fragments), and the spatial curve there is a spline through the wave, which says little
    about where the pipe axis is — measured on synthetic straight pipes, the curve of a back
    sweep, placed at the true pose, hooks 0.08 m off the axis over its anchored metre, the same at
    every node, and mapping it bent every map tip and drifted the heading by ~0.05 rad per 10 m.
    A morphological opening of radius ``open_radius`` (> the body's half width) keeps only the
    swept region; the curve is cut to its longest contiguous run within ``tol`` of it. When the
    swept part is shorter than ``min_len`` (a sweep that met walls at once) both are kept whole.
    Returns (curve, opened hull). :func:`node_geometry` uses only the cut curve: mapping the
    opened hulls too was measured worse (junction mapper, straight seeds 0/3: coverage
    0.73/0.61 against 0.97/0.87 with the whole hulls — the bare-body fragments join the swept
    regions of successive nodes into one skeleton)."""
    c = np.asarray(curve, float)
    if hull is None or hull.is_empty:
        return c, hull
    opened = hull.buffer(-open_radius).buffer(open_radius)
    if opened.is_empty:
        return c, hull
    if opened.geom_type == "MultiPolygon":        # keep the swept pieces, drop slivers
        parts = [g for g in opened.geoms if g.area > 4 * open_radius ** 2]
        if not parts:
            return c, hull
        from shapely.ops import unary_union
        opened = unary_union(parts)
    from shapely import prepared
    from shapely.geometry import Point
    zone = prepared.prep(opened.buffer(tol))
    inside = np.array([zone.contains(Point(float(x), float(y))) for x, y in c])
    best_run, run_start = (0, 0), None
    for i, v in enumerate(np.r_[inside, False]):
        if v and run_start is None:
            run_start = i
        elif not v and run_start is not None:
            if i - run_start > best_run[1] - best_run[0]:
                best_run = (run_start, i)
            run_start = None
    a, b = best_run
    if b - a < 3 or polyline_length(c[a:b]) < min_len:
        return c, hull
    return c[a:b], opened


def centred_in_hull(curve: np.ndarray, hull, reach: float = 0.4, min_width: float = 0.15,
                    smooth: float = 4.0) -> np.ndarray:
    """``curve`` moved across its tangent to the middle of ``hull`` (session 21), cut to its swept-wide stretch.

    The medial axis of the rasterized sweep zigzags on its 5 cm cells, and its B-spline is pulled
    by the anchored wave next to the swept part. Measured at the true pose in the straight pipe
    (exact odometry), the front sweep's curve lay 9.8 mm off the pipe's middle, bowed by 2.8 mm
    rms, the same at every rest posture; every fit of it turned by that shape
    (experiments/fit_error.py). Centred: 1.9 mm off, 1.4 mm rms. At each curve point the hull boundary is found along
    both normals (up to ``reach``); where the hull there is at least ``min_width`` wide (swept,
    not the bare body) the point moves to the midpoint, the offsets smoothed over ``smooth``
    samples; between such points the nearest offset holds.

    The curve is cut to the stretch between its first and last such point (session 23): beyond
    them lie the hull's end cap and its taper into the bare body, where the midpoint says
    nothing of the pipe and the uncut curve hooked by ~2 cm, the same at every rest posture
    (straight pipe, seed 101: front-sweep curvature 0.014 /m at the true pose). Every motion fit
    of a front node chains onto the previous node's curve, so the hook turned the map by a few
    mrad per step (exact odometry, straight seed 4, fits alone: 0.028 -> 0.021 rad over 7 moves).
    A front curve cut so no longer reaches the map's tip, and its fit counts as contained: the
    mapper weighs contained fits by the fit gain as it does extending ones
    (:meth:`mhmap.filter.placement.NodePlacement._refine`). Measured with that, against the uncut
    curve (experiments/results/explore_table.md and generalize.md, session 24): explored built-in
    maps pass 21 -> 24 of 35 (seeds 0-4) and 24 -> 31 of 35 (seeds 5-9); generated,
    route-planned: tuning set 62 -> 67 of 120, report set 58 -> 58; generated and explored,
    report set: 22 -> 27 of 60."""
    c = np.asarray(curve, float)
    if len(c) < 3 or hull is None or hull.is_empty:
        return c
    n = unit_tangents_normals(c)[1]
    boundary = hull.boundary
    origins = shapely.points(c)
    d = []
    for sgn in (1.0, -1.0):    # distance to the nearest boundary crossing along each normal (NaN: none)
        rays = shapely.linestrings(np.stack([c, c + sgn * reach * n], axis=1))
        d.append(shapely.distance(origins, shapely.intersection(rays, boundary)))
    width = d[0] + d[1]                       # NaN where a ray found no boundary
    ok = width >= min_width
    if ok.any():   # the end caps and the taper into the bare body: narrower than the swept pipe
        ok &= width >= 0.85 * np.median(width[ok])
    if not ok.any():
        return c
    idx = np.arange(len(c))
    off = gaussian_filter1d(np.interp(idx, idx[ok], 0.5 * (d[0] - d[1])[ok]), smooth, mode="nearest")
    out = c + off[:, None] * n
    a, b = int(idx[ok][0]), int(idx[ok][-1])
    return out if b - a < 2 else out[a:b + 1]


def node_geometry(record, sensed, robot: RobotConfig = RobotConfig(), gcfg: GPACConfig = GPACConfig(),
                  swept_only: bool = True) -> NodeGeometry:
    """Curve and hull of one sensed node in its GPAC frame; with ``swept_only`` (default) the
    curve is cut to its swept stretch (:func:`swept_part`) and moved to the middle of the hull
    there (:func:`centred_in_hull`)."""
    body = gpac(record.rest_phi, robot, gcfg)
    gib = body.frame_at_half()
    curves = list(getattr(sensed, "curves", None) or [])
    curve = choose_curve(curves, body.points) if curves else None
    if curve is None:
        curve = body.points           # the instantaneous-shot fallback: the body's own posture
    hull = getattr(sensed, "hull", None)
    if hull is None or getattr(hull, "is_empty", False):
        raise NodeInputError(f"node {record.node}: the sensed node has no hull")
    inv = inverse(gib)
    curve = transform_points(inv, _curve_points(curve))
    hull = transform_polygon(inv, as_polygon(hull))
    if swept_only:   # the curve's swept stretch; the hull stays whole (an opened hull made worse skeletons)
        curve = centred_in_hull(swept_part(curve, hull)[0], hull)
    return NodeGeometry(int(record.node), record.action, record.sweep, gib, curve, hull)

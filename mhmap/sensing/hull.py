"""Alpha hull and convex hull of the free cells (sections 2.4.1, 2.4.2).

The alpha hull is built from the Delaunay triangulation of the free-cell centres (scipy): a
triangle is kept when its circumradius is below the radius ``alpha`` — no empty circle of that
radius fits between its corners, which is the alpha-shape criterion of section 2.4.2 — and the
kept triangles are merged with shapely (``coverage_union_all``: the triangles of a
triangulation never overlap, so the fast coverage union is exact). ``alpha = ∞`` gives the convex hull.
"""
from __future__ import annotations

import cv2
import numpy as np
import shapely
from scipy.spatial import Delaunay, QhullError
from shapely.geometry import MultiPoint, MultiPolygon, Polygon

from .posture_image import Grid


def _as_points(points) -> np.ndarray:
    pts = np.asarray(points, float).reshape(-1, 2)
    if not np.all(np.isfinite(pts)):
        raise ValueError("hull: points contain non-finite values")
    return pts


def alpha_hull(points, alpha: float):
    """Alpha hull (a shapely Polygon or MultiPolygon; empty when nothing survives) of (k, 2) points."""
    if not alpha > 0:
        raise ValueError(f"alpha hull: radius must be positive, got {alpha}")
    pts = _as_points(points)
    if len(pts) < 3:
        return Polygon()
    try:
        tri = Delaunay(pts)
    except QhullError:          # all points collinear (e.g. a one-cell-wide straight line)
        return Polygon()
    corners = pts[tri.simplices]                       # (T, 3, 2)
    a = np.linalg.norm(corners[:, 1] - corners[:, 2], axis=1)
    b = np.linalg.norm(corners[:, 0] - corners[:, 2], axis=1)
    c = np.linalg.norm(corners[:, 0] - corners[:, 1], axis=1)
    d1, d2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    area = 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    ok = area > 1e-12
    radius = np.full(len(corners), np.inf)
    radius[ok] = a[ok] * b[ok] * c[ok] / (4.0 * area[ok])
    keep = radius < alpha
    if not keep.any():
        return Polygon()
    # a Delaunay triangulation is a valid polygon coverage: the fast coverage union applies
    geom = shapely.coverage_union_all(shapely.polygons(corners[keep]))
    return _clean(geom)


def convex_hull(points):
    """Convex hull of the points (section 2.4.1), as a shapely geometry."""
    pts = _as_points(points)
    if len(pts) == 0:
        return Polygon()
    return MultiPoint(pts).convex_hull


def _clean(geom):
    if geom.is_empty:
        return Polygon()
    if geom.geom_type in ("Polygon", "MultiPolygon"):
        return geom
    polys = [g for g in getattr(geom, "geoms", []) if g.geom_type == "Polygon"]
    return MultiPolygon(polys) if polys else Polygon()


def polygons_of(geom) -> list[Polygon]:
    if geom is None or geom.is_empty:
        return []
    if geom.geom_type == "Polygon":
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if g.geom_type == "Polygon" and not g.is_empty]


def hull_image(geom, grid: Grid, free: np.ndarray | None = None, shift: int = 8) -> np.ndarray:
    """The hull converted back to an image (Figure 2.10c): cells inside the polygon(s), holes
    excluded, OR-ed with the free cells ``free`` when given (so that a thin posture whose alpha
    hull is empty still has an image)."""
    img = np.zeros((grid.n, grid.n), np.uint8)
    scale = float(1 << shift)
    for poly in polygons_of(geom):
        ext = np.round(grid.to_pixel(np.asarray(poly.exterior.coords)) * scale).astype(np.int32)
        cv2.fillPoly(img, [ext], 1, lineType=cv2.LINE_8, shift=shift)
        for ring in poly.interiors:
            hole = np.round(grid.to_pixel(np.asarray(ring.coords)) * scale).astype(np.int32)
            cv2.fillPoly(img, [hole], 0, lineType=cv2.LINE_8, shift=shift)
    if free is not None:
        img |= (np.asarray(free) > 0).astype(np.uint8)
    return img

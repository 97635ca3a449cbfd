"""A node-frame pose read on a splice (section 8.14: a particle is a point on a splice): its arc
and heading offset (u, θ), its distance, how far it lies past an end, its lateral offset."""
from __future__ import annotations

import math

import numpy as np

from ..geometry.curves import Curve
from ..geometry.poses import wrap_angle
from ..mapping import kernels as K
from ..mapping.icp import host_frame
from .curves import SpliceCurve


def splice_utheta(splice: Curve, pose) -> tuple[float, float]:
    """(u, θ) of a node-frame pose on a splice: arc of the closest splice sample to the frame
    origin, heading offset from the splice tangent there (unbounded arc beyond the ends is
    clamped: the move step extrapolates with :func:`host_frame`)."""
    _, d, _ = splice.closest(np.asarray(pose, float)[:2])
    return float(d), float(wrap_angle(pose[2] - host_frame(splice, d)[2]))


def splice_distance(splice: Curve, xy) -> float:
    xy = np.asarray(xy, float)
    if isinstance(splice, SpliceCurve):
        return float(K.min_distance(splice.points, float(xy[0]), float(xy[1])))
    return float(np.min(np.hypot(*(splice.points - xy[:2]).T)))


def beyond(sp: Curve, pose, u: float) -> float:
    """Signed distance of ``pose`` past the splice end nearest to u along the end tangent."""
    if 0.0 < u < sp.length:
        return 0.0
    h = host_frame(sp, u)
    d = (pose[0] - h[0]) * math.cos(h[2]) + (pose[1] - h[1]) * math.sin(h[2])
    return d if (u >= sp.length and d > 0) or (u <= 0.0 and d < 0) else 0.0


def lateral(sp: Curve, pose, u: float) -> float:
    h = host_frame(sp, u)
    return float(-(pose[0] - h[0]) * math.sin(h[2]) + (pose[1] - h[1]) * math.cos(h[2]))

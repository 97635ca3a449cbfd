"""Every splice of an update's hypotheses as concatenated arrays, the form the particle
kernels of :mod:`mhmap.filter.fit_kernel` read (points, tangents, arc lengths, unwrapped
tangents, and offsets; (hyp, splice) → row)."""
from __future__ import annotations

import numpy as np

from ..mapping.icp import unwrapped_angles
from .curves import SpliceCurve


class PackedSplices:
    """``splices``: hyp → list of :class:`SpliceCurve`. :meth:`of` returns None when a splice is
    another kind of curve (the kernels were written for SpliceCurve's arithmetic)."""

    def __init__(self, curves: list, index: dict):
        self.index = index
        self.offsets = np.zeros(len(curves) + 1, np.int64)
        self.offsets[1:] = np.cumsum([len(c.points) for c in curves])
        def cat(xs, shape):
            return np.ascontiguousarray(np.concatenate(xs), np.float64) if xs else np.zeros(shape)
        self.pts = cat([c.points for c in curves], (0, 2))
        self.ang = cat([c.angles for c in curves], (0,))
        self.dist = cat([c.dist for c in curves], (0,))
        self.unw = cat([unwrapped_angles(c) for c in curves], (0,))

    @classmethod
    def of(cls, splices: dict) -> "PackedSplices | None":
        curves, index = [], {}
        for h, sps in splices.items():
            for s, sp in enumerate(sps):
                if not isinstance(sp, SpliceCurve):
                    return None
                index[(h, s)] = len(curves)
                curves.append(sp)
        return cls(curves, index)

    def first_row(self, hyp) -> int:
        """Row of splice 0 of ``hyp`` (its splices are consecutive rows); −1 for none."""
        return self.index.get((hyp, 0), -1)

    def rows(self, keys) -> np.ndarray:
        """Row of each (hyp, splice) key, −1 for none."""
        return np.array([self.index.get(k, -1) for k in keys], np.int64)

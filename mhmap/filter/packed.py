"""Every splice of an update's hypotheses as concatenated arrays, the form the particle
kernels of :mod:`mhmap.filter.fit_kernel` read (points, tangents, arc lengths, unwrapped
tangents, and offsets; (hyp, splice) → row)."""
from __future__ import annotations

import numpy as np

from ..mapping.icp import unwrapped_angles
from .curves import SpliceCurve


class PackedSplices:
    """``splices``: hyp → list of :class:`SpliceCurve`, packed hypothesis by hypothesis (the
    splices of one are consecutive rows). :meth:`of` returns None when a splice is another kind
    of curve (the kernels were written for SpliceCurve's arithmetic)."""

    def __init__(self, splices: dict):
        curves, self.index, self.extent = [], {}, {}
        for h, sps in splices.items():
            self.extent[h] = (len(sps), len(curves) if sps else -1)   # (number of splices, row of splice 0)
            for s, sp in enumerate(sps):
                self.index[(h, s)] = len(curves)
                curves.append(sp)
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
        if not all(isinstance(sp, SpliceCurve) for sps in splices.values() for sp in sps):
            return None
        return cls(splices)

    def extents(self, hyps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For each hypothesis in ``hyps``: its number of splices and the row of its splice 0
        (−1 for none). A hypothesis the splices do not name is a KeyError, as in the dict."""
        hs, inv = np.unique(hyps, return_inverse=True)
        table = np.array([self.extent[h] for h in hs.tolist()], np.int64).reshape(-1, 2)[inv.reshape(-1)]
        return table[:, 0], table[:, 1]

    def rows(self, keys) -> np.ndarray:
        """Row of each (hyp, splice) key, −1 for none."""
        return np.array([self.index.get(k, -1) for k in keys], np.int64)

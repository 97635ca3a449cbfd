"""A pose particle (section 8.14) and a population of them as arrays, the form the kernels of
:mod:`mhmap.filter.fit_kernel` read. :mod:`mhmap.filter.particles` describes the update."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np


@dataclass(slots=True)
class PoseParticle:
    """Not frozen (nothing changes a particle: the filter makes new ones, ``dataclasses.replace``),
    as a frozen dataclass's ``__init__`` costs 1.34 µs against 0.28 µs with slots, measured, and
    an update makes one per particle."""
    hyp: int                 # map hypothesis the particle lives in
    splice: int              # splice index in that hypothesis' splice list
    arc: float               # u [m]
    dtheta: float            # θ offset from the splice tangent [rad]
    pose: np.ndarray         # (x, y, θ) world pose of the node frame
    ident: int = 0           # stable id (lineage) for the population record

    def to_record(self) -> dict:
        return {"id": self.ident, "hyp": self.hyp, "splice": self.splice, "u": self.arc,
                "theta": self.dtheta, "pose": [float(v) for v in self.pose]}


@dataclass(frozen=True)
class ParticleArrays:
    """Particles as arrays: row i is particle i's fields."""
    hyp: np.ndarray          # (n,) int64
    splice: np.ndarray       # (n,) int64
    arc: np.ndarray          # (n,)
    dtheta: np.ndarray       # (n,)
    pose: np.ndarray         # (n, 3)
    ident: np.ndarray        # (n,) int64

    def __len__(self) -> int:
        return len(self.hyp)

    @classmethod
    def of(cls, particles: Sequence[PoseParticle]) -> "ParticleArrays":
        n = len(particles)
        return cls(np.fromiter((p.hyp for p in particles), np.int64, n),
                   np.fromiter((p.splice for p in particles), np.int64, n),
                   np.fromiter((p.arc for p in particles), np.float64, n),
                   np.fromiter((p.dtheta for p in particles), np.float64, n),
                   np.array([p.pose for p in particles], np.float64).reshape(n, 3),
                   np.fromiter((p.ident for p in particles), np.int64, n))

    def particles(self) -> list[PoseParticle]:
        """The rows as :class:`PoseParticle` (each pose its own row of a copy)."""
        poses = list(self.pose.copy())
        return [PoseParticle(*row, poses[i], ident) for i, (*row, ident) in
                enumerate(zip(self.hyp.tolist(), self.splice.tolist(), self.arc.tolist(), self.dtheta.tolist(),
                              self.ident.tolist()))]

"""The world: wall polylines enclosing one free-space region (DESIGN.md world format)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from shapely.geometry import Polygon
from mhmap.errors import MhmapError


class WorldError(MhmapError, ValueError):
    """A world that cannot be used; the message says which file, what and where."""


@dataclass(frozen=True, eq=False)
class World:
    name: str
    pipe_width: float
    start: np.ndarray                 # (x, y, θ) of the body midpoint, head towards θ
    walls: list                       # list of (n, 2) arrays, as given (closing added where the format implies it)
    free_space: Polygon               # the free region containing the start
    source: str = "<dict>"            # file path or "builtin:NAME"
    extra: dict = field(default_factory=dict)

    @property
    def wall_segments(self) -> np.ndarray:
        """All wall segments, (m, 2, 2)."""
        segs = [np.stack([w[:-1], w[1:]], axis=1) for w in self.walls if len(w) >= 2]
        return np.concatenate(segs) if segs else np.zeros((0, 2, 2))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return tuple(self.free_space.bounds)

    def to_dict(self) -> dict[str, Any]:
        d = {"name": self.name, "pipe_width": self.pipe_width,
             "start": {"x": float(self.start[0]), "y": float(self.start[1]), "theta": float(self.start[2])},
             "walls": [np.asarray(w).tolist() for w in self.walls]}
        d.update(self.extra)
        return d

    def save(self, path) -> Path:
        import json
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=1))
        return path

"""The mapper registry: one place that knows every mapper, above both :mod:`mhmap.mapping` and
:mod:`mhmap.filter` (mapping never imports the filter).

Every mapper is incremental:

* ``set_origin(pose)`` — the first node's GPAC-frame pose in the world (the only prior);
* ``add_node(record, sensed) -> pose`` — one NodeRecord and its SensedNode; returns X_k, the
  node's GPAC-frame pose in the world;
* ``poses`` — (n, 3) current estimates of all nodes so far, in order; ``node_ids``;
* ``to_map_dict()`` — DESIGN.md's map.json (world frame).

Kinds: ``naive`` (Algorithm 7), ``axis`` (Algorithm 8), ``junction`` (Algorithms 10–12) and
``pf`` (the particle filter, sections 8.14–8.16).
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .config import MhmapConfig
from .errors import MhmapError
from .filter.mapper import ParticleFilterMapper
from .mapping.baselines import AxisMapper, NaiveMapper
from .mapping.junction import JunctionMapper

MAPPERS = {"naive": NaiveMapper, "axis": AxisMapper, "junction": JunctionMapper, "pf": ParticleFilterMapper}
MAPPER_KINDS = tuple(MAPPERS)


class MapperError(MhmapError, ValueError):
    pass


@runtime_checkable
class Mapper(Protocol):
    kind: str

    def set_origin(self, pose) -> None: ...

    def add_node(self, record, sensed) -> np.ndarray: ...

    @property
    def poses(self) -> np.ndarray: ...

    def to_map_dict(self) -> dict: ...


def make_mapper(kind: str, cfg: MhmapConfig | None = None, rng: np.random.Generator | None = None) -> Mapper:
    """A mapper of ``kind`` ('naive' | 'axis' | 'junction' | 'pf')."""
    if kind not in MAPPERS:
        raise MapperError(f"unknown mapper {kind!r}; expected one of {MAPPER_KINDS}")
    return MAPPERS[kind](cfg or MhmapConfig(), rng)

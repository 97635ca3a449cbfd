"""The frontier of exploration, read from the brain's own map hypotheses (sections 1.3, 8.16).

Exploration "is achieved by following every tunnel or path until a dead-end is detected"
(section 9). A *frontier* is a place on some hypothesis' skeleton map where the pipe may go on:
a global terminal of its skeletons (7.2.3) that no recorded dead end explains. Junction
hypotheses enter through their terminals too: a branch hypothesis (8.16) has a child skeleton
whose tip the no-branch hypothesis lacks — "we suspect that a junction arm exists, but we do not
know until we actually explore them". Over the population each frontier carries the summed
weight share of the hypotheses that have a terminal there; a frontier some hypotheses have and
others lack is *disputed*: visiting it resolves their branch decision.

Dead ends and blocked places are stored relative to the node at which they were felt (the tip
of that node's rest posture in its GPAC frame), so that every hypothesis places them with its
own node pose and they follow the map when it is corrected.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.gpac import gpac_frame
from ..geometry.kinematics import joint_points
from ..geometry.poses import inverse, transform_points
from ..mapping.skeleton import SkeletonError
from ..errors import MhmapError


class ExploreError(MhmapError, ValueError):
    pass


@dataclass(frozen=True)
class HypothesisView:
    """One map hypothesis as the explorer reads it: id, weight share and its SkeletonMap."""
    id: int
    share: float
    map: object                 # mhmap.mapping.skeleton_map.SkeletonMap


def hypotheses(mapper) -> list[HypothesisView]:
    """The map hypotheses of a mapper, most probable first: every hypothesis of the particle
    filter with its weight share, or the junction mapper's single map with share 1."""
    if hasattr(mapper, "hyps") and hasattr(mapper, "shares"):
        shares = mapper.shares()
        views = [HypothesisView(h, float(shares[h]), mapper.hyps[h].map) for h in mapper.hyps]
        return sorted(views, key=lambda v: (-v.share, v.id))
    if hasattr(mapper, "map") and hasattr(mapper.map, "global_terminals"):
        return [HypothesisView(0, 1.0, mapper.map)]
    raise ExploreError(f"exploration needs a mapper with skeleton maps (pf or junction), got {getattr(mapper, 'kind', type(mapper).__name__)!r}")


ENDS = ("dead", "blocked")                 # landmark kinds that close a map terminal (not 'probed', 'gave_up')


@dataclass(frozen=True)
class Landmark:
    """A place felt by the body: ``kind`` 'dead' (a confirmed dead end at a terminal), 'blocked'
    (a confirmed stall away from any terminal), 'probed' (a probe the body could not turn
    into), or 'gave_up' (a frontier given up for lack of progress);
    ``xy`` in the GPAC frame of ``node``."""
    kind: str
    node: int
    xy: tuple

    def world(self, view: HypothesisView) -> np.ndarray | None:
        try:
            pose = view.map.node_pose(self.node)
        except (KeyError, IndexError):
            return None
        return transform_points(pose, np.asarray(self.xy, float))[0]


@dataclass(frozen=True)
class Frontier:
    """A place to explore: world ``xy`` in the hypothesis ``owner`` (the most probable one that
    has it), the summed share ``weight`` of the hypotheses that have it, and their ids; ``kind``
    'terminal' (a skeleton's open end) or 'probe' (an arm suspected from a swelling,
    :mod:`mhmap.explore.probes`)."""
    xy: tuple
    weight: float
    owner: int
    hyps: tuple
    kind: str = "terminal"

    @property
    def disputed(self) -> bool:
        return self.weight < 1.0 - 1e-6


def body_points(phi, robot, gcfg) -> np.ndarray:
    """The N+1 joint points of a rest posture in its own GPAC frame (tail first, head last)."""
    jp = joint_points(phi, robot.seg_length, root=robot.body_index)
    return transform_points(inverse(gpac_frame(phi, robot, gcfg)), jp)


def landmark_points(view: HypothesisView, landmarks, kinds=None) -> np.ndarray:
    """World positions (n, 2) in ``view`` of the landmarks (of ``kinds``, default all)."""
    pts = [m.world(view) for m in landmarks if kinds is None or m.kind in kinds]
    return np.array([p for p in pts if p is not None]).reshape(-1, 2)


def within(pts: np.ndarray, xy, radius: float) -> bool:
    """Is some point of ``pts`` (n, 2) within ``radius`` of ``xy``?"""
    return bool(len(pts)) and float(np.min(np.hypot(*(pts - np.asarray(xy)).T))) <= radius


def terminals(view: HypothesisView) -> np.ndarray:
    try:
        return np.asarray(view.map.global_terminals(), float).reshape(-1, 2)
    except SkeletonError:
        return np.zeros((0, 2))


def frontiers(views: list[HypothesisView], landmarks: list[Landmark], *, explained: float, same: float,
              min_weight: float) -> list[Frontier]:
    """The open terminals of all hypotheses, merged across hypotheses.

    A terminal is closed when a felt end (``dead`` or ``blocked``) of its own hypothesis lies
    within ``explained`` of it, or a frontier given up (``gave_up``) within ``same``: the place given up is often a phantom
    end at a junction (the skeleton bulging into the far wall), and the wider radius would
    close the real arm's terminal that appears beside it later (T_bottom s1, the lower arm at
    0.72 m). Open terminals of different hypotheses within ``same`` of each other are one frontier (its
    position that of the most probable hypothesis). Frontiers of summed weight below
    ``min_weight`` are dropped. A probe given up (``probed``) closes no terminal: while the
    body steers at a mouth its sweeps often map the first metre of the arm, and that terminal is
    the arm's frontier (explored X s2: the up arm's terminal 0.21 m from the probe given up was
    closed, the exploration ended ``complete`` with 4 m of the arm unseen; session 31)."""
    found: list[dict] = []
    for v in views:
        marks = landmark_points(v, landmarks, ENDS)
        given = landmark_points(v, landmarks, ("gave_up",))
        for t in terminals(v):
            if within(marks, t, explained) or within(given, t, same):
                continue
            for f in found:
                if v.id not in f["hyps"] and np.hypot(*(f["xy"] - t)) <= same:
                    f["hyps"].append(v.id)
                    f["weight"] += v.share
                    break
            else:
                found.append({"xy": t, "weight": v.share, "owner": v.id, "hyps": [v.id]})
    return [Frontier(tuple(float(c) for c in f["xy"]), float(f["weight"]), f["owner"], tuple(f["hyps"]))
            for f in found if f["weight"] >= min_weight]

"""Shared fixtures and the test tiers.

* ``pytest`` runs everything (CI and the README); ``pytest -m "not slow"`` is the newcomer's
  minute: it leaves out the Bullet physics (every ``bullet`` test is also ``slow``) and the long
  end-to-end runs marked ``slow``.
* ``shared_worlds``: the six study worlds in ``../shared/worlds`` beside the checkout, or, in a
  clone outside that layout, the copy of them in ``tests/data/study_worlds`` (kept equal to them
  by ``test_worlds.py``), so the tests that need them always run.
* :func:`synthetic_experience` (seeded, cached per session) and :func:`body_sensed`, the
  body-swept sensing stand-in the filter tests feed the mappers with (``from conftest import``).
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from shapely.geometry import LineString
from shapely.ops import unary_union

SHARED_WORLDS = Path(__file__).resolve().parents[2] / "shared" / "worlds"
STUDY_WORLDS_COPY = Path(__file__).resolve().parent / "data" / "study_worlds"


def pytest_collection_modifyitems(config, items):
    slow = pytest.mark.slow
    for item in items:
        if item.get_closest_marker("bullet") is not None:
            item.add_marker(slow)


@pytest.fixture(scope="session")
def shared_worlds() -> list[Path]:
    files = sorted(SHARED_WORLDS.glob("*.json")) if SHARED_WORLDS.is_dir() else []
    return files or sorted(STUDY_WORLDS_COPY.glob("*.json"))


def body_sensed(record, width: float = 0.18):
    """A sensed node without the sensing pipeline: the GPAC of the rest posture as the curve and
    the union of the swept body outlines (snapshots and rest, buffered by ``width``) as the hull."""
    from mhmap.geometry.gpac import gpac
    from mhmap.geometry.kinematics import joint_points
    polys = [LineString(joint_points(phi, 0.15, root=20, root_pose=pose)).buffer(width, quad_segs=4)
             for phi, pose in zip(list(record.snapshots) + [record.rest_phi],
                                  list(record.snapshot_poses) + [np.zeros(3)])]
    return SimpleNamespace(curves=[gpac(record.rest_phi).points], hull=unary_union(polys).buffer(0))


_EXPERIENCES: dict = {}


def synthetic_experience(world: str, seed: int = 0, n: int | None = None):
    """The route-planned synthetic experience of ``world`` (nominal motion noise), first ``n`` nodes."""
    import sim.synthetic as synthetic
    key = (world, seed, n)
    if key not in _EXPERIENCES:
        src = synthetic.SyntheticSource(world, seed=seed, motion_noise=synthetic.DEFAULT_MOTION_NOISE)
        _EXPERIENCES[key] = src.run(max_nodes=n)
    return _EXPERIENCES[key]

"""The mapping job: an experience in, a run directory out (DESIGN.md run artifacts).

``MappingPipeline(cfg, mapper_kind, seed).run(experience, run_dir, progress=True)``:

* senses every node once (``mhmap.sensing.SpatialSensor``) and feeds the mapper node by node;
* the first node's pose is the start pose the brain is told (``experience.meta['start']``), taken
  as the pose of its GPAC frame: the start pose describes the body as a whole (DESIGN: "the body
  lies straight", where body-midpoint and GPAC frames coincide); the synthetic source puts the
  GPAC frame, not segment N/2, at the start pose when the rest posture is a wave;
* writes ``map.json``, ``trajectory.csv`` (est_* = the mapper's node poses; true_* copied from
  ``truth_gpac_pose`` when present — the only place truth is read, never by the mapper),
  ``run.json`` (via :class:`mhmap.io.run_dir.RunDir`) and ``map.png`` (the map alone: the brain
  has no walls to draw);
* checkpoints every ``checkpoint_every`` nodes: the mapper state, the next node and a fingerprint
  of the job are pickled atomically to ``checkpoint.pkl``; a rerun with the same job resumes
  after the last checkpoint and gives the identical result; the checkpoint is removed when the
  run completes.
"""
from __future__ import annotations

import hashlib
import logging
import time
from pathlib import Path

import numpy as np

from .config import MhmapConfig, to_dict
from .errors import MhmapError
from .io.experience import Experience
from .io.run_dir import RunDir, atomic_pickle, load_checkpoint, trajectory_rows
from .mappers import make_mapper
from .sensing.held_joints import with_held_means

log = logging.getLogger(__name__)

CHECKPOINT = "checkpoint.pkl"


class PipelineError(MhmapError, ValueError):
    pass


def fingerprint(experience: Experience, mapper_kind: str, seed: int, cfg: MhmapConfig) -> str:
    """Hash of everything that decides the result (the brain's inputs, mapper, seed, config)."""
    h = hashlib.sha256()
    h.update(repr((mapper_kind, int(seed), to_dict(cfg))).encode())
    h.update(repr(experience.meta.get("start")).encode())
    for n in experience.nodes:
        h.update(f"{n.node}|{n.sweep}|{n.action}".encode())
        for a in (n.rest_phi, n.snapshots, n.snapshot_poses, n.motion):
            h.update(np.ascontiguousarray(a, np.float64).tobytes())
    return h.hexdigest()


def start_pose(experience: Experience) -> np.ndarray:
    st = experience.meta.get("start")
    if st is None:
        raise PipelineError("experience meta has no 'start' pose: the mapper needs the known start pose")
    if isinstance(st, dict):
        st = [st.get("x"), st.get("y"), st.get("theta")]
    a = np.asarray(st, float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise PipelineError(f"experience meta 'start' must be finite (x, y, theta), got {st!r}")
    return a


class MappingPipeline:
    def __init__(self, cfg: MhmapConfig | None = None, mapper_kind: str = "junction", seed: int = 0,
                 checkpoint_every: int = 10, command: str = "map", sensor=None, stop_after: int | None = None):
        self.cfg = cfg or MhmapConfig()
        self.mapper_kind = mapper_kind
        self.seed = int(seed)
        self.checkpoint_every = max(1, int(checkpoint_every))
        self.command = command
        self._sensor = sensor
        self.stop_after = stop_after          # tests: stop (as if killed) after this many nodes

    @property
    def sensor(self):
        if self._sensor is None:
            from .sensing.pipeline import SpatialSensor
            self._sensor = SpatialSensor(self.cfg)
        return self._sensor

    def run(self, experience: Experience, run_dir, progress: bool = True) -> dict:
        if len(experience) == 0:
            raise PipelineError("the experience has no nodes")
        x0 = start_pose(experience)
        fp = fingerprint(experience, self.mapper_kind, self.seed, self.cfg)
        run_dir = Path(run_dir)
        ck_path = run_dir / CHECKPOINT
        state = load_checkpoint(ck_path, fp, log)
        rd = RunDir(run_dir, self.command, experience.meta.get("world"), self.seed,
                    {"mapper": self.mapper_kind, "mhmap": to_dict(self.cfg)})
        rd.update(nodes=len(experience), source=experience.meta.get("source"))
        if state is None:
            rng = np.random.default_rng(self.seed)
            mapper = make_mapper(self.mapper_kind, self.cfg, rng)
            mapper.set_origin(x0)
            done, timings = 0, {"sensing": 0.0, "mapping": 0.0}
        else:
            mapper, done, timings = state["mapper"], state["done"], state["timings"]
            log.info("resuming %s at node %d of %d", run_dir, done, len(experience))
            rd.update(resumed_at=done)
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=len(experience), initial=done, desc=f"{self.mapper_kind} mapping", unit="node",
                       leave=False)
        try:
            for i in range(done, len(experience)):
                if self.stop_after is not None and i >= self.stop_after:
                    raise KeyboardInterrupt(f"stopped after {i} nodes")
                rec = with_held_means(experience.nodes[i])    # the held joints read once (σ > 0)
                t0 = time.perf_counter()
                sensed = self.sensor.process(rec)
                t1 = time.perf_counter()
                mapper.add_node(rec, sensed)
                t2 = time.perf_counter()
                timings["sensing"] += t1 - t0
                timings["mapping"] += t2 - t1
                if bar is not None:
                    bar.update(1)
                if (i + 1) % self.checkpoint_every == 0 and i + 1 < len(experience):
                    atomic_pickle(ck_path, {"fingerprint": fp, "mapper": mapper, "done": i + 1, "timings": timings})
        except BaseException as exc:
            rd.finish("interrupted" if isinstance(exc, KeyboardInterrupt) else "failed", f"{type(exc).__name__}: {exc}")
            raise
        finally:
            if bar is not None:
                bar.close()
        return self._finish(rd, experience, mapper, timings, ck_path)

    def _finish(self, rd: RunDir, experience: Experience, mapper, timings, ck_path: Path) -> dict:
        map_dict = mapper.to_map_dict()
        rd.write_map(map_dict)
        poses = mapper.poses
        rd.write_trajectory(trajectory_rows(experience.nodes, poses))
        if hasattr(mapper, "write_artifacts"):      # e.g. the particle filter's population.jsonl
            mapper.write_artifacts(rd.path)
        try:
            from .viz.map_plot import save_map_png
            save_map_png(rd.file("map.png"), map_dict, poses=poses,
                         title=f"{experience.meta.get('world', '?')} — {self.mapper_kind} mapper, {len(poses)} nodes")
        except Exception as exc:  # a picture must never lose a finished map
            log.warning("map picture failed: %s", exc)
        for k, v in timings.items():
            rd.timing(k, v)
        rd.finish("done", "completed", map_junctions=len(map_dict.get("junctions", [])),
                  skeletons=len(map_dict.get("skeletons", [])))
        if ck_path.exists():
            ck_path.unlink()
        return map_dict

"""The exploration job: a body in a world, the brain's Explorer, a run directory (DESIGN.md).

``explore_world(world, seed, out, body="kinematic", ...)`` builds the body (``kinematic``: the
synthetic posture/sweep model driven by commands, :mod:`sim.kinematic_body`; ``bullet``: the
pybullet snake, :mod:`sim.bullet_body`), the mapper and the :class:`mhmap.explore.Explorer`, and
runs the loop online until the explorer says ``complete`` / ``stuck`` or the budget is spent
(``budget``). After every move the whole state (explorer with its mapper, the body's state, the
harness record) is pickled atomically to ``checkpoint.pkl``; a rerun with the same arguments
resumes from it (budgets may differ: a run stopped by its budget continues with a larger one).
At the end the run directory gets ``run.json`` (exit reason, per-step log, timings with the
physics time), ``trajectory.csv``, ``map.json``, ``experience.npz``, ``population.jsonl`` (pf),
the pictures, and ``explore_state.pkl`` — the final state, from which ``mhmap navigate`` starts.

The harness (this module) reads ground truth only to record it: the true tips after each move,
for the fraction of the true centreline the leading tips passed (``visited``).
"""
from __future__ import annotations

import hashlib
import logging
import time
from pathlib import Path

import numpy as np

from mhmap.config import MhmapConfig, to_dict
from mhmap.errors import UserError
from mhmap.explore.explorer import Explorer
from mhmap.io.experience import Experience
from mhmap.io.run_dir import RunDir, atomic_pickle, load_checkpoint, trajectory_rows
from mhmap.mappers import MapperError, make_mapper
from mhmap.sensing.pipeline import SpatialSensor

log = logging.getLogger(__name__)

BODIES = ("kinematic", "bullet")
CHECKPOINT = "checkpoint.pkl"
FINAL_STATE = "explore_state.pkl"
STATE_VERSION = 1


def make_body(kind: str, world, seed: int, cfg: MhmapConfig, joint_noise: float = 0.0, motion_noise_scale: float = 1.0):
    if kind == "kinematic":
        from .kinematic_body import KinematicBody
        from .synthetic import DEFAULT_MOTION_NOISE
        return KinematicBody(world, seed=seed, joint_noise=joint_noise,
                             motion_noise=np.asarray(DEFAULT_MOTION_NOISE) * motion_noise_scale)
    if kind == "bullet":
        if joint_noise or motion_noise_scale != 1.0:
            raise UserError("--joint-noise / --motion-noise-scale apply to the kinematic body only")
        from .bullet_body import BulletBody
        return BulletBody(world, seed=seed, cfg=cfg)
    raise UserError(f"unknown body {kind!r}; expected one of {BODIES}")


def fingerprint(job: dict) -> str:
    return hashlib.sha256(repr(sorted(job.items())).encode()).hexdigest()


def load_state(path: Path, fp: str | None = None) -> dict | None:
    """A saved exploration state, or None if absent, unreadable or of another job."""
    return load_checkpoint(path, fp, log, version=STATE_VERSION)


class TipTrack:
    """Harness record of the true tips after every move (truth, never given to the brain)."""

    def __init__(self):
        self.tails: list = []
        self.heads: list = []
        self.start_body: list | None = None

    def add(self, body) -> None:
        if self.start_body is None:
            self.start_body = np.asarray(body.true_points(), float).round(5).tolist()
        tail, head = body.true_tips()
        self.tails.append(np.asarray(tail, float).round(5).tolist())
        self.heads.append(np.asarray(head, float).round(5).tolist())

    def visited(self, world, tol: float = 0.2) -> float:
        """Fraction of the true centreline within ``tol`` of where the robot has been: the body
        at the start, and the paths of the leading tips (head, and tail: it leads on backward
        moves), tips joined by straight chords between moves."""
        from scipy.spatial import cKDTree
        from .truth import truth_of
        paths = [self.heads, self.tails] + ([self.start_body] if self.start_body is not None else [])
        pts = [_chords(np.array(p)) for p in paths]
        pts = np.vstack([p for p in pts if len(p)])
        d, _ = cKDTree(pts).query(truth_of(world).centreline_points())
        return float(np.mean(d <= tol))


def _chords(p: np.ndarray, ds: float = 0.02) -> np.ndarray:
    """The polyline's vertices and points at most ``ds`` apart between them (unlike
    ``sim.evaluate``'s resampling, every tip position itself is kept)."""
    if len(p) < 2:
        return p.reshape(-1, 2)
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:]):
        n = max(int(np.ceil(np.hypot(*(b - a)) / ds)), 1)
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(out)


def _job(world, seed, out, body, mapper, cfg, joint_noise, motion_noise_scale, max_steps, max_minutes):
    """Check an exploration job before any work; returns the world, the run directory (made)
    and the job's fingerprint (everything that decides the result; budgets excluded)."""
    from .worlds import load_world
    w = load_world(world)
    if body not in BODIES:
        raise UserError(f"unknown body {body!r}; expected one of {BODIES}")
    if max_steps is not None and max_steps < 0:
        raise UserError(f"--max-steps must be >= 0, got {max_steps}")
    if max_minutes is not None and not max_minutes > 0:
        raise UserError(f"--max-minutes must be positive, got {max_minutes}")
    if joint_noise < 0 or motion_noise_scale < 0:
        raise UserError("noise levels must be non-negative")
    try:
        make_mapper(mapper, cfg, np.random.default_rng(seed))
    except MapperError as exc:
        raise UserError(str(exc)) from None
    if mapper not in ("pf", "junction"):
        raise UserError(f"exploration reads skeleton-map hypotheses: --mapper must be pf or junction, got {mapper!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    job = {"world": w.name, "walls": repr(w.walls), "seed": int(seed), "body": body, "mapper": mapper,
           "config": repr(to_dict(cfg)), "joint_noise": float(joint_noise), "motion_noise_scale": float(motion_noise_scale)}
    return w, out, fingerprint(job)


def _save(path: Path, fp: str, ex, body, tips, wall: float) -> None:
    """The whole exploration state (a checkpoint, or the final state navigation starts from)."""
    atomic_pickle(path, {"version": STATE_VERSION, "fingerprint": fp, "explorer": ex, "body": body.state(),
                         "tips": tips, "wall": wall})


def explore_world(world, seed: int, out, body: str = "kinematic", mapper: str = "pf", cfg: MhmapConfig | None = None,
                  joint_noise: float = 0.0, motion_noise_scale: float = 1.0, max_steps: int | None = None,
                  max_minutes: float | None = None, progress: bool = True, stop_after: int | None = None) -> dict:
    """Explore ``world`` and write the run directory ``out`` (see the module docstring);
    returns the run's summary (also in run.json). ``stop_after`` (tests) raises
    KeyboardInterrupt after that many moves, as a kill would."""
    cfg = cfg or MhmapConfig()
    w, out, fp = _job(world, seed, out, body, mapper, cfg, joint_noise, motion_noise_scale, max_steps, max_minutes)
    rd = RunDir(out, "explore", w.name, seed, {"mapper": mapper, "body": body, "joint_noise": joint_noise,
                                               "motion_noise_scale": motion_noise_scale, "mhmap": to_dict(cfg)})
    the_body = make_body(body, w, seed, cfg, joint_noise, motion_noise_scale)
    sensor = SpatialSensor(cfg)
    st = load_state(out / CHECKPOINT, fp) or load_state(out / FINAL_STATE, fp)
    t_wall = time.perf_counter()
    try:
        if st is None:
            ex = Explorer(the_body, make_mapper(mapper, cfg, np.random.default_rng(seed)), sensor, cfg)
            tips = TipTrack()
            ex.begin()
            tips.add(the_body)
            spent = 0.0
        else:
            ex, tips, spent = st["explorer"], st["tips"], st["wall"]
            ex.attach(the_body, sensor)
            the_body.restore(st["body"])
            if ex.exit_reason == "budget":
                ex.exit_reason = None
            rd.update(resumed_at=len(ex.steps))
            log.info("explore: resuming %s after %d moves", out, len(ex.steps))
        bar = _progress(progress, max_steps, len(ex.steps))

        def on_step(e, rec):
            tips.add(the_body)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(dist=f"{_distance(e):.1f}m", hyps=rec["live_hypotheses"], frontiers=rec["frontiers"],
                                status=rec["status"])
            _save(out / CHECKPOINT, fp, e, the_body, tips, spent + time.perf_counter() - t_wall)
            if stop_after is not None and len(e.steps) >= stop_after:
                raise KeyboardInterrupt(f"stopped after {len(e.steps)} moves")

        try:
            ex.run(max_steps=max_steps, max_minutes=max_minutes, on_step=on_step)
        finally:
            if bar is not None:
                bar.close()
        wall = spent + time.perf_counter() - t_wall
        _save(out / FINAL_STATE, fp, ex, the_body, tips, wall)
        if (out / CHECKPOINT).exists():
            (out / CHECKPOINT).unlink()
        return write_outputs(rd, ex, the_body, tips, w, mapper, wall)
    except BaseException as exc:
        rd.finish("interrupted" if isinstance(exc, KeyboardInterrupt) else "failed", f"{type(exc).__name__}: {exc}")
        raise
    finally:
        if hasattr(the_body, "close"):
            the_body.close()


def _progress(on: bool, total, initial: int):
    if not on:
        return None
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, desc="explore", unit="move", leave=False)


def _distance(ex: Explorer) -> float:
    """The body's own estimate of the distance it travelled (sum of its step motions)."""
    return float(sum(np.hypot(*n.motion[:2]) for n in ex.nodes))


def write_outputs(rd: RunDir, ex: Explorer, body, tips: TipTrack, world, mapper_kind: str, wall: float) -> dict:
    """run.json, trajectory.csv, map.json, experience.npz, population.jsonl and pictures."""
    m = ex.mapper.to_map_dict()
    rd.write_map(m)
    rd.write_trajectory(trajectory_rows(ex.nodes, ex.mapper.poses))
    meta = dict(body.meta(), steps=ex.steps, exit_reason=ex.exit_reason)
    Experience(ex.nodes, meta=meta).save(rd.file("experience.npz"))
    if hasattr(ex.mapper, "write_artifacts"):
        ex.mapper.write_artifacts(rd.path)
    for k, v in ex.timings.items():
        rd.timing(k, v)
    rd.timing("physics", ex.timings["body"])
    rd.timing("explore_wall", wall)
    statuses = [s["status"] for s in ex.steps]
    summary = {"exit_reason": ex.exit_reason, "moves": len(ex.steps), "nodes": len(ex.nodes),
               "statuses": {k: statuses.count(k) for k in dict.fromkeys(statuses)},
               "distance_est": round(_distance(ex), 3), "visited": round(tips.visited(world), 4),
               "landmarks": [{"kind": lm.kind, "node": lm.node, "xy": list(lm.xy)} for lm in ex.landmarks]}
    try:
        from .pictures import save_map_over_walls
        save_map_over_walls(rd.path, m, world, f"{world.name} seed {rd.info['seed']}: explored ({summary['exit_reason']}, "
                                               f"{len(ex.steps)} moves), {mapper_kind} map over the true walls")
        from mhmap.viz.map_plot import save_map_png
        save_map_png(rd.file("map.png"), m, poses=ex.mapper.poses, title=f"{world.name}: the brain's map")
    except Exception as exc:      # a picture must never lose a finished map
        log.warning("map picture failed: %s", exc)
    rd.finish("done", ex.exit_reason, steps=ex.steps, summary=summary,
              harness={"true_heads": tips.heads, "true_tails": tips.tails})
    return summary

"""The run directory of DESIGN.md: run.json, trajectory.csv, map.json, experience.npz, pictures.

Writes are atomic (temp file + rename) so a killed run never leaves a half-written artifact;
``run.json`` is rewritten with ``status`` as the run progresses (``running`` → ``done`` /
``failed``) so an interrupted run says so.
"""
from __future__ import annotations

import csv
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

TRAJECTORY_COLUMNS = ["node", "action", "sweep", "est_x", "est_y", "est_theta", "true_x", "true_y", "true_theta"]


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def atomic_write_text(path: Path, text: str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def atomic_pickle(path, obj) -> None:
    """Pickle ``obj`` to ``path`` through a synced temp file and a rename (a kill leaves the old
    file or the new one, never half of one)."""
    import pickle
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        pickle.dump(obj, fh, protocol=pickle.HIGHEST_PROTOCOL)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def load_checkpoint(path, fingerprint: str | None = None, log=None, **expect) -> dict | None:
    """A checkpoint written by :func:`atomic_pickle`, or None (starting over) when it is absent,
    unreadable, or of another job: its ``fingerprint`` (when given) or any ``expect``-ed key
    differs. Reasons are logged as warnings on ``log``."""
    import pickle
    path = Path(path)
    if not path.exists():
        return None
    try:
        with open(path, "rb") as fh:
            state = pickle.load(fh)
    except Exception as exc:
        if log is not None:
            log.warning("%s: unreadable checkpoint (%s); starting over", path, exc)
        return None
    want = dict(expect, **({} if fingerprint is None else {"fingerprint": fingerprint}))
    if any(state.get(k) != v for k, v in want.items()):
        if log is not None:
            log.warning("%s: checkpoint is of another job; starting over", path)
        return None
    return state


def trajectory_rows(records, poses) -> list[dict]:
    """trajectory.csv rows of node records and their estimated GPAC poses (``est_*``); the
    ``true_*`` columns are the records' harness truth where they carry it."""
    rows = []
    for rec, p in zip(records, poses):
        t = rec.truth_gpac_pose
        rows.append({"node": rec.node, "action": rec.action, "sweep": rec.sweep,
                     "est_x": p[0], "est_y": p[1], "est_theta": p[2],
                     "true_x": None if t is None else t[0], "true_y": None if t is None else t[1],
                     "true_theta": None if t is None else t[2]})
    return rows


def write_json(path, data: Any) -> None:
    atomic_write_text(Path(path), json.dumps(data, indent=1, default=_default, allow_nan=False))


def versions() -> dict:
    """Versions of Python and the brain's libraries (installed distributions, read from their
    metadata: nothing is imported, so the body's simulator never loads into the brain)."""
    from importlib import metadata
    out = {"python": sys.version.split()[0], "platform": platform.platform()}
    for dist in ("mhmap", "numpy", "scipy", "numba", "pybullet", "opencv-python-headless", "shapely", "networkx", "joblib"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return out


class RunDir:
    """One run's output directory."""

    def __init__(self, path, command: str, world: str | None, seed: int | None, config: Mapping | None = None):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.t0 = time.time()
        self.info: dict[str, Any] = {
            "command": command, "world": world, "seed": seed, "config": dict(config or {}),
            "versions": versions(), "status": "running", "exit_reason": None,
            "started": time.strftime("%Y-%m-%dT%H:%M:%S"), "timings": {},
        }
        self.write_run_json()

    def file(self, name: str) -> Path:
        return self.path / name

    def update(self, **kv) -> None:
        self.info.update(kv)
        self.write_run_json()

    def timing(self, name: str, seconds: float) -> None:
        self.info["timings"][name] = round(float(seconds), 4)

    def write_run_json(self) -> None:
        self.info["timings"]["wall_total"] = round(time.time() - self.t0, 4)
        write_json(self.file("run.json"), self.info)

    def finish(self, status: str = "done", exit_reason: str = "completed", **kv) -> None:
        self.info.update(kv)
        self.info["status"] = status
        self.info["exit_reason"] = exit_reason
        self.write_run_json()

    def write_trajectory(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Rows with the DESIGN.md columns; missing truth values are written empty."""
        tmp = self.file("trajectory.csv.tmp")
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=TRAJECTORY_COLUMNS, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({k: (_fmt(r.get(k)) if k not in ("node", "action", "sweep") else r.get(k)) for k in TRAJECTORY_COLUMNS})
        os.replace(tmp, self.file("trajectory.csv"))

    def write_map(self, map_dict: Mapping[str, Any]) -> None:
        if map_dict.get("frame") != "world":
            raise ValueError("map.json must be in the world frame (frame: 'world')")
        write_json(self.file("map.json"), map_dict)


def _fmt(v):
    if v is None:
        return ""
    v = float(v)
    return f"{v:.6f}"


def read_trajectory(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))

"""Scoring a run directory against a world's ground truth (issue 5's evaluator).

Metrics:
  * topology — the map's junction count equals the truth's, and every true junction has a map
    junction within ``junction_tol`` (0.4 m);
  * coverage — fraction of the true centreline (sampled every 2 cm) within ``coverage_tol``
    (0.2 m) of the map's skeleton polylines;
  * centreline error — mean distance from the map's skeleton points to the true centreline;
  * ATE — RMS position error of the node poses of ``trajectory.csv`` (est vs true, world frame,
    no re-alignment: the start pose is known), and the final-node error.

These are the strict reading: the map is scored where it lies, tied to the known start pose.
Beside them, the *aligned* reading (``aligned_*``): the same metrics after the rigid motion
(rotation and translation, least squares over the node positions: Kabsch) that best lays the
believed node poses on the true ones — the map's shape with its drift from the start removed
(issue 15: "look at how the map is tied to the known start pose as well as at its shape").
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from mhmap.geometry.poses import rigid_fit, transform_points
from mhmap.io.run_dir import read_trajectory
from sim.truth import truth_of
from sim.worlds import load_world
from mhmap.errors import MhmapError


class RunError(MhmapError, ValueError):
    pass


def _densify(poly: np.ndarray, spacing: float = 0.02) -> np.ndarray:
    poly = np.asarray(poly, float).reshape(-1, 2)
    if len(poly) < 2:
        return poly
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    d = np.concatenate([[0], np.cumsum(seg)])
    t = np.arange(0.0, d[-1] + 1e-9, spacing)
    return np.column_stack([np.interp(t, d, poly[:, 0]), np.interp(t, d, poly[:, 1])])


def load_map(run_dir) -> dict:
    p = Path(run_dir) / "map.json"
    if not p.exists():
        raise RunError(f"{run_dir}: no map.json")
    try:
        m = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise RunError(f"{p}: not JSON ({exc.msg} at line {exc.lineno})") from None
    for k in ("frame", "skeletons", "junctions"):
        if k not in m:
            raise RunError(f"{p}: missing key {k!r}")
    if m["frame"] != "world":
        raise RunError(f"{p}: frame is {m['frame']!r}, expected 'world'")
    return m


def map_points(m: dict, spacing: float = 0.02) -> np.ndarray:
    pts = [_densify(np.asarray(pl, float), spacing) for sk in m["skeletons"] for pl in sk.get("polylines", []) if len(pl) >= 1]
    return np.vstack(pts) if pts else np.zeros((0, 2))


def _map_metrics(pts, mj, tr, truth_pts, junction_tol: float, coverage_tol: float) -> dict:
    """Topology, coverage and centreline error of map points ``pts`` and junctions ``mj``."""
    res: dict = {"map_junctions": len(mj)}
    if tr.n_junctions:
        if len(mj):
            d = np.linalg.norm(tr.junctions[:, None, :] - mj[None, :, :], axis=2).min(axis=1)
            res["junction_errors"] = [round(float(v), 3) for v in d]
            found = bool(np.all(d <= junction_tol))
        else:
            res["junction_errors"] = []
            found = False
    else:
        found = True
    res["topology_ok"] = bool(len(mj) == tr.n_junctions and found)
    if len(pts):
        dmap, _ = cKDTree(pts).query(truth_pts)
        res["coverage"] = round(float(np.mean(dmap <= coverage_tol)), 4)
        res["centreline_error"] = round(float(np.mean(tr.distance_to_centreline(pts))), 4)
    else:
        res["coverage"] = 0.0
        res["centreline_error"] = math.nan
    return res


def evaluate(run_dir, world, junction_tol: float = 0.4, coverage_tol: float = 0.2) -> dict:
    """The metrics of the module docstring for ``run_dir`` in ``world``: the strict reading, and
    the aligned one (``aligned_*``, ``alignment`` = (dx, dy, dθ)) where ``trajectory.csv``
    has node poses with their truth."""
    run_dir = Path(run_dir)
    w = load_world(world)
    tr = truth_of(w)
    m = load_map(run_dir)
    pts = map_points(m)
    truth_pts = tr.centreline_points()
    res: dict = {"run": str(run_dir), "world": w.name, "true_junctions": tr.n_junctions}
    mj = np.array([j["xy"] for j in m["junctions"]], float).reshape(-1, 2)
    res.update(_map_metrics(pts, mj, tr, truth_pts, junction_tol, coverage_tol))
    tp = run_dir / "trajectory.csv"
    if tp.exists():
        rows = read_trajectory(tp)
        est = np.array([[float(r["est_x"]), float(r["est_y"])] for r in rows if r["true_x"] != "" and r["est_x"] != ""]).reshape(-1, 2)
        true = np.array([[float(r["true_x"]), float(r["true_y"])] for r in rows if r["true_x"] != "" and r["est_x"] != ""]).reshape(-1, 2)
        if len(est):
            err = np.linalg.norm(est - true, axis=1)
            res["ate"] = round(float(np.sqrt(np.mean(err ** 2))), 4)
            res["final_error"] = round(float(err[-1]), 4)
            res["nodes"] = len(est)
            f = rigid_fit(est, true)
            al = _map_metrics(transform_points(f, pts), transform_points(f, mj), tr, truth_pts, junction_tol, coverage_tol)
            res.update({f"aligned_{k}": v for k, v in al.items() if k != "map_junctions"})
            res["aligned_ate"] = round(float(np.sqrt(np.mean(np.sum((transform_points(f, est) - true) ** 2, axis=1)))), 4)
            res["alignment"] = [round(float(f[0]), 4), round(float(f[1]), 4), round(float(f[2]), 5)]
    return res

"""Harness pictures: the brain's map drawn over the true walls (the brain never sees walls)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mhmap.io.run_dir import read_trajectory
from mhmap.viz.map_plot import save_map_png


def save_map_over_walls(out: Path, map_dict: dict, world, title: str) -> None:
    """``out``/map_over_walls.png: the map, the estimated and the true node poses of the run's
    trajectory.csv, over the world's walls (harness picture)."""
    rows = read_trajectory(Path(out) / "trajectory.csv")
    est, true = ([[float(r[f"{col}_{k}"]) for k in ("x", "y", "theta")] for r in rows] for col in ("est", "true"))
    save_map_png(Path(out) / "map_over_walls.png", map_dict, poses=np.array(est).reshape(-1, 3),
                 walls=world.walls, true_poses=np.array(true).reshape(-1, 3), title=title)

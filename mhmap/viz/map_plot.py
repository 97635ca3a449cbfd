"""Pictures of a skeleton map (matplotlib, Agg): skeletons, junctions, node poses.

The brain draws its map alone; ``walls`` (a list of (n, 2) polylines) is an optional overlay that
only the simulator side passes in (``sim.commands.synth``), since the brain never sees the walls.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np


def _mpl():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def draw_map(ax, map_dict: Mapping, poses: np.ndarray | None = None, walls: Sequence | None = None,
             true_poses: np.ndarray | None = None, hulls: Sequence | None = None) -> None:
    """Draw a map.json dictionary (world frame) on ``ax``."""
    if walls is not None:
        for wl in walls:
            wl = np.asarray(wl, float)
            ax.plot(wl[:, 0], wl[:, 1], color="0.35", lw=1.0)
    if hulls is not None:
        for h in hulls:
            h = np.asarray(h, float)
            ax.fill(h[:, 0], h[:, 1], color="tab:blue", alpha=0.04, lw=0)
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive"]
    for k, sk in enumerate(map_dict.get("skeletons", [])):
        c = colours[k % len(colours)]
        for n, pl in enumerate(sk.get("polylines", [])):
            pl = np.asarray(pl, float).reshape(-1, 2)
            if len(pl):
                ax.plot(pl[:, 0], pl[:, 1], color=c, lw=2.0, label=f"skeleton {sk['id']}" if n == 0 else None)
        bp = sk.get("branch_point")
        if bp is not None:
            ax.plot([bp[0]], [bp[1]], "o", mfc="none", mec=c, ms=9)
    for j in map_dict.get("junctions", []):
        ax.plot([j["xy"][0]], [j["xy"][1]], "k*", ms=13, label="junction")
    if true_poses is not None and len(true_poses):
        tp = np.asarray(true_poses, float)
        ax.plot(tp[:, 0], tp[:, 1], ".", color="0.6", ms=3, label="true node poses")
    if poses is not None and len(poses):
        p = np.asarray(poses, float)
        ax.plot(p[:, 0], p[:, 1], ".", color="k", ms=3, label="node poses")
        L = 0.15
        ax.quiver(p[:, 0], p[:, 1], L * np.cos(p[:, 2]), L * np.sin(p[:, 2]), angles="xy", scale_units="xy",
                  scale=1, width=0.002, color="k")
    ax.set_aspect("equal")
    h, lab = ax.get_legend_handles_labels()
    uniq = dict(zip(lab, h))
    if uniq:
        ax.legend(uniq.values(), uniq.keys(), fontsize=7, loc="best")


def save_map_png(path, map_dict: Mapping, poses=None, walls=None, title: str | None = None, true_poses=None,
                 hulls=None) -> Path:
    plt = _mpl()
    fig, ax = plt.subplots(figsize=(8, 7), dpi=110)
    draw_map(ax, map_dict, poses=poses, walls=walls, true_poses=true_poses, hulls=hulls)
    if title:
        ax.set_title(title, fontsize=9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(path)
    return path

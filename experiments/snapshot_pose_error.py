"""The sweeps' snapshot poses against the harness truth: as recorded, and after the reference
stabilization of section 2.5.2 (:func:`mhmap.sensing.posture_image.stabilize_poses`).

    python -m experiments.snapshot_pose_error RUN_DIR [RUN_DIR ...]

Each node's ``snapshot_poses`` are the brain's body-frame poses of its sweep's snapshots in the
node frame; the Bullet body records the true ones beside them (``extra['true_snapshot_poses']``).
Per node: the worst position [m] and heading [rad] error over its snapshots, recorded and
stabilized. Grouped by the direction of the move before the node (``f``, ``b``; ``s`` the start)
and the half the sweep moved, as median and 90th percentile. Analysis only (it reads the truth);
the brain never runs it.
"""
from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from mhmap.config import RobotConfig
from mhmap.geometry.poses import wrap_angle
from mhmap.io.experience import Experience
from mhmap.sensing.posture_image import stabilize_poses


def worst_error(poses, truth) -> tuple[float, float]:
    """(largest position error [m], largest heading error [rad]) of ``poses`` against ``truth``."""
    poses, truth = np.asarray(poses, float), np.asarray(truth, float)
    d = np.hypot(*(poses[:, :2] - truth[:, :2]).T)
    return float(d.max()), float(np.abs(wrap_angle(poses[:, 2] - truth[:, 2])).max())


def node_errors(exp: Experience, robot: RobotConfig = RobotConfig()) -> list[dict]:
    """One row per node with recorded truth: its group and its recorded and stabilized errors."""
    rows, move = [], "s"
    for n in exp.nodes:
        if n.action != "0":
            move = n.action
        truth = n.extra.get("true_snapshot_poses")
        if truth is None or len(truth) != len(n.snapshot_poses):
            continue
        rec = worst_error(n.snapshot_poses, truth)
        stab = worst_error(stabilize_poses(n.snapshots, n.snapshot_poses, n.sweep, robot), truth)
        rows.append({"node": n.node, "move": move, "sweep": n.sweep, "recorded": rec, "stabilized": stab})
    return rows


def table(rows: list[dict]) -> str:
    groups = defaultdict(list)
    for r in rows:
        groups[(r["move"], r["sweep"])].append(r)
    out = ["| move | sweep | nodes | recorded: position median / p90 [m] | heading median [rad] | "
           "stabilized: position median / p90 [m] | heading median [rad] |", "|---|---|---|---|---|---|---|"]
    for (move, sweep), rs in sorted(groups.items()):
        cells = []
        for key in ("recorded", "stabilized"):
            p = np.array([r[key][0] for r in rs])
            h = np.array([r[key][1] for r in rs])
            cells += [f"{np.median(p):.3f} / {np.percentile(p, 90):.3f}", f"{np.median(h):.3f}"]
        out.append(f"| {move} | {sweep} | {len(rs)} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="run directories (or experience.npz files) with the harness truth")
    a = ap.parse_args(argv)
    rows = []
    for run in a.runs:
        p = Path(run)
        if not p.exists():
            ap.error(f"{p}: no such run directory or experience file")
        rows += node_errors(Experience.load(p))
    if not rows:
        ap.error("no node carries the true snapshot poses (extra['true_snapshot_poses']): Bullet runs only")
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

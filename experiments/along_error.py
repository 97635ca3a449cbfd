"""The along-pipe error of a run, split into the odometer's share and the mapper's.

    python -m experiments.along_error RUN_DIR [RUN_DIR ...] [--every 3]

For every moving node of a run directory (``trajectory.csv`` with the harness truth and the
``experience.npz`` it was mapped from), in the frame of the previous node:
* the odometer's along error: the recorded motion estimate minus the true step, summed;
* the mapper's along correction: the mapped step minus the recorded motion, summed;
* the node pose error (mapped − true, world frame).

On a straight stem the first grows as a random walk (σx per gait step) and the second stays
near zero: no curve there has a shape along the pipe for a fit to correct (explore_table.md,
session 26). Analysis only (it reads the truth); the brain never runs it.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mhmap.geometry.poses import relative
from mhmap.io.experience import Experience
from mhmap.io.run_dir import read_trajectory


def along_rows(run) -> list[dict]:
    """One row per moving node of run directory ``run`` (see the module docstring)."""
    run = Path(run)
    traj = read_trajectory(run / "trajectory.csv")
    est = np.array([[float(r[k]) for k in ("est_x", "est_y", "est_theta")] for r in traj])
    true = np.array([[float(r[k]) for k in ("true_x", "true_y", "true_theta")] for r in traj])
    exp = Experience.load(run)
    if len(exp.nodes) != len(traj):
        raise ValueError(f"{run}: experience.npz has {len(exp.nodes)} nodes, trajectory.csv {len(traj)}")
    odo = mapper = 0.0
    out = []
    for i in range(1, len(traj)):
        if traj[i]["action"] == "0":
            continue
        motion = np.asarray(exp.nodes[i].motion, float)
        odo += float(motion[0] - relative(true[i - 1], true[i])[0])
        mapper += float(relative(est[i - 1], est[i])[0] - motion[0])
        out.append(dict(node=i, action=traj[i]["action"], true_x=float(true[i, 0]), true_y=float(true[i, 1]),
                        odometer_along=odo, mapper_along=mapper,
                        err_x=float(est[i, 0] - true[i, 0]), err_y=float(est[i, 1] - true[i, 1])))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--every", type=int, default=3, help="print every N-th moving node (default 3)")
    a = ap.parse_args(argv)
    if a.every < 1:
        ap.error(f"--every must be >= 1, got {a.every}")
    for run in a.runs:
        print(run)
        print(f"{'node':>5} {'act':>3} {'true x':>7} {'true y':>7} {'odometer along':>14} {'mapper along':>12} "
              f"{'pose err x':>10} {'pose err y':>10}")
        for r in along_rows(run)[::a.every]:
            print(f"{r['node']:>5} {r['action']:>3} {r['true_x']:>7.2f} {r['true_y']:>7.2f} {r['odometer_along']:>14.3f} "
                  f"{r['mapper_along']:>12.3f} {r['err_x']:>10.2f} {r['err_y']:>10.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

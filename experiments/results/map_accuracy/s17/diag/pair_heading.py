"""Heading error of the curve-on-curve step fit (map_accuracy.md, session 17), from the true poses.

    PYTHONPATH=CHECKOUT python pair_heading.py RUN_DIR [RUN_DIR ...]    [THIN=σ: sensing.thin_sigma]

1. Every moved node's front curve by ICP on the previous front sweep's curve: odometry and fit
   error sd, mean per run, percentiles.
2. Per rest posture, the front pair and the back pair (its in-place back sweep on the previous
   back sweep's curve), and their mean: whether the two halves' bows cancel.
"""
import dataclasses
import os
import sys

import numpy as np

from mhmap.config import MhmapConfig
from mhmap.geometry.poses import compose, transform_points
from mhmap.io.experience import Experience
from mhmap.mapping.icp import icp_full
from mhmap.mapping.node_geometry import node_geometry
from mhmap.sensing.pipeline import SpatialSensor


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


cfg = MhmapConfig()
if os.environ.get("THIN"):
    cfg = dataclasses.replace(cfg, sensing=dataclasses.replace(cfg.sensing, thin_sigma=float(os.environ["THIN"])))
sen = SpatialSensor(cfg)


def heading_error(ex, ngs, target: int, source: int, pred, truth) -> tuple[float, int]:
    """The fitted heading of node ``source``'s curve on node ``target``'s (placed at its true
    pose), from ``pred``, minus the true heading; and the number of matches."""
    out = icp_full(transform_points(ex.nodes[target].truth_gpac_pose, ngs[target].curve), ngs[source].curve, pred,
                   cfg.mapping.icp)
    return float(wrap(out.pose[2] - truth[2])), int(out.n_matches)


fronts, postures = [], []
for run in sys.argv[1:]:
    ex = Experience.load(f"{run}/experience.npz")
    ngs = [node_geometry(r, sen.process(r), cfg.robot, cfg.gpac) for r in ex.nodes]
    lf = lb = None
    rows = []
    for i, r in enumerate(ex.nodes):
        if r.action in "fb" and lf is not None and i > 0:
            tk = r.truth_gpac_pose
            pred = compose(ex.nodes[i - 1].truth_gpac_pose, r.motion)
            ef, n = heading_error(ex, ngs, lf, i, pred, tk)
            fronts.append((wrap(pred[2] - tk[2]), ef, n, run))
            if lb is not None and i + 1 < len(ex.nodes) and ex.nodes[i + 1].action == "0":
                eb, _ = heading_error(ex, ngs, lb, i + 1, pred, tk)
                rows.append((wrap(pred[2] - tk[2]), ef, eb, (ef + eb) / 2))
        if r.sweep == "front":
            lf = i
        else:
            lb = i
    a = np.array(rows)
    postures.append(a)
    print(run, len(a), "mean odo %.4f front %.4f back %.4f avg %.4f | sd front %.4f back %.4f avg %.4f"
          % (*a.mean(0), *a[:, 1:].std(0)))

f = np.array([x[:3] for x in fronts])
print("front pairs: mean per run", [round(float(np.mean([x[1] for x in fronts if x[3] == run])), 4) for run in sys.argv[1:]])
print(len(f), "odo sd %.4f   pair-ICP sd %.4f mean %.4f  median matches %d"
      % (f[:, 0].std(), f[:, 1].std(), f[:, 1].mean(), np.median(f[:, 2])))
print("abs pair err percentiles 50/90/max", np.round(np.percentile(np.abs(f[:, 1]), [50, 90, 100]), 4))
a = np.vstack(postures)
print("postures", len(a), "mean front %.4f back %.4f avg %.4f | sd odo %.4f front %.4f back %.4f avg %.4f"
      % (*a[:, 1:].mean(0), *a.std(0)))

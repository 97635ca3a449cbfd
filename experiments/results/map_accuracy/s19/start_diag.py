"""Start heading error of align_start's pipe axis against the truth, on the route-planned runs of
a generalize sweep (session 19): the front curve's middle (the code), the back curve's, and
both sweeps of the start posture pooled. Usage: python start_diag.py RUNS_GLOB"""
import glob
import sys

import numpy as np

from mhmap.config import MhmapConfig
from mhmap.geometry.poses import wrap_angle
from mhmap.io.experience import Experience
from mhmap.mapping.node_geometry import node_geometry
from mhmap.sensing.pipeline import SpatialSensor


def axis(curves, lo, hi):
    """Principal direction (sign along +x) of the curves' middle stretches pooled."""
    pts = []
    for c in curves:
        L = np.r_[0.0, np.cumsum(np.hypot(*np.diff(c, axis=0).T))]
        pts.append(c[(L >= lo * L[-1]) & (L <= hi * L[-1])])
    q = np.vstack(pts)
    q = q - q.mean(0)
    d = np.linalg.svd(q, full_matrices=False)[2][0]
    return float(np.arctan2(d[1], d[0])) if d[0] >= 0 else float(np.arctan2(-d[1], -d[0]))


def start_pair(run, sensor):
    """(front curve, back curve, true offset) of a run's start posture."""
    ex = Experience.load(run + "experience.npz")
    st = ex.meta["start"]
    th0 = st["theta"] if isinstance(st, dict) else st[2]
    n0, n1 = ex.nodes[0], ex.nodes[1]
    c0, c1 = (node_geometry(n, sensor.process(n)).curve for n in (n0, n1))
    return c0, c1, float(wrap_angle(th0 - n0.truth_gpac_pose[2]))


VARIANTS = {"front middle (the code)": lambda f, b: axis([f], 0.25, 0.75),
            "back middle": lambda f, b: axis([b], 0.25, 0.75),
            "both middles pooled": lambda f, b: axis([f, b], 0.25, 0.75),
            "both 10-90 % pooled": lambda f, b: axis([f, b], 0.1, 0.9),
            "both whole pooled": lambda f, b: axis([f, b], 0.0, 1.0)}

if __name__ == "__main__":
    sensor = SpatialSensor(MhmapConfig())
    err = {k: [] for k in VARIANTS}
    for run in sorted(glob.glob(sys.argv[1] if len(sys.argv) > 1 else "runs/*/")):
        f, b, ideal = start_pair(run, sensor)
        for k, fn in VARIANTS.items():
            err[k].append(fn(f, b) - ideal)
    for k, v in err.items():
        v = np.array(v)
        print(f"{k:24s} n {len(v)} mean {v.mean():+.4f} sd {v.std():.4f} rms {np.sqrt((v ** 2).mean()):.4f} "
              f"max {np.abs(v).max():.4f}")

"""Heading error of ICP of each front node's curve on the previous front curve (true pose)."""
import sys, numpy as np
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mapping.node_geometry import node_geometry
from mhmap.mapping.icp import icp_full
from mhmap.geometry.poses import compose, transform_points
def wrap(a): return (a + np.pi) % (2 * np.pi) - np.pi
import os, dataclasses
cfg = MhmapConfig()
if os.environ.get('THIN'): cfg = dataclasses.replace(cfg, sensing=dataclasses.replace(cfg.sensing, thin_sigma=float(os.environ['THIN'])))
sen = SpatialSensor(cfg)
res = []
for run in sys.argv[1:]:
    ex = Experience.load(f"{run}/experience.npz")
    ngs = [node_geometry(r, sen.process(r), cfg.robot, cfg.gpac) for r in ex.nodes]
    lastfront = None
    for i, r in enumerate(ex.nodes):
        if r.action in "fb" and lastfront is not None and i > 0:
            j = lastfront
            Tj = ex.nodes[j].truth_gpac_pose; Tk = r.truth_gpac_pose
            pred = compose(ex.nodes[i-1].truth_gpac_pose, r.motion)
            tgt = transform_points(Tj, ngs[j].curve)
            out = icp_full(tgt, ngs[i].curve, pred, cfg.mapping.icp)
            res.append((wrap(pred[2] - Tk[2]), wrap(out.pose[2] - Tk[2]), out.n_matches, r.action, run))
        if r.sweep == "front":
            lastfront = i
a = np.array([(x[0], x[1], x[2]) for x in res])
print("mean per run", [round(float(np.mean([x[1] for x in res if x[4]==run])),4) for run in sys.argv[1:]]); print(len(a), "odo sd %.4f   pair-ICP sd %.4f mean %.4f  median matches %d" % (a[:, 0].std(), a[:, 1].std(), a[:, 1].mean(), np.median(a[:, 2])))
print("abs pair err percentiles 50/90/max", np.round(np.percentile(np.abs(a[:, 1]), [50, 90, 100]), 4))

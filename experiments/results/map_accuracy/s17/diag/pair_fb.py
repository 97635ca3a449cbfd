"""Front-pair and back-pair ICP heading errors per posture, and their mean."""
import sys, os, dataclasses, numpy as np
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mapping.node_geometry import node_geometry
from mhmap.mapping.icp import icp_full
from mhmap.geometry.poses import compose, transform_points
def wrap(a): return (a + np.pi) % (2 * np.pi) - np.pi
cfg = MhmapConfig(); sen = SpatialSensor(cfg)
allr = []
for run in sys.argv[1:]:
    ex = Experience.load(f"{run}/experience.npz")
    ngs = [node_geometry(r, sen.process(r), cfg.robot, cfg.gpac) for r in ex.nodes]
    rows = []
    lf = lb = None
    for i, r in enumerate(ex.nodes):
        if r.action in "fb" and lf is not None and i + 1 < len(ex.nodes) and ex.nodes[i+1].action == "0" and lb is not None:
            Tk = r.truth_gpac_pose
            pred = compose(ex.nodes[i-1].truth_gpac_pose, r.motion)
            ef = icp_full(transform_points(ex.nodes[lf].truth_gpac_pose, ngs[lf].curve), ngs[i].curve, pred, cfg.mapping.icp)
            eb = icp_full(transform_points(ex.nodes[lb].truth_gpac_pose, ngs[lb].curve), ngs[i+1].curve, pred, cfg.mapping.icp)
            e1, e2 = wrap(ef.pose[2] - Tk[2]), wrap(eb.pose[2] - Tk[2])
            rows.append((wrap(pred[2]-Tk[2]), e1, e2, (e1 + e2) / 2))
        if r.sweep == "front": lf = i
        else: lb = i
    a = np.array(rows); allr.append(a)
    print(run, len(a), "mean odo %.4f front %.4f back %.4f avg %.4f | sd front %.4f back %.4f avg %.4f" % (*a.mean(0), *a[:, 1:].std(0)))
a = np.vstack(allr)
print("ALL", len(a), "mean front %.4f back %.4f avg %.4f | sd odo %.4f front %.4f back %.4f avg %.4f" % (*a[:, 1:].mean(0), *a.std(0)))

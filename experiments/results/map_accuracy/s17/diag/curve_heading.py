"""Per node: heading of the sensed curve placed at the TRUE gpac pose (pipe is along x)."""
import sys, numpy as np, csv
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mapping.node_geometry import node_geometry
from mhmap.geometry.poses import transform_points, compose, inverse
run = sys.argv[1]
ex = Experience.load(f"{run}/experience.npz")
cfg = MhmapConfig(); sen = SpatialSensor(cfg)
tr = {int(r['node']): r for r in csv.DictReader(open(f"{run}/trajectory.csv"))}
prev = None
for rec in ex.nodes:
    ng = node_geometry(rec, sen.process(rec), cfg.robot, cfg.gpac)
    T = rec.truth_gpac_pose
    w = transform_points(T, ng.curve)
    c = w - w.mean(0)
    u, s, vt = np.linalg.svd(c, full_matrices=False)
    d = vt[0]; 
    if d[0] < 0: d = -d
    head = np.arctan2(d[1], d[0])
    # curvature proxy: max deviation from line
    dev = c @ np.array([-d[1], d[0]])
    mot = ""
    if prev is not None and rec.action != "0":
        pred = compose(prev, rec.motion)
        mot = "motion err dth %.4f" % (pred[2] - T[2])
    t = tr[rec.node]
    print(rec.node, rec.action, rec.sweep, "curve x %.2f..%.2f head %.4f meany %.3f bow %.3f" % (w[:,0].min(), w[:,0].max(), head, w[:,1].mean(), dev.max()-dev.min()),
          "est dth %.4f" % (float(t['est_theta']) - float(t['true_theta'])), mot)
    prev = T

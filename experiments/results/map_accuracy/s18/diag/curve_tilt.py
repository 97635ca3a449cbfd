"""Tilt of each node's cut curve at its true GPAC pose against the local true pipe axis
(straight stretches only: the centreline within the curve's span turns < 0.02 rad)."""
import sys, numpy as np
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mapping.node_geometry import node_geometry
from mhmap.geometry.poses import transform_points
from sim.generator import generate_world
from sim.truth import truth_of
wrap = lambda a: (a + np.pi/2) % np.pi - np.pi/2
res = {"front": [], "back": []}
for arg in sys.argv[1:]:
    run, gs, cls = arg.split(":"); w = generate_world(int(gs), cls); tr = truth_of(w)
    cl = [np.asarray(c) for c in tr.centreline]
    ex = Experience.load(f"{run}/experience.npz"); sen = SpatialSensor(MhmapConfig())
    for rec in ex.nodes:
        ng = node_geometry(rec, sen.process(rec)); p = transform_points(np.asarray(rec.truth_gpac_pose, float), ng.curve)
        # local axis: centreline points near the curve
        best = None
        for c in cl:
            d = np.min(np.hypot(*(c[:, None, :] - p[None, :, :]).transpose(2, 0, 1)), axis=1)
            sel = c[d < 0.3]
            if len(sel) > 5 and (best is None or len(sel) > len(best)): best = sel
        if best is None: continue
        t = np.diff(best, axis=0); ang = np.arctan2(t[:, 1], t[:, 0])
        if np.ptp(np.unwrap(ang)) > 0.04: continue
        axis = np.arctan2(*(best[-1] - best[0])[::-1])
        q = p - p.mean(0); u, s, vt = np.linalg.svd(q, full_matrices=False); ca = np.arctan2(vt[0, 1], vt[0, 0])
        # signed tilt in the robot's travel frame: relative to the node's true heading
        th = rec.truth_gpac_pose[2]
        tilt = wrap(ca - axis)
        res[rec.sweep].append(tilt)
for k, v in res.items():
    v = np.array(v); print(k, len(v), "mean tilt %.4f sd %.4f" % (v.mean(), v.std()) if len(v) else "")

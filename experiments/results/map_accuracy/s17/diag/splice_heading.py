import sys, numpy as np
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mappers import make_mapper
from mhmap.pipeline import start_pose
run = sys.argv[1]; N = int(sys.argv[2])
ex = Experience.load(f"{run}/experience.npz")
cfg = MhmapConfig(); sen = SpatialSensor(cfg)
m = make_mapper("pf", cfg, np.random.default_rng(0)); m.set_origin(start_pose(ex))
for rec in ex.nodes[:N]:
    m.add_node(rec, sen.process(rec))
    h = m.ml_hyp
    T = rec.truth_gpac_pose
    print("node", rec.node, rec.action, "est", np.round(h.map.node_pose(rec.node),4), "true", np.round(T,4))
    for i, s in enumerate(h.splices if h.splices else []):
        p = np.asarray(getattr(s, "points", s))
        for lo, hi in ((-4.5,-3),(-3,-1.5),(-1.5,0),(0,1.5)):
            q = p[(p[:,0]>lo)&(p[:,0]<hi)]
            if len(q) > 3:
                a = np.polyfit(q[:,0], q[:,1], 1)
                print("   splice", i, "x[%g,%g] slope %.4f y0 %.3f" % (lo, hi, a[0], np.polyval(a,(lo+hi)/2)))

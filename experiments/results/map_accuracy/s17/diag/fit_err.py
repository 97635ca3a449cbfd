"""Raw motion-fit heading error vs odometry, relative to the previous node (pf mapper re-run).
Session 18 added the split by stretch (straight / bend: true step turn above 0.06 rad) and by
move and sweep; the session-17 lines (extending, contained) are printed first, as before."""
import sys, numpy as np
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mappers import make_mapper
from mhmap.pipeline import start_pose
import mhmap.filter.placement as pl
from mhmap.mapping.divergence import CONTAINED
rows = []
orig = pl.motion_fit
cur = {}
def wrapped(curve, pred, splices, cfg, lp):
    b = orig(curve, pred, splices, cfg, lp)
    cur["fit"] = (np.array(pred), None if b is None else (np.array(b.pose), b.kind))
    return b
pl.motion_fit = wrapped
def wrap(a): return (a + np.pi) % (2 * np.pi) - np.pi
out = []
for run in sys.argv[1:]:
    ex = Experience.load(f"{run}/experience.npz")
    cfg = MhmapConfig(); sen = SpatialSensor(cfg)
    m = make_mapper("pf", cfg, np.random.default_rng(0)); m.set_origin(start_pose(ex))
    prevT = None; prevE = None
    for rec in ex.nodes:
        cur.clear()
        m.add_node(rec, sen.process(rec))
        T = rec.truth_gpac_pose
        if "fit" in cur and prevT is not None and rec.action != "0":
            pred, f = cur["fit"]
            dtrue = wrap(T[2] - prevT[2])
            odo = wrap(rec.motion[2] - dtrue)
            if f is not None:
                fe = wrap(f[0][2] - prevE[2] - dtrue)
                out.append((odo, fe, f[1] != CONTAINED, abs(dtrue) > 0.06, rec.action == 'f', rec.sweep == 'front'))
        prevT = T; prevE = m.ml_hyp.map.node_pose(rec.node)
o = np.array(out, float)
ext, bend, fwd, front = (o[:, i] == 1 for i in range(2, 6))
for lab, sel in (("extending", ext), ("contained", ~ext), ("fwd front", fwd & front), ("fwd back", fwd & ~front),
                 ("bwd front", ~fwd & front), ("bwd back", ~fwd & ~front), ("extending straight", ext & ~bend),
                 ("extending bend", ext & bend), ("contained straight", ~ext & ~bend), ("contained bend", ~ext & bend)):
    q = o[sel]
    if len(q):
        print(lab, len(q), "odo mean %.4f" % q[:, 0].mean(), "odo sd %.4f  fit sd %.4f  fit mean %.4f  corr %.2f" % (q[:, 0].std(), q[:, 1].std(), q[:, 1].mean(), np.corrcoef(q[:, 0], q[:, 1])[0, 1]))

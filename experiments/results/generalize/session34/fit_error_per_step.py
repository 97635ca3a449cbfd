import sys, numpy as np
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.mappers import make_mapper
from mhmap.pipeline import start_pose
from mhmap.sensing.held_joints import with_held_means
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.filter import placement as PL
from mhmap.mapping import localize as LO
from mhmap.geometry.poses import compose, relative
run = sys.argv[1]
exp = Experience.load(run + '/experience.npz'); tg = np.load(run + '/experience.npz')['truth_gpac_pose']
cfg = MhmapConfig(); m = make_mapper('pf', cfg, np.random.default_rng(0)); m.set_origin(start_pose(exp))
sensor = SpatialSensor(cfg); rows = []
o_mf = PL.motion_fit
last = {}
def mf(curve, pred, splices, cfg_, lp):
    b = o_mf(curve, pred, splices, cfg_, lp); last['b'] = b
    try:
        last['np'] = o_mf(curve, pred, splices, cfg_, lp, motion_prior=False)
    except Exception:
        last['np'] = None
    return b
PL.motion_fit = mf
o_ref = PL.NodePlacement._refine
def ref(self, h, x, pred, ng, idx, rec, fit=True):
    last['b'] = None
    new = o_ref(self, h, x, pred, ng, idx, rec, fit)
    k = ng.node; prev = self.order[-1]
    pe = h.map.node_pose(prev)
    ideal = compose(pe, relative(tg[prev], tg[k]))       # the true motion from the map's previous pose
    def e(p):
        r = relative(ideal, p); return r
    b = last['b']
    if fit and h.id == self.ml_hyp.id:
        nb = last.get('np'); rows.append((k, e(pred), None if b is None else e(b.pose), e(new), None if nb is None else e(nb.pose)))
    return new
PL.NodePlacement._refine = ref
for i, n in enumerate(exp.nodes):
    n = with_held_means(n); m.add_node(n, sensor.process(n))
P = np.array([r[1] for r in rows]); F = np.array([r[2] if r[2] is not None else [np.nan]*3 for r in rows]); N = np.array([r[3] for r in rows]); Q = np.array([r[4] if r[4] is not None else [np.nan]*3 for r in rows])
np.set_printoptions(precision=4, suppress=True)
print('moving nodes', len(rows), 'fits', np.isfinite(F[:, 0]).sum())
for name, A in (('pred (odometry)', P), ('fit', F), ('fit no prior', Q), ('placed', N)):
    A = A[np.isfinite(A[:, 0])]
    print(f"{name:16s} along mean {A[:,0].mean():+.4f} sd {A[:,0].std():.4f} | lateral mean {A[:,1].mean():+.4f} sd {A[:,1].std():.4f} | heading mean {A[:,2].mean():+.4f} sd {A[:,2].std():.4f}")
if len(sys.argv) > 2:
    for r in rows: print(r[0], np.round(r[1], 3), None if r[2] is None else np.round(r[2], 3), np.round(r[3], 3))

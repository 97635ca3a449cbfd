"""Each moving node's motion fit against the TRUE centreline (a perfect map), from the true
previous pose composed with the recorded (noisy) motion: how well can the fit do at all?

    python fit_on_true_centreline.py RUN_DIR GENERATOR_SEED CLASS [noprior] [fromtruth]

``noprior``: without the 8.6 prior inside the ICP; ``fromtruth``: started at the true pose.
(``python -m experiments.fit_error RUN_DIR`` fits on a map of the earlier nodes at their true
poses instead; session 34 quotes both.)"""
import sys, numpy as np
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.held_joints import with_held_means
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mapping.node_geometry import node_geometry
from mhmap.mapping.localize import motion_fit
from mhmap.mapping.motion_noise import node_params
from mhmap.geometry.poses import compose, relative
from sim.generator import generate_world
from sim.truth import truth_of
run, seed, cls = sys.argv[1], int(sys.argv[2]), sys.argv[3]
flags = set(sys.argv[4:])
w = generate_world(seed, cls); tr = truth_of(w)
from mhmap.geometry.curves import resample_polyline
splices = [resample_polyline(np.asarray(p, float), max(int(np.hypot(*np.diff(np.asarray(p), axis=0).T).sum() / 0.02), 2)) for p in tr.centreline]
exp = Experience.load(run + '/experience.npz'); tg = np.load(run + '/experience.npz')['truth_gpac_pose']
cfg = MhmapConfig(); sensor = SpatialSensor(cfg)
P, F = [], []
for i, n in enumerate(exp.nodes):
    if i == 0 or n.action == '0':
        continue
    n = with_held_means(n)
    ng = node_geometry(n, sensor.process(n), cfg.robot, cfg.gpac)
    pred = tg[i].copy() if 'fromtruth' in flags else compose(tg[i - 1], n.motion)
    b = motion_fit(ng.curve, pred, splices, cfg, node_params(n, cfg, cfg.mapping.localize), motion_prior='noprior' not in flags)
    P.append(relative(tg[i], pred))
    F.append(relative(tg[i], b.pose) if b is not None else [np.nan] * 3)
P, F = np.array(P), np.array(F)
for name, A in (('pred', P), ('fit on the true centreline', F)):
    A = A[np.isfinite(A[:, 0])]
    print(f"{name:28s} n={len(A)} along sd {A[:,0].std():.4f} | lateral mean {A[:,1].mean():+.4f} sd {A[:,1].std():.4f} | heading mean {A[:,2].mean():+.4f} sd {A[:,2].std():.4f}")

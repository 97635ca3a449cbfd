"""Signed lateral offset of each node's sensed spatial curve (placed at the TRUE GPAC pose)
from the true centreline, against the centreline's local curvature."""
import sys, numpy as np
from scipy.spatial import cKDTree
from mhmap.io.experience import Experience
from mhmap.config import MhmapConfig
from mhmap.sensing.held_joints import with_held_means
from mhmap.sensing.pipeline import SpatialSensor
from mhmap.mapping.node_geometry import node_geometry
from mhmap.geometry.poses import transform_points
from sim.generator import generate_world
from sim.truth import truth_of
run, seed, cls = sys.argv[1], int(sys.argv[2]), sys.argv[3]
w = generate_world(seed, cls); tr = truth_of(w)
cl = tr.centreline_points(0.02)
# tangent + curvature of centreline points (from the polylines)
T, K, P = [], [], []
for p in tr.centreline:
    p = np.asarray(p, float)
    if len(p) < 5: continue
    d = np.gradient(p, axis=0); dd = np.gradient(d, axis=0)
    n = np.hypot(*d.T)
    k = (d[:, 0] * dd[:, 1] - d[:, 1] * dd[:, 0]) / np.maximum(n, 1e-9) ** 3
    from scipy.ndimage import gaussian_filter1d
    k = gaussian_filter1d(k, 5)
    P.append(p); T.append(d / n[:, None]); K.append(k)
P, T, K = np.vstack(P), np.vstack(T), np.concatenate(K)
tree = cKDTree(P)
exp = Experience.load(run + '/experience.npz'); tg = np.load(run + '/experience.npz')['truth_gpac_pose']
cfg = MhmapConfig(); sensor = SpatialSensor(cfg)
off_all, k_all = [], []
for i, n in enumerate(exp.nodes):
    n = with_held_means(n)
    ng = node_geometry(n, sensor.process(n), cfg.robot, cfg.gpac)
    c = transform_points(tg[i], ng.curve)
    _, j = tree.query(c)
    nrm = np.c_[-T[j, 1], T[j, 0]]
    off = np.einsum('ij,ij->i', c - P[j], nrm)         # + = left of the centreline's direction
    off_all.append(off); k_all.append(K[j])
off, k = np.concatenate(off_all), np.concatenate(k_all)
# outward offset: positive when displaced away from the centre of curvature (left-turning k>0: centre on the left)
outward = -off * np.sign(k)
for lo, hi in ((0, 0.1), (0.1, 0.3), (0.3, 0.6), (0.6, 2.0)):
    s = (np.abs(k) >= lo) & (np.abs(k) < hi)
    if s.any():
        print(f"|k| {lo}-{hi}: n={s.sum()} outward offset mean {outward[s].mean():+.3f} median {np.median(outward[s]):+.3f} |off| mean {np.abs(off[s]).mean():.3f}")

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
tr = truth_of(generate_world(seed, cls)); tree = cKDTree(tr.centreline_points(0.01))
exp = Experience.load(run + '/experience.npz'); tg = np.load(run + '/experience.npz')['truth_gpac_pose']
cfg = MhmapConfig(); sensor = SpatialSensor(cfg)
bins = np.linspace(0, 1, 11); acc = [[] for _ in range(10)]; L = []
for i, n in enumerate(exp.nodes[:80]):
    n = with_held_means(n)
    ng = node_geometry(n, sensor.process(n), cfg.robot, cfg.gpac)
    c = transform_points(tg[i], ng.curve)
    d, _ = tree.query(c)
    s = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(c, axis=0).T))]); L.append(s[-1]); u = s / s[-1]
    for b in range(10):
        m = (u >= bins[b]) & (u <= bins[b + 1]); acc[b].extend(d[m].tolist())
print('curve length mean %.2f' % np.mean(L))
print('distance to the true centreline by tenth of the curve: mean / p95 [m]')
print(' '.join('%.3f/%.3f' % (np.mean(a), np.percentile(a, 95)) for a in acc))

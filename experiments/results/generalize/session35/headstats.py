"""Per step: odometry vs map heading error of the step motion, split by the true path's curvature."""
import numpy as np, csv, sys
from mhmap.geometry.poses import relative, wrap_angle
allrows = []
for run in sys.argv[1:]:
    d = np.load(run + '/experience.npz', allow_pickle=True)
    tg = d['truth_gpac_pose']; m = d['motion']; act = d['action']
    rows = list(csv.DictReader(open(run + '/trajectory.csv')))
    est = np.array([[float(r[k]) for k in ('est_x', 'est_y', 'est_theta')] for r in rows])
    # node pairs: previous node -> this node (the in-place nodes too)
    for i in range(1, len(m)):
        tm = relative(tg[i-1], tg[i]); em = relative(est[i-1], est[i])
        dist = np.hypot(*tm[:2])
        kappa = abs(tm[2]) / dist if dist > 0.05 else np.nan
        allrows.append((act[i], kappa, wrap_angle(m[i][2] - tm[2]), wrap_angle(em[2] - tm[2]), em[0] - tm[0], m[i][0] - tm[0]))
a = np.array([(r[1], r[2], r[3], r[4], r[5], r[0] == '0') for r in allrows], float)
mv = a[a[:, 5] == 0]; ip = a[a[:, 5] == 1]
print("moves", len(mv), "in-place", len(ip))
for lo, hi in ((0, 0.05), (0.05, 0.3), (0.3, 10)):
    s = mv[(mv[:, 0] >= lo) & (mv[:, 0] < hi)]
    if len(s):
        print(f"kappa {lo}-{hi}: n {len(s)} odo heading sd {s[:,1].std():.4f}  map step heading sd {s[:,2].std():.4f} corr {np.corrcoef(s[:,1], s[:,2])[0,1]:.2f}  | along odo sd {s[:,4].std():.3f} map {s[:,3].std():.3f}")
print(f"in-place nodes: map heading change sd {ip[:,2].std():.4f}")

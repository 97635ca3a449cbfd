import numpy as np, collections
from pathlib import Path
from mhmap.io.experience import Experience
from mhmap.geometry.poses import compose, inverse, wrap_angle
from mhmap.geometry.gpac import step_transform
from mhmap.motion.estimate import still_half_pose
from mhmap.control.side import Side
from mhmap.control.stability import segment_prescriptive_stable
from mhmap.config import MhmapConfig
cfg = MhmapConfig()
n = cfg.robot.n_joints
def still_of(half_forward):
    side = Side(n, half_forward)
    swept = np.zeros(n, bool); swept[side.joints(0, side.n // 2)] = True
    return np.nonzero(segment_prescriptive_stable(swept))[0]
g = collections.defaultdict(list)
for d in sorted(Path('/work/s32/bullet/runs').iterdir()):
    e = Experience.load(d)
    for a, b in zip(e.nodes[:-1], e.nodes[1:]):
        if b.action != '0' or a.action == '0':
            continue
        half = a.sweep == 'front'        # the half a swept: front = head half (forward side)
        st = still_of(half)
        body_b = still_half_pose(a.rest_phi, np.zeros(3), b.rest_phi, st, cfg.robot, cfg.motion.still_joint_tol)
        est = step_transform(np.zeros(3), a.rest_phi, body_b, b.rest_phi, cfg.robot, cfg.gpac)
        tru = compose(inverse(a.truth_gpac_pose), b.truth_gpac_pose); tru[2] = wrap_angle(tru[2])
        g[a.action].append(np.r_[tru, est])
for k, v in g.items():
    v = np.array(v)
    e0 = np.hypot(v[:, 0], v[:, 1]); e1 = np.hypot(v[:, 0] - v[:, 3], v[:, 1] - v[:, 4])
    h0 = np.abs(v[:, 2]); h1 = np.abs(wrap_angle(v[:, 2] - v[:, 5]))
    print(k, len(v), "mean true", v[:, :3].mean(0).round(3), "mean est", v[:, 3:].mean(0).round(3))
    print("   pos err: zero median %.3f p90 %.3f | est median %.3f p90 %.3f" % (np.median(e0), np.percentile(e0, 90), np.median(e1), np.percentile(e1, 90)))
    print("   heading err: zero median %.4f mean %.4f | est median %.4f mean %.4f" % (np.median(h0), v[:, 2].mean(), np.median(h1), (v[:, 2] - v[:, 5]).mean()))

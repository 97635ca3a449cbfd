"""The brain's own in-place motion for the second sweep's node (still-half alignment + the two rest
postures' GPAC frames); the next step's motion re-expressed from that node's frame."""
import sys, shutil, numpy as np
from pathlib import Path
from mhmap.io.experience import Experience
from mhmap.geometry.poses import compose, inverse, wrap_angle
from mhmap.geometry.gpac import step_transform
from mhmap.motion.estimate import still_half_pose
from mhmap.control.side import Side
from mhmap.control.stability import segment_prescriptive_stable
from mhmap.config import MhmapConfig
cfg = MhmapConfig(); n = cfg.robot.n_joints
def still_of(fw):
    side = Side(n, fw); swept = np.zeros(n, bool); swept[side.joints(0, side.n // 2)] = True
    return np.nonzero(segment_prescriptive_stable(swept))[0]
out = Path(sys.argv[1])
for d in sorted(Path(sys.argv[2] if len(sys.argv) > 2 else '/work/s32/bullet/runs').iterdir()):
    e = Experience.load(d)
    carry = None
    for a, b in zip(e.nodes[:-1], e.nodes[1:]):
        if b.action == '0' and a.action != '0' or (b.action == '0' and a is e.nodes[0]):
            body_b = still_half_pose(a.rest_phi, np.zeros(3), b.rest_phi, still_of(a.sweep == 'front'), cfg.robot, cfg.motion.still_joint_tol)
            m = step_transform(np.zeros(3), a.rest_phi, body_b, b.rest_phi, cfg.robot, cfg.gpac)
            b.motion = m; carry = m
        elif b.action != '0' and carry is not None:
            mm = compose(inverse(carry), b.motion); mm[2] = wrap_angle(mm[2]); b.motion = mm; carry = None
    o = out / d.name; o.mkdir(parents=True, exist_ok=True)
    shutil.copy(d / 'run.json', o / 'run.json'); e.save(o / 'experience.npz')

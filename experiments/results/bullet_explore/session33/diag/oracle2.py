"""Consistent oracle: every node's motion (in-place nodes too) is the true GPAC motion from the previous node."""
import sys, shutil, numpy as np
from pathlib import Path
from mhmap.io.experience import Experience
from mhmap.geometry.poses import compose, inverse, wrap_angle
out = Path(sys.argv[1]); start = len(sys.argv) > 2 and sys.argv[2] == "start"
for d in sorted(Path('/work/s32/bullet/runs').iterdir()):
    e = Experience.load(d)
    for prev, n in zip(e.nodes[:-1], e.nodes[1:]):
        tm = compose(inverse(prev.truth_gpac_pose), n.truth_gpac_pose); tm[2] = wrap_angle(tm[2])
        n.motion = tm
    if start:
        e.meta["start"] = np.asarray(e.nodes[0].truth_gpac_pose, float).tolist()
    o = out / d.name; o.mkdir(parents=True, exist_ok=True)
    shutil.copy(d / 'run.json', o / 'run.json'); e.save(o / 'experience.npz')

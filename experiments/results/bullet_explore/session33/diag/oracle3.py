"""Oracle on the brain's own chain: a step node's motion (from the previous step node's frame, as the
odometer measures it) replaced by the truth for the chosen step classes; in-place nodes keep 0."""
import sys, shutil, numpy as np
from pathlib import Path
from mhmap.io.experience import Experience
from mhmap.geometry.poses import compose, inverse, wrap_angle
mode, out = sys.argv[1], Path(sys.argv[2])
FLAG = {"recovered", "after_recovery", "slipped", "stalled", "anchor_failed"}
for d in sorted(Path('/work/s32/bullet/runs').iterdir()):
    e = Experience.load(d)
    last = e.nodes[0]
    for n in e.nodes[1:]:
        if n.action == '0':
            continue
        cls = n.extra.get('step_class')
        if mode == 'all' or (mode == 'flagged' and cls in FLAG) or (mode == 'ok' and cls not in FLAG):
            tm = compose(inverse(last.truth_gpac_pose), n.truth_gpac_pose); tm[2] = wrap_angle(tm[2])
            n.motion = tm
        last = n
    o = out / d.name; o.mkdir(parents=True, exist_ok=True)
    shutil.copy(d / 'run.json', o / 'run.json'); e.save(o / 'experience.npz')

"""Dead reckoning of an experience (start + composed motions) against the truth, per node."""
import sys, numpy as np
from pathlib import Path
from mhmap.io.experience import Experience
from mhmap.geometry.poses import compose
from mhmap.pipeline import start_pose
allA = []
for d in sorted(Path(sys.argv[1]).iterdir()):
    e = Experience.load(d if (d / 'experience.npz').exists() else d)
    p = start_pose(e); errs = []
    for i, n in enumerate(e.nodes):
        if i: p = compose(p, n.motion)
        errs.append(np.hypot(*(p[:2] - n.truth_gpac_pose[:2])))
    errs = np.array(errs); allA += list(errs)
    print(f"{d.name.split('__')[1]:20s} DR median {np.median(errs):.3f} final {errs[-1]:.3f} rms {np.sqrt((errs**2).mean()):.3f}")
print("all median %.3f mean %.3f" % (np.median(allA), np.mean(allA)))

"""Subtract the odometer's calibrated bias (median error of the class, session-16 walks) from the
ok steps' motion of recorded Bullet experiences."""
import sys, shutil, numpy as np
from pathlib import Path
from mhmap.io.experience import Experience
BIAS = {"f": np.array([-0.006, 0.0, 0.016]), "b": np.array([0.017, 0.0, 0.025])}
scale = float(sys.argv[3]) if len(sys.argv) > 3 else 1.0
src, out = Path(sys.argv[1]), Path(sys.argv[2])
for d in sorted(src.iterdir()):
    e = Experience.load(d)
    for n in e.nodes:
        if n.action in BIAS and n.extra.get("step_class") == "ok":
            n.motion = n.motion - scale * BIAS[n.action]
    o = out / d.name; o.mkdir(parents=True, exist_ok=True)
    shutil.copy(d / 'run.json', o / 'run.json'); e.save(o / 'experience.npz')

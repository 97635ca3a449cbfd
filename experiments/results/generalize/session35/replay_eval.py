"""Replay the session-32 Bullet experiences with the code on PYTHONPATH and score them."""
import sys, json, subprocess
from pathlib import Path
from sim.evaluate import evaluate
tag = sys.argv[1]
rows = []
for run in sorted(Path('/work/s32/bullet/runs').iterdir()):
    world = run.name.split('__')[1]
    out = Path(f'/work/s35/rp/{tag}/{world}')
    if not (out / 'trajectory.csv').exists():
        subprocess.run([sys.executable, '-m', 'mhmap.cli', 'replay', str(run), '--out', str(out)], check=True, capture_output=True)
    r = evaluate(out, world)
    rows.append((world, r['topology_ok'], r['coverage'], r['centreline_error'], r['ate']))
    print(tag, world, r['topology_ok'], r['coverage'], r['centreline_error'], r['ate'], flush=True)
import numpy as np
a = np.array([x[2:] for x in rows], float); print(tag, 'means cov %.3f cl %.3f ate %.3f' % tuple(a.mean(0)))

import sys
from pathlib import Path
from experiments.generalize import run_seed
from sim.generator import CLASSES, generate_world
from sim import exploration
gs = int(sys.argv[1]); out = Path(sys.argv[2]); k = int(sys.argv[3])
cls = CLASSES[gs % len(CLASSES)]
world = generate_world(gs, cls)
s = exploration.explore_world(world, run_seed(gs, 0), out, body="kinematic", mapper="pf", progress=False, max_steps=k)
print(s["exit_reason"])

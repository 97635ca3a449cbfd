"""Explore one generated world as experiments.generalize does (nominal): python one_gen.py GEN_SEED OUT"""
import sys
from pathlib import Path
from experiments.generalize import run_seed
from sim.generator import CLASSES, generate_world
from sim import exploration
from sim.evaluate import evaluate
gs = int(sys.argv[1]); out = Path(sys.argv[2])
cls = CLASSES[gs % len(CLASSES)]
world = generate_world(gs, cls)
s = exploration.explore_world(world, run_seed(gs, 0), out, body="kinematic", mapper="pf", progress=False, max_steps=600,
                              joint_noise=0.0, motion_noise_scale=1.0)
r = evaluate(out, world); print(s["exit_reason"], {k: r[k] for k in ("topology_ok", "coverage", "centreline_error", "map_junctions", "true_junctions")})

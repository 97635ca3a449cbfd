import sys, json, glob, numpy as np
from pathlib import Path
from joblib import Parallel, delayed
K = float(sys.argv[3]); CLASSES = set(sys.argv[4].split(",")); ACTS = sys.argv[5]
def replay(run_dir, out):
    from experiments.runner import passed
    from mhmap.config import MhmapConfig
    from mhmap.io.experience import Experience
    from mhmap.pipeline import MappingPipeline
    from sim.evaluate import evaluate
    world = json.loads((Path(run_dir) / "run.json").read_text())["world"]
    exp = Experience.load(run_dir)
    for n in exp.nodes:
        if n.action in ACTS and n.extra.get("step_class") in CLASSES:
            m = np.array(n.motion, float); m[:2] *= K; n.motion = m
    dest = Path(out) / Path(run_dir).name
    MappingPipeline(MhmapConfig(), "pf", int(exp.meta.get("seed", 0) or 0), command="replay").run(exp, dest, progress=False)
    ev = evaluate(dest, world)
    return {"world": world, **{k: ev.get(k) for k in ("topology_ok", "coverage", "centreline_error", "ate")}, "pass": passed(ev)}
runs = sorted(glob.glob(sys.argv[1]))
rows = Parallel(n_jobs=2)(delayed(replay)(r, sys.argv[2]) for r in runs)
for r in rows: print(json.dumps(r))
print(f"K={K} {sorted(CLASSES)} {ACTS}: mean coverage {np.mean([r['coverage'] for r in rows]):.3f}, centreline {np.mean([r['centreline_error'] for r in rows]):.3f} m, ATE {np.mean([r['ate'] for r in rows]):.3f} m, topology {sum(bool(r['topology_ok']) for r in rows)}/{len(rows)}, pass {sum(bool(r['pass']) for r in rows)}")

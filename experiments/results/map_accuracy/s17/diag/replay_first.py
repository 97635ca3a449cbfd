"""Replay Bullet experiences with the 'first' step's σ as recorded and as the ok class's."""
import sys, json, glob
from pathlib import Path
from joblib import Parallel, delayed
def replay(run_dir, variant, out):
    from experiments.runner import passed
    from mhmap.config import MhmapConfig, StepSigmaConfig
    from mhmap.io.experience import Experience
    from mhmap.pipeline import MappingPipeline
    from sim.evaluate import evaluate
    world = json.loads((Path(run_dir) / "run.json").read_text())["world"]
    exp = Experience.load(run_dir)
    if variant == "first_as_ok":
        for n in exp.nodes:
            if n.extra.get("step_class") == "first":
                n.extra = {**n.extra, "motion_sigma": list(StepSigmaConfig().ok)}
    dest = Path(out) / variant / Path(run_dir).name
    MappingPipeline(MhmapConfig(), "pf", 0, command="replay").run(exp, dest, progress=False)
    ev = evaluate(dest, world)
    return {"variant": variant, "world": world, **{k: ev.get(k) for k in ("topology_ok", "coverage", "centreline_error", "ate")}}
runs = sorted(glob.glob(sys.argv[1])); out = sys.argv[2]
rows = Parallel(n_jobs=2)(delayed(replay)(r, v, out) for v in ("recorded", "first_as_ok") for r in runs)
for r in rows: print(json.dumps(r))
for v in ("recorded", "first_as_ok"):
    rs = [r for r in rows if r["variant"] == v]
    print(v, "coverage %.3f centreline %.3f ate %.3f" % tuple(sum(r[k] for r in rs) / len(rs) for k in ("coverage", "centreline_error", "ate")))

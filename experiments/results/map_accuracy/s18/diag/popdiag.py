import sys, json, numpy as np
run = sys.argv[1]; a, b = int(sys.argv[2]), int(sys.argv[3])
import csv; traj = [{k: (float(v) if k.startswith(("est", "true")) else v) for k, v in r.items()} for r in csv.DictReader(open(f"{run}/trajectory.csv"))]
pop = [json.loads(l) for l in open(f"{run}/population.jsonl")]
wrap = lambda x: (x + np.pi) % (2*np.pi) - np.pi
from mhmap.io.experience import Experience
ex = Experience.load(f"{run}/experience.npz")
for k in range(a, b):
    r = pop[k]; t = traj[k]; tp = traj[k-1]
    dT = wrap(t["true_theta"] - tp["true_theta"]); dE = wrap(t["est_theta"] - tp["est_theta"])
    odo = ex.nodes[k].motion[2]
    ref = r.get("refined", [{}])[0]; rel = r.get("relocalized", [{}])
    print(f"{k:3d} {r['action']} {r['sweep']:5s} err {wrap(t['est_theta']-t['true_theta']):+.3f}  step: true {dT:+.3f} odo-true {wrap(odo-dT):+.3f} est-true {wrap(dE-dT):+.3f}  refined fit={ref.get('fit')} dθ {ref.get('dtheta')}  reloc {[x.get('dtheta') for x in rel] if rel and rel[0] else '-'}  kinds {[f.get('kind') for f in (r.get('fits') or []) if f][:1]}  hyps {len(r['hypotheses'])}")

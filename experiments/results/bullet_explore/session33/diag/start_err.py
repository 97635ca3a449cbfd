"""Node-0 GPAC estimate vs truth after the initial anchor, and the first two steps' motion error."""
import sys, json, time
import numpy as np
from mhmap.body import Move
from mhmap.geometry.gpac import gpac_frame
from mhmap.geometry.poses import compose, inverse, wrap_angle
from sim.bullet_body import BulletBody
from sim.worlds import load_world
world = sys.argv[1]; nsteps = int(sys.argv[2]) if len(sys.argv) > 2 else 2
w = load_world(world)
body = BulletBody(w, seed=0, sweeps=False)
t = time.time()
body.start()
cfg = body.cfg
def true_gpac():
    return gpac_frame(body.driver.phi, cfg.robot, cfg.gpac, root_pose=body.probe.true_body_pose())
est0, tr0 = np.asarray(body.start_gpac), true_gpac()
row = {"world": world, "start_err": (est0 - tr0).round(3).tolist(), "steps": []}
prev_t = tr0
first_forward = body.first_forward
for i in range(nsteps):
    felt = body.move(Move("f" if first_forward else "b", "straight"))
    tr = true_gpac()
    tm = compose(inverse(prev_t), tr); tm[2] = wrap_angle(tm[2])
    row["steps"].append({"status": felt.status, "est": np.round(felt.motion, 3).tolist(), "true": tm.round(3).tolist()})
    prev_t = tr
row["wall"] = round(time.time() - t, 1)
print(json.dumps(row))

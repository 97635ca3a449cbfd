"""Per phase of a step, the brain's still-segment alignment against the Bullet truth, started from
the true body pose at the phase start (so each phase's own error shows)."""
import sys, numpy as np
from mhmap.body import Move
from sim.bullet_body import BulletBody
from sim.worlds import load_world
from mhmap.control.odometry import anchor_segments
from mhmap.motion.estimate import still_half_pose
from mhmap.geometry.poses import compose, inverse, wrap_angle, relative
w = load_world(sys.argv[1]); nst = int(sys.argv[2]); direction = sys.argv[3]; sweeps = sys.argv[4] == "1"
body = BulletBody(w, seed=0, sweeps=sweeps)
d = body.driver; cfg = body.cfg
body.start()
snap = {}
def on_stage(name, status):
    if name == "front_anchor" and status == "ok":
        snap["h"] = (body.probe.true_body_pose().copy(), d.phi.copy())
d.stage_listeners.append(on_stage)
orig = body.odom.anchors.begin
def begin():
    snap["0"] = (body.probe.true_body_pose().copy(), d.phi.copy())
    orig()
body.odom.anchors.begin = begin
orig_finish = body.odom.anchors.finish
def finish(res, free_start=False):
    snap["1"] = (body.probe.true_body_pose().copy(), d.phi.copy())
    return orig_finish(res, free_start)
body.odom.anchors.finish = finish
E1, E2 = [], []
for i in range(nst):
    snap.clear()
    felt = body.move(Move(direction, "straight"))
    fa = felt.info["stages"].get("front_anchor", {})
    if "h" not in snap or "merge" not in fa:
        print("step", i, felt.status, "no handover"); continue
    (b0, p0), (bh, ph), (b1, p1) = snap["0"], snap["h"], snap["1"]
    front, rear = anchor_segments(d.n, direction == "f", int(fa["merge"]), int(body.gait.extend.slide_c_to))
    eh = relative(bh, still_half_pose(p0, b0, ph, rear, cfg.robot))
    e1 = relative(b1, still_half_pose(ph, bh, p1, front, cfg.robot))
    E1.append(eh); E2.append(e1)
    print(f"step {i} {felt.status}: phase1 (rear) err {np.round(eh,3)}  phase2 (front) err {np.round(e1,3)}")
E1, E2 = np.array(E1), np.array(E2)
print("mean phase1", E1.mean(0).round(4), "phase2", E2.mean(0).round(4))

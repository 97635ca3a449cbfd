"""``mhmap walk``: K adaptive concertina steps in Bullet (chapter 5) with motion estimation from
joint angles only (chapter 4); ground truth is read by this harness for the ``true_*`` columns.

Writes ``trajectory.csv`` (one row per rest posture, or per sweep with ``--sweep``), ``run.json``
with ``"steps": [{"index", "status", "travel_est", "travel_true", ...}]`` and, with ``--sweep``,
``experience.npz``.
"""
from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from mhmap.config import MhmapConfig, to_dict
from mhmap.config_io import config_from_args
from mhmap.control.backoff import StallBackoff
from mhmap.control.odometry import anchor_segments
from mhmap.config.gait import GaitConfig
from mhmap.geometry.gpac import gpac_frame
from mhmap.geometry.poses import relative
from mhmap.io.experience import Experience
from mhmap.io.run_dir import RunDir

log = logging.getLogger(__name__)


def anchor_slide(stage_truth, stages, forward: bool, n_joints: int, gait: GaitConfig):
    """Ground-truth diagnosis of a slip (harness only): how far the anchored segments moved
    while they were meant to hold. ``rear``: the back-anchored segments (joints ≥ slide_c_to+2
    from the front) from the step's first Rest to the end of Front-Anchor; ``front``: the front
    anchor segments (joints 0..merge from the front) from the end of Front-Anchor to the final
    Rest. Max and mean displacement [m], mean displacement vector [dx, dy]."""
    names = [nm for nm, _ in stage_truth]
    if "front_anchor" not in names or "merge" not in stages.get("front_anchor", {}):
        return None
    p0 = stage_truth[0][1]
    pfa = stage_truth[names.index("front_anchor")][1]
    pend = stage_truth[-1][1]
    front, rear = anchor_segments(n_joints, forward, int(stages["front_anchor"]["merge"]), int(gait.extend.slide_c_to))

    def stat(a, b, segs):
        d = b[segs] - a[segs]
        nrm = np.linalg.norm(d, axis=1)
        return {"max": round(float(nrm.max()), 4), "mean": round(float(nrm.mean()), 4),
                "vec": [round(float(v), 4) for v in d.mean(axis=0)]}
    return {"rear": stat(p0, pfa, rear), "front": stat(pfa, pend, front)}


def run(args) -> int:
    from sim.worlds import load_world

    world = load_world(args.world)
    steps = int(args.steps)
    if steps < 0:
        from mhmap.errors import UserError
        raise UserError(f"--steps must be >= 0, got {steps}")
    first = "b" if args.backward else "f"
    plan = first * steps
    if getattr(args, "return_trip", False):      # `--return`: the same number of steps back
        plan += ("f" if args.backward else "b") * steps
    summary = walk(world, plan, seed=args.seed, out=args.out, sweep=bool(args.sweep), cfg=config_from_args(args))
    print(f"walk: {len(plan)} steps, true travel {summary['travel_true']:.3f} m, estimated {summary['travel_est']:.3f} m, "
          f"statuses {summary['statuses']}")
    return 0


class WalkRecorder:
    """The harness side of a walk: listens to the brain's gait (true head-tip path, true segment
    poses after every stage) and records the trajectory rows, the per-step log and the
    experience's nodes. Ground truth is read here only, for the record."""

    def __init__(self, body, cfg: MhmapConfig, rd: RunDir, progress=None, on_stage=None):
        self.body, self.cfg, self.rd = body, cfg, rd
        self.progress, self.on_stage = progress, on_stage
        self.rows, self.step_log, self.nodes = [], [], []
        self.step_times, self.sweep_times = [], []
        self.tip_range, self.tip_path, self.stage_truth = [np.inf, -np.inf], [], []
        self.step_idx = -1                   # -1 = the initial anchor
        self.rec0 = 0
        self.true_prev = None
        body.driver.listeners.append(self.watch_tip)
        body.driver.stage_listeners.append(self.watch_stage)

    def watch_tip(self, drv, phi, out_):
        """The true head tip's x range in a step (every 10 ticks) and its path (every 50)."""
        if drv.ticks % 10 == 0:
            h = self.body.true_tips()[1]
            x = h[0]
            self.tip_range[0], self.tip_range[1] = min(self.tip_range[0], x), max(self.tip_range[1], x)
            if drv.ticks % 50 == 0:
                self.tip_path.append([round(float(h[0]), 3), round(float(h[1]), 3)])

    def watch_stage(self, name, status):
        """True segment poses after each stage."""
        self.stage_truth.append((name, self.body.probe.true_segment_poses()[:, :2].copy()))
        if self.on_stage is not None:
            self.on_stage(self.step_idx, name, status, self.stage_truth[-1][1])

    def true_gpac(self):
        b = self.body
        return gpac_frame(b.driver.phi, self.cfg.robot, self.cfg.gpac, root_pose=b.probe.true_body_pose())

    def record(self, act, felt):
        """One row per rest posture, or per sweep node (whose truth is the node frame's: the rest
        posture before each sweep, as in the recorded experience); returns the true GPAC pose."""
        est = self.body.odom.world_pose()
        if not felt.nodes:
            tru = self.true_gpac()
            self.rows.append(dict(node=len(self.rows), action=act, sweep="front", est_x=est[0], est_y=est[1],
                                  est_theta=est[2], true_x=tru[0], true_y=tru[1], true_theta=tru[2]))
            return tru
        self.nodes.extend(felt.nodes)
        for rec in felt.nodes:
            tru = rec.truth_gpac_pose
            self.rows.append(dict(node=len(self.rows), action=rec.action, sweep=rec.sweep, est_x=est[0], est_y=est[1],
                                  est_theta=est[2], true_x=tru[0], true_y=tru[1], true_theta=tru[2]))
        return felt.nodes[0].truth_gpac_pose

    def start(self, first) -> None:
        self.true_prev = self.record("0", first)
        self.sweep_times = [n.extra["sweep_s"] for n in first.nodes]

    def before(self, i):
        self.tip_range[:] = [np.inf, -np.inf]
        self.tip_path.clear()
        self.stage_truth.clear()
        self.step_idx = i
        self.rec0 = self.body.driver.refs.recoveries

    def after(self, i, planned, move, felt):
        body, driver = self.body, self.body.driver
        forward = move.direction == "f"
        motion = felt.motion
        dt = felt.info["step_wall_s"]
        self.step_times.append(dt)
        self.sweep_times.extend(n.extra["sweep_s"] for n in felt.nodes)
        true_now = felt.nodes[0].truth_gpac_pose if felt.nodes else self.true_gpac()
        true_motion = relative(self.true_prev, true_now)
        self.true_prev = true_now
        tail, head = body.true_tips()
        stages = felt.info["stages"]
        self.step_log.append({
            "index": i, "action": move.direction, "planned": planned, "status": felt.info["raw_status"],
            "travel_est": float(motion[0]), "travel_true": float(true_motion[0]),
            "motion_est": motion.tolist(), "motion_true": true_motion.tolist(),
            "ticks": felt.info["ticks"], "wall_s": round(dt, 2),
            "true_head_tip": head.round(4).tolist(), "true_head_tip_x_range": [round(float(v), 4) for v in self.tip_range],
            "true_tail_tip": tail.round(4).tolist(), "true_head_tip_path": list(self.tip_path),
            "reference_spread": stages.get("reference_spread"),
            # every reference lost at once and re-derived from the last best one (4.3.2)
            "reference_recoveries": int(driver.refs.recoveries - self.rec0),
            # the references' step motion, for comparison with the anchor odometry
            "motion_refs": np.round(body.odom.refs_motion(), 4).tolist(),
            "true_anchor_slide": anchor_slide(self.stage_truth, stages, forward, driver.n, self.cfg.gait),
            "stages": stages})
        log.info("step %d %s %s est %.3f true %.3f (%.1fs)", i, move.direction, felt.status, motion[0], true_motion[0], dt)
        if self.progress:
            self.progress(self.step_log[-1])
        self.record(move.direction, felt)
        self.rd.update(steps=self.step_log)

    def summary(self, first) -> dict:
        rows, step_log, step_times, sweep_times = self.rows, self.step_log, self.step_times, self.sweep_times
        first_xy = np.array([rows[0]["true_x"], rows[0]["true_y"]])
        last = np.array([rows[-1]["true_x"], rows[-1]["true_y"]])
        est_first = np.array([rows[0]["est_x"], rows[0]["est_y"]])
        est_last = np.array([rows[-1]["est_x"], rows[-1]["est_y"]])
        return {"initial_anchor": first.info["initial_anchor"],
                "travel_true": float(np.linalg.norm(last - first_xy)),
                "travel_est": float(np.linalg.norm(est_last - est_first)),
                "final_true_gpac": [rows[-1]["true_x"], rows[-1]["true_y"], rows[-1]["true_theta"]],
                "final_est_gpac": [rows[-1]["est_x"], rows[-1]["est_y"], rows[-1]["est_theta"]],
                "start_true_gpac": [rows[0]["true_x"], rows[0]["true_y"], rows[0]["true_theta"]],
                "per_step_s": float(np.mean(step_times)) if step_times else None,
                "per_sweep_s": float(np.mean(sweep_times)) if sweep_times else None,
                "statuses": {s: sum(1 for r in step_log if r["status"] == s)
                             for s in ("ok", "stalled", "anchor_failed", "slipped")}}


def walk(world, plan: str, seed: int = 0, out=None, sweep: bool = False, gait: GaitConfig | None = None,
         progress=None, stop_on_stall: bool = False, on_stage=None, cfg: MhmapConfig | None = None) -> dict:
    """Run the gait steps of ``plan`` (a string of 'f'/'b', one letter per step) in ``world``;
    writes the run directory ``out`` and returns the summary (also in run.json). With
    ``stop_on_stall`` the plan ends at the first "stalled" step (a dead end ahead). ``on_stage``
    (harness diagnosis, e.g. pictures): called as ``on_stage(step_index, stage_name, status,
    true_segment_xy)`` after every gait stage. The loop is the brain's
    :func:`mhmap.explore.plan.follow_plan` over :class:`sim.bullet_body.BulletBody`; this
    harness only listens (:class:`WalkRecorder`)."""
    from mhmap.explore.plan import follow_plan
    from sim.bullet_body import BulletBody

    if any(c not in "fb" for c in plan):
        raise ValueError(f"walk plan must be a string of 'f' and 'b', got {plan!r}")
    cfg = cfg or MhmapConfig()
    if gait is not None:                      # experiments: a gait variant on the given configuration
        cfg = dataclasses.replace(cfg, gait=gait)
    rd = RunDir(out, "walk", world.name, seed, {"mhmap": to_dict(cfg), "plan": plan})
    body = BulletBody(world, seed, cfg, first_forward=plan[:1] != "b", sweeps=sweep)
    w = WalkRecorder(body, cfg, rd, progress, on_stage)
    try:
        t0 = time.time()
        first = body.start()
        rd.timing("initial_anchor", time.time() - t0 - sum(n.extra.get("sweep_s", 0.0) for n in first.nodes))
        start_gpac = body.odom.world_pose()   # node 0's GPAC frame as the brain estimates it (bullet_source)
        w.start(first)
        follow_plan(body, plan, StallBackoff.from_gait(cfg.gait), pose_of=body.odom.world_pose, on_step=w.after,
                    before_step=w.before, stop_on_stall=stop_on_stall)
        rd.write_trajectory(w.rows)
        if sweep:
            Experience(w.nodes, meta={"world": world.name, "start": np.asarray(start_gpac).tolist(),
                                      "placed_at": np.asarray(world.start).tolist(), "seed": seed,
                                      "source": "bullet"}).save(rd.file("experience.npz"))
        if w.step_times:
            rd.timing("per_step_mean", float(np.mean(w.step_times)))
        if w.sweep_times:
            rd.timing("per_sweep_mean", float(np.mean(w.sweep_times)))
        summary = w.summary(first)
        rd.finish("done", "completed", steps=w.step_log, summary=summary)
        summary["steps"] = w.step_log
        summary["rows"] = w.rows
        return summary
    except BaseException as exc:
        rd.finish("failed", f"{type(exc).__name__}: {exc}", steps=w.step_log)
        raise
    finally:
        body.close()

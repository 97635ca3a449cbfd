"""``mhmap explore``: run the robot in a world and write the run directory.

* ``--steps K`` (K > 0): the end-to-end job in Bullet — the initial anchor, then K adaptive
  concertina steps forward (chapter 5) with a front and a back PokeWalls sweep after each
  (``sim.bullet_source``: the brain's control stack, its reference-pose motion estimates and its
  snapshot poses, joint angles only), saved as ``experience.npz`` first, then mapped by the chosen
  mapper (``mhmap.mapping.pipeline``, default the particle filter) and pictured over the true walls
  (``map_over_walls.png``). A run killed while mapping resumes from the saved experience and the
  pipeline's checkpoint when run again with the same arguments; a run killed inside Bullet starts
  the physics again.
* ``--steps 0`` (default): the robot holds its straight start posture for ``--seconds`` simulated
  seconds; the run directory holds one map node, the rest posture, with its GPAC frame (section
  4.4) estimated from the known start pose (``est_*``) and from ground truth (``true_*``).
"""
from __future__ import annotations

import logging
import time

import numpy as np

from mhmap.cli import UserError
from mhmap.config import MhmapConfig, to_dict
from mhmap.geometry.gpac import gpac_frame
from mhmap.geometry.kinematics import segment_rectangles
from mhmap.io.experience import Experience, NodeRecord
from mhmap.io.run_dir import RunDir

log = logging.getLogger(__name__)

EMPTY_MAP = {"frame": "world", "skeletons": [], "junctions": [], "hypotheses": {}}


def hold_posture(probe, seconds: float, alpha=None) -> dict:
    """Hold ``alpha`` (default straight) for ``seconds`` of simulated time; returns timings."""
    alpha = np.zeros(probe.n_joints) if alpha is None else np.asarray(alpha, float)
    probe.set_targets(alpha)
    ticks = int(round(seconds / probe.dt))
    t0 = time.perf_counter()
    probe.step(ticks)
    wall = time.perf_counter() - t0
    sim_s = ticks * probe.dt
    return {"sim_seconds": sim_s, "ticks": ticks, "wall_physics": wall,
            "real_time_factor": (sim_s / wall) if wall > 0 else None,
            "ticks_per_second": (ticks / wall) if wall > 0 else None}


def save_robot_png(path, world, segment_poses, est_frame=None, true_frame=None, robot=None, title=None) -> None:
    """Picture of the robot's true segments over the world's walls (matplotlib, Agg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as MplPolygon

    l = robot.seg_length if robot else 0.15
    w = robot.seg_width if robot else 0.05
    fig, ax = plt.subplots(figsize=(10, 6))
    for wall in world.walls:
        wall = np.asarray(wall)
        ax.plot(wall[:, 0], wall[:, 1], "k-", lw=1.2)
    for k, r in enumerate(segment_rectangles(segment_poses, l, w)):
        ax.add_patch(MplPolygon(r, closed=True, fc="tab:red" if k == len(segment_poses) - 1 else "tab:blue",
                                ec="navy", lw=0.4, alpha=0.8))
    for frame, colour, label in ((true_frame, "tab:green", "GPAC frame (truth)"), (est_frame, "tab:orange", "GPAC frame (estimate)")):
        if frame is not None:
            ax.arrow(frame[0], frame[1], 0.4 * np.cos(frame[2]), 0.4 * np.sin(frame[2]), width=0.02,
                     color=colour, label=label, length_includes_head=True)
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or world.name)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def explore_mapped(args, world, steps: int) -> int:
    """``--steps K``: K concertina steps with sweeps in Bullet, then mapping (see module doc)."""
    from pathlib import Path
    from mhmap.commands.replay import apply_overrides
    from mhmap.mapping.factory import MapperError, make_mapper
    from mhmap.mapping.pipeline import MappingPipeline, PipelineError
    from sim.bullet_source import BulletSource
    from sim.commands.synth import save_map_over_walls

    seed = int(getattr(args, "seed", 0))
    mapper = getattr(args, "mapper", "pf") or "pf"
    cfg = apply_overrides(MhmapConfig(), getattr(args, "particles", None), getattr(args, "n_jobs", None))
    try:
        make_mapper(mapper, cfg, np.random.default_rng(seed))     # refuse a bad mapper before the physics
    except MapperError as exc:
        raise UserError(str(exc)) from None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ep = out / "experience.npz"
    plan = "f" * steps
    exp = None
    if ep.exists():     # resume: the physics of this run finished before it was killed
        old = Experience.load(ep)
        if (old.meta.get("world"), old.meta.get("seed"), old.meta.get("plan")) == (world.name, seed, plan):
            exp = old
            log.info("explore: reusing the Bullet experience in %s", ep)
    if exp is None:
        t0 = time.perf_counter()
        exp = BulletSource(world, seed=seed, cfg=cfg).run(
            plan=plan, progress=lambda n, s: log.info("explore: %d sweep nodes after %.0f s", n, s))
        log.info("explore: Bullet %.0f s wall for %d steps", time.perf_counter() - t0, steps)
        tmp = out / "experience.tmp.npz"
        exp.save(tmp)
        tmp.replace(ep)
    try:
        m = MappingPipeline(cfg, mapper, seed, command="explore").run(exp, out)
    except PipelineError as exc:
        raise UserError(str(exc)) from None
    save_map_over_walls(out, m, world, f"{world.name} seed {seed}: {steps} Bullet steps, {mapper} mapper over the true walls")
    statuses = [st.get("status") for st in exp.meta.get("steps", [])]
    counts = {k: statuses.count(k) for k in dict.fromkeys(statuses)}
    print(f"explore: {world.name}: {steps} concertina steps in Bullet ({counts}), {len(exp)} sweep nodes; "
          f"{mapper} map with {len(m['skeletons'])} skeletons, {len(m['junctions'])} junctions -> {out}")
    return 0


def run(args) -> int:
    from sim.bullet_probe import BulletProbe
    from sim.worlds import load_world

    steps = int(getattr(args, "steps", 0) or 0)
    if steps < 0:
        raise UserError(f"--steps must be >= 0, got {steps}")
    if steps > 0:
        return explore_mapped(args, load_world(args.world), steps)
    seconds = float(getattr(args, "seconds", 3.0))
    if not np.isfinite(seconds) or seconds < 0:
        raise UserError(f"--seconds must be a finite number >= 0, got {seconds}")
    seed = int(getattr(args, "seed", 0))
    world = load_world(args.world)
    cfg = MhmapConfig()
    rd = RunDir(args.out, command="explore", world=world.name, seed=seed, config=to_dict(cfg))
    try:
        t0 = time.perf_counter()
        with BulletProbe(world, cfg.robot, cfg.pid, seed=seed, gui=bool(getattr(args, "gui", False))) as probe:
            rd.timing("setup", time.perf_counter() - t0)
            timing = hold_posture(probe, seconds)
            rest_phi = probe.read_angles()
            true_body = probe.true_body_pose()
            true_segments = probe.true_segment_poses()
            solver, shape = probe.solver, probe.shape
        for k in ("wall_physics", "real_time_factor", "ticks_per_second"):
            if timing[k] is not None:
                rd.timing(k, timing[k])
        start = np.asarray(world.start, float)
        est = gpac_frame(rest_phi, cfg.robot, cfg.gpac, root_pose=start)          # the brain knows only the start
        true = gpac_frame(rest_phi, cfg.robot, cfg.gpac, root_pose=true_body)     # harness truth
        rd.write_trajectory([{"node": 0, "action": "0", "sweep": "front",
                              "est_x": est[0], "est_y": est[1], "est_theta": est[2],
                              "true_x": true[0], "true_y": true[1], "true_theta": true[2]}])
        rd.write_map(EMPTY_MAP)
        node = NodeRecord(node=0, sweep="front", action="0", rest_phi=rest_phi, snapshots=rest_phi[None, :],
                          snapshot_poses=np.zeros((1, 3)), motion=np.zeros(3),
                          truth_body_pose=true_body, truth_gpac_pose=true)
        Experience([node], meta={"world": world.name, "start": start, "seed": seed, "source": "bullet",
                                 "robot": to_dict(cfg.robot), "body": {"solver": solver, "shape": shape}}
                   ).save(rd.file("experience.npz"))
        save_robot_png(rd.file("robot.png"), world, true_segments, est, true, cfg.robot,
                       title=f"{world.name}: robot after {timing['sim_seconds']:g} s (seed {seed})")
        rd.finish("done", "completed", sim_seconds=timing["sim_seconds"], ticks=timing["ticks"],
                  body={"solver": solver, "shape": shape})
    except BaseException as exc:
        rd.finish("failed", f"{type(exc).__name__}: {exc}")
        raise
    rtf = timing["real_time_factor"]
    print(f"explore: {world.name}: held the start posture {timing['sim_seconds']:g} s simulated"
          + (f" at {rtf:.1f}x real time" if rtf else "") + f"; wrote {rd.path}")
    return 0

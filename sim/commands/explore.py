"""``mhmap explore``: the robot explores a world on its own and writes the run directory.

* default: the brain's :class:`mhmap.explore.Explorer` drives the body (``--body kinematic``, the
  command-driven synthetic model, or ``--body bullet``, the pybullet snake) from frontier to
  frontier on its own map hypotheses until nothing is left (``complete``), it cannot go on
  (``stuck``) or ``--max-steps`` / ``--max-minutes`` are spent (``budget``); see
  :mod:`sim.exploration`. Killed, it resumes when run again with the same arguments.
* ``--hold SECONDS``: the Bullet robot holds its straight start posture; the run directory holds
  one map node, the rest posture, with its GPAC frame (section 4.4) estimated from the known start
  pose (``est_*``) and from ground truth (``true_*``).
"""
from __future__ import annotations

import logging
import time

import numpy as np

from mhmap.config import to_dict
from mhmap.config_io import config_from_args
from mhmap.errors import UserError
from mhmap.geometry.gpac import gpac_frame
from mhmap.geometry.kinematics import segment_rectangles
from mhmap.io.experience import Experience, NodeRecord
from mhmap.io.run_dir import RunDir
from sim.exploration import explore_world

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


def run(args) -> int:
    if getattr(args, "hold", None) is not None:
        return hold(args)
    cfg = config_from_args(args)
    t0 = time.perf_counter()
    s = explore_world(args.world, int(args.seed), args.out, body=args.body, mapper=args.mapper, cfg=cfg,
                      joint_noise=float(args.joint_noise or 0.0),
                      motion_noise_scale=1.0 if args.motion_noise_scale is None else float(args.motion_noise_scale),
                      max_steps=args.max_steps, max_minutes=args.max_minutes, progress=True)
    print(f"explore: {args.world} ({args.body} body): {s['exit_reason']} after {s['moves']} moves ({s['statuses']}), "
          f"{s['nodes']} sweep nodes, {s['distance_est']:.1f} m travelled, {time.perf_counter() - t0:.0f} s -> {args.out}")
    return 0


def hold(args) -> int:
    """``--hold SECONDS``: the Bullet robot holds its straight start posture (no mapping)."""
    from sim.bullet_probe import BulletProbe
    from sim.worlds import load_world

    seconds = float(args.hold)
    if not np.isfinite(seconds) or seconds < 0:
        raise UserError(f"--hold must be a finite number of seconds >= 0, got {seconds}")
    seed = int(getattr(args, "seed", 0))
    world = load_world(args.world)
    cfg = config_from_args(args)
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

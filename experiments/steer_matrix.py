"""The steering matrix (issue 14): does the Bullet robot's head take the arm a move's ``steer``
asks for?

    python -m experiments.steer_matrix --out runs/steer [--worlds ...] [--shifts 0 0.1 0.2 0.45]
        [--n-jobs 2] [--table experiments/results/steer_matrix.md]

Trials: the five junction worlds (the built-in T_side, T_bottom, Y and X, and ``T_side_60``: a
T from ``sim.worlds.builder`` whose side arm leaves at 60°) × every arm leaving the junction away
from the start × the start shifted 0 / 0.1 / 0.2 / 0.45 m towards the junction. Each trial is
the :class:`sim.bullet_body.BulletBody` without sweeps, forward moves only, steered as the
Explorer's planner steers (``mhmap.explore.planner``: the move carries the arm's steer until the
head has passed the junction centre by ``STEER_UNTIL`` m along some arm, then ``straight``), at
most ``MAX_MOVES`` moves; it ends as soon as the head is ``INSIDE`` m inside an arm (measured
from the junction's mouth, half a pipe width from its centre). A trial succeeds when that arm
is the commanded one. Ground truth is read by this harness only.

Rows go to ``OUT/rows.jsonl`` as trials finish and are reused when the script runs again.
"""
from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from shapely.geometry import LineString, Point

from experiments.runner import Task, run_sweep
from experiments.step_confusion import track_entry

WORLDS = ["T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction", "T_side_60"]
SHIFTS = (0.0, 0.1, 0.2, 0.45)
MAX_MOVES = 12
INSIDE = 1.0          # [m] the head this far inside an arm (past its mouth) ends the trial
STEER_UNTIL = 0.3     # [m] past the junction centre along an arm, the steer is dropped
TURN = 0.35           # [rad] an arm turning more than this from the stem is 'left' / 'right'


def load(name: str):
    from sim.worlds import load_world
    from sim.worlds.builder import junction
    if name == "T_side_60":
        return junction("T_side", angle_deg=60.0, lead=2.2, name="T_side_60")
    return load_world(name)


def arms(world) -> tuple[dict, np.ndarray]:
    """{steer: polyline from the junction centre outwards} of the arms ahead of the start, and
    the junction centre (from the true centreline graph)."""
    from sim.truth import truth_of
    t = truth_of(world)
    g = t.graph
    js = [n for n in g.nodes if g.nodes[n]["kind"] == "junction"]
    if len(js) != 1:
        raise ValueError(f"steer matrix: {world.name} has {len(js)} junctions, expected 1")
    j = js[0]
    c = np.asarray(g.nodes[j]["xy"], float)
    start = np.asarray(world.start[:2], float)
    lines = []
    for u, v in g.edges(j):
        p = np.asarray(g.edges[u, v]["points"], float)
        if np.hypot(*(p[-1] - c)) < np.hypot(*(p[0] - c)):
            p = p[::-1]
        lines.append(p)
    stem = min(lines, key=lambda p: _locate_one(p, start)[0])
    inc = c - _point_at(stem, 1.0)                     # the direction the robot arrives in
    out = {}
    for p in lines:
        if p is stem:
            continue
        d = _point_at(p, 1.0) - c
        turn = math.atan2(inc[0] * d[1] - inc[1] * d[0], float(inc @ d))
        steer = "left" if turn > TURN else "right" if turn < -TURN else "straight"
        if steer in out:
            raise ValueError(f"steer matrix: {world.name} has two arms on the {steer}")
        out[steer] = p
    return out, c


def _point_at(p: np.ndarray, s: float) -> np.ndarray:
    return np.asarray(LineString(p).interpolate(s).coords[0])


def _locate_one(p: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(distance of ``x`` from polyline ``p``, arc length of its projection from p[0])."""
    line, pt = LineString(p), Point(*x)
    return float(line.distance(pt)), float(line.project(pt))


def locate(head: np.ndarray, arm_lines: dict, width: float) -> tuple[str | None, float]:
    """(the arm the head is in, its depth past the mouth) — None when in the stem or the
    junction itself."""
    best, depth, dmin = None, -1.0, np.inf
    for steer, p in arm_lines.items():
        dist, s = _locate_one(p, head)
        if dist < dmin:
            best, depth, dmin = steer, s - width / 2.0, dist
    if dmin > width or depth <= 0.0:
        return None, 0.0
    return best, depth


def trial(task: Task, out: Path) -> dict:
    from mhmap.body import Move
    from mhmap.geometry.gpac import gpac_frame
    from mhmap.geometry.poses import relative
    from sim.bullet_body import BulletBody
    steer, shift = task.params["steer"], float(task.params["shift"])
    w = load(task.world)
    w = replace(w, start=np.asarray(w.start, float) + np.array([shift * math.cos(w.start[2]),
                                                               shift * math.sin(w.start[2]), 0.0]))
    arm_lines, _ = arms(w)
    body = BulletBody(w, seed=task.seed, sweeps=False)
    cfg = body.cfg

    def true_gpac():
        return gpac_frame(body.driver.phi, cfg.robot, cfg.gpac, root_pose=body.probe.true_body_pose())
    t0 = time.perf_counter()
    track = []
    try:
        body.start()
        arm, depth = locate(body.true_tips()[1], arm_lines, w.pipe_width)
        before = true_gpac()
        while len(track) < MAX_MOVES and not (arm is not None and depth >= INSIDE):
            cmd = steer if (arm is None or depth < STEER_UNTIL) else "straight"
            felt = body.move(Move("f", cmd))
            after = true_gpac()
            head = body.true_tips()[1]
            arm, depth = locate(head, arm_lines, w.pipe_width)
            stages = felt.info["stages"]
            track.append({"steer": cmd, "status": felt.status, "head": np.round(head, 3).tolist(),
                          "arm": arm, "depth": round(depth, 3), "bias": stages.get("front_extend", {}).get("bias"),
                          **track_entry(felt.info["raw_status"], felt.motion, relative(before, after),
                                        stages.get("reference_spread"), stages)})
            before = after
    finally:
        body.close()
    return {"steer": steer, "shift": shift, "arm_reached": arm, "depth": round(depth, 3),
            "success": bool(arm == steer and depth >= INSIDE), "moves": len(track),
            "statuses": {s: sum(1 for r in track if r["status"] == s) for s in {r["status"] for r in track}},
            "track": track, "sim_wall_s": round(time.perf_counter() - t0, 1)}


def tasks(worlds, shifts, seed: int = 0) -> list[Task]:
    out = []
    for name in worlds:
        for steer in arms(load(name))[0]:
            for s in shifts:
                out.append(Task(name, seed, condition=f"{steer}+{s:g}", mapper="bullet",
                                params={"steer": steer, "shift": s}))
    return out


def table(rows: list) -> str:
    ok = [r for r in rows if r.get("status") == "done"]
    lines = ["| world | arm | " + " | ".join(f"shift {s:g}" for s in SHIFTS) + " | arm rate |", "|---|---|" + "---|" * (len(SHIFTS) + 1)]
    by = {}
    for r in rows:
        by.setdefault((r["world"], r["steer"]), []).append(r)
    for (world, steer), rs in by.items():
        cells = []
        for s in SHIFTS:
            r = next((x for x in rs if abs(float(x.get("shift", -1)) - s) < 1e-9), None)
            if r is None:
                cells.append("—")
            elif r.get("status") != "done":
                cells.append("error")
            else:
                cells.append(("✓ " if r["success"] else "✗ ") + f"{r['arm_reached'] or 'none'} {r['depth']:.2f} m/{r['moves']}")
        wins = sum(1 for x in rs if x.get("success"))
        lines.append(f"| {world} | {steer} | " + " | ".join(cells) + f" | {wins}/{len(rs)} |")
    wins = sum(1 for r in ok if r["success"])
    lines.append("")
    lines.append(f"Overall: **{wins}/{len(rows)}** trials end with the head ≥ {INSIDE:g} m inside the commanded arm "
                 f"(cells: reached arm, depth past the mouth, moves made).")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--worlds", nargs="+", default=WORLDS)
    ap.add_argument("--shifts", nargs="+", type=float, default=list(SHIFTS))
    ap.add_argument("--arms", nargs="+", default=None, help="only these steers (left, straight, right)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-jobs", type=int, default=1)
    ap.add_argument("--table", default=None, help="also write the markdown table here")
    a = ap.parse_args(argv)
    ts = [t for t in tasks(a.worlds, a.shifts, a.seed) if a.arms is None or t.params["steer"] in a.arms]
    rows = run_sweep(ts, trial, Path(a.out) / "rows.jsonl", n_jobs=a.n_jobs)
    for r, t in zip(rows, ts):
        r.setdefault("steer", t.params["steer"])
        r.setdefault("shift", t.params["shift"])
    md = table(rows)
    print(md)
    if a.table:
        Path(a.table).write_text("# Steering matrix (issue 14), Bullet body, seed %d\n\n%s\n" % (a.seed, md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

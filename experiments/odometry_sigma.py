"""The Bullet odometer's σ per step class (issue 14: "carry the odometer's own uncertainty per
step into the experience"), measured against the true step motion.

    python -m experiments.odometry_sigma --out runs/os [--worlds ...] [--moves bbbbffffffff]
        [--n-jobs 2] [--md experiments/results/odometry_sigma.md]

Per world, the Bullet body *with sweeps* (as the Explorer drives it) makes the moves of
``--moves`` from the start: by default four backward steps (the built-in worlds start near their
back dead end) and eight forward ones (through the junction or bend). Each step records its class
(:func:`mhmap.motion.step_sigma.step_class`: the gait's own knowledge of the step), the σ the
odometer reported, and the estimated and true GPAC motion (harness truth) in the previous rest
frame. The table gives, per class, the estimate error along (x), across (y) and in heading, as a
robust σ (1.4826 × the median absolute error), the rms and the 95th percentile — the figures
:class:`mhmap.config.StepSigmaConfig` is set from. Rows are reused when the script runs again.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from experiments.runner import Task, run_sweep

WORLDS = ["straight", "T_side_junction", "L_left_junction", "60_left_junction", "Y_junction", "cross_junction",
          "curved_2"]
MOVES = "bbbbffffffff"


def load(name: str):
    if name.startswith("curved_"):
        from experiments.curved_walks import world_of
        return world_of(int(name.split("_")[1]))
    from sim.worlds import load_world
    return load_world(name)


def walk_task(task: Task, out: Path) -> dict:
    from mhmap.body import Move
    from mhmap.geometry.gpac import gpac_frame
    from mhmap.geometry.poses import relative
    from sim.bullet_body import BulletBody
    body = BulletBody(load(task.world), seed=task.seed, sweeps=True)
    try:
        def true_gpac():
            return gpac_frame(body.driver.phi, body.cfg.robot, body.cfg.gpac, root_pose=body.probe.true_body_pose())
        body.start()
        g0 = true_gpac()
        track = []
        for d in task.params["moves"]:
            felt = body.move(Move(d))
            g1 = true_gpac()
            st = felt.info["stages"]
            fe = st.get("front_extend", {})
            track.append({"move": d, "status": felt.status, "class": body.odom.step_class,
                          "sigma": np.round(felt.motion_sigma, 4).tolist(),
                          "motion_est": np.round(felt.motion, 4).tolist(),
                          "motion_true": np.round(relative(g0, g1), 4).tolist(),
                          "obstructed": bool(fe.get("obstructed")) if isinstance(fe, dict) else None,
                          "partial": bool(st.get("partial")), "short": bool(st.get("short")),
                          "retries": "front_extend_retries" in st, "catch_up": "catch_up" in st})
            g0 = g1
        return {"track": track}
    finally:
        body.close()


def classes(track: list) -> list[str]:
    """Each recorded step's class by :func:`mhmap.motion.step_sigma.step_class` from its
    recorded flags (so rows recorded before a class was added are read alike)."""
    from mhmap.motion.step_sigma import step_class
    out, prev, prev_move = [], None, None
    for t in track:
        stages = {"front_extend": {"status": "stalled" if t["obstructed"] else "ok"}, "partial": t["partial"],
                  "short": t["short"], **({"front_extend_retries": {}} if t["retries"] else {}),
                  **({"catch_up": {}} if t["catch_up"] else {})}
        c = step_class(t["status"], stages, prev if prev_move == t["move"] else None, first=not out)
        out.append(c)
        prev, prev_move = c, t["move"]
    return out


def errors(rows: list) -> dict:
    """Per class: (n, 3) arrays of estimate − truth (x, y, θ)."""
    out: dict = {}
    for r in rows:
        track = r.get("track", [])
        for t, c in zip(track, classes(track)):
            d = np.asarray(t["motion_est"], float) - np.asarray(t["motion_true"], float)
            d[2] = (d[2] + math.pi) % (2 * math.pi) - math.pi
            out.setdefault(c, []).append(d)
    return {k: np.array(v) for k, v in out.items()}


def table(rows: list) -> str:
    lines = ["| class | steps | robust σ x / y / θ | rms x / y / θ | p95 abs x / y / θ | ≤ 0.1 m |",
             "|---|---|---|---|---|---|"]
    for k, d in sorted(errors(rows).items(), key=lambda kv: -len(kv[1])):
        rob = 1.4826 * np.median(np.abs(d), axis=0)
        rms = np.sqrt((d ** 2).mean(axis=0))
        p95 = np.quantile(np.abs(d), 0.95, axis=0)
        within = float(np.mean(np.hypot(d[:, 0], d[:, 1]) <= 0.1))
        f = lambda v: " / ".join(f"{x:.3f}" for x in v)
        lines.append(f"| {k} | {len(d)} | {f(rob)} | {f(rms)} | {f(p95)} | {100 * within:.0f}% |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--worlds", nargs="*", default=WORLDS)
    ap.add_argument("--moves", default=MOVES)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-jobs", type=int, default=1)
    ap.add_argument("--md", default=None, help="write the table here")
    a = ap.parse_args(argv)
    tasks = [Task(w, a.seed, condition=a.moves, mapper="bullet", params={"moves": a.moves}) for w in a.worlds]
    rows = [r for r in run_sweep(tasks, walk_task, Path(a.out) / "rows.jsonl", n_jobs=a.n_jobs) if r.get("status") == "done"]
    text = table(rows)
    print(text)
    if a.md:
        Path(a.md).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

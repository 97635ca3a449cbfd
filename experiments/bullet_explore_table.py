"""The Bullet exploration table (issue 14): the Explorer driving the pybullet body, against the
same Explorer driving the kinematic body, on the built-in worlds.

    python -m experiments.bullet_explore_table --out runs/bxt [--worlds ...] [--seeds 0]
        [--max-minutes 20] [--n-jobs 2] [--table experiments/results/bullet_explore_table.md]
        [--pictures experiments/results/bullet_explore]

Per run: exit reason, moves, wall time, ``sim.evaluate`` (topology, coverage, centreline error,
ATE) and the ATE as a percentage of the distance travelled (the summed length of the true node
poses' path). A Bullet run is bounded by ``--max-minutes`` of wall time (exit ``budget``); the
Explorer checkpoints after every move, so the same command continues a killed run. Rows are
appended to ``OUT/rows.jsonl`` as runs finish and reused when the script runs again. With
``--pictures``: the map over the walls with true and believed node poses, per Bullet run.
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import time
from pathlib import Path

import numpy as np

from experiments.runner import Task, passed, run_sweep

WORLDS = ["straight", "T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction", "L_left_junction",
          "60_left_junction"]


def travelled(run_dir: Path) -> float:
    """Length of the true node poses' path [m] (trajectory.csv, harness truth)."""
    from sim.evaluate import read_trajectory
    rows = [r for r in read_trajectory(run_dir / "trajectory.csv") if r["true_x"] != ""]
    xy = np.array([[float(r["true_x"]), float(r["true_y"])] for r in rows]).reshape(-1, 2)
    return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


def explore_task(task: Task, out: Path) -> dict:
    from sim.evaluate import evaluate
    from sim.exploration import explore_world
    body = task.mapper
    t0 = time.perf_counter()
    s = explore_world(task.world, task.seed, out, body=body, mapper="pf", progress=False,
                      max_steps=task.params["max_steps"], max_minutes=task.params.get("max_minutes"))
    ev = evaluate(out, task.world)
    dist = travelled(out)
    ate = ev.get("ate")
    row = {"body": body, "exit_reason": s["exit_reason"], "moves": s["moves"], "nodes": s["nodes"],
           "visited": s["visited"], "run_wall_s": round(time.perf_counter() - t0, 1), "travelled_m": round(dist, 3),
           **{k: ev.get(k) for k in ("topology_ok", "coverage", "centreline_error", "ate", "aligned_coverage",
                                     "aligned_centreline_error", "aligned_topology_ok")},
           "aligned_pass": passed(ev, "aligned_"), "ate_pct": None if ate is None or dist <= 0 else round(100.0 * ate / dist, 2), "pass": passed(ev)}
    pics = task.params.get("pictures")
    if pics and body == "bullet":
        src = out / "map_over_walls.png"
        if src.exists():
            Path(pics).mkdir(parents=True, exist_ok=True)
            shutil.copy(src, Path(pics) / f"bullet_{task.world}_s{task.seed}.png")
    return row


def table(rows: list) -> str:
    def fmt(r, k, f="{:.3f}"):
        v = r.get(k)
        return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else f.format(v)
    lines = ["| world | seed | body | exit | moves | wall s | topology | coverage | centreline m | ATE m | ATE % of travel | pass "
             "| aligned coverage | aligned pass |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("status") != "done":
            lines.append(f"| {r['world']} | {r['seed']} | {r['mapper']} | error: {r.get('exit_reason')} | | | | | | | | | | |")
            continue
        lines.append(f"| {r['world']} | {r['seed']} | {r['body']} | {r['exit_reason']} | {r['moves']} | {r['run_wall_s']:.0f} | "
                     f"{'✓' if r['topology_ok'] else '✗'} | {fmt(r, 'coverage')} | {fmt(r, 'centreline_error')} | "
                     f"{fmt(r, 'ate')} | {fmt(r, 'ate_pct', '{:.1f}')} | {'✓' if r['pass'] else '✗'} | "
                     f"{fmt(r, 'aligned_coverage')} | {'✓' if r.get('aligned_pass') else '✗'} |")
    bullet = [r for r in rows if r.get("status") == "done" and r.get("body") == "bullet"]
    good = [r for r in bullet if r["pass"]]
    ate_ok = [r for r in bullet if r.get("ate_pct") is not None and r["ate_pct"] <= 3.0]
    lines += ["", f"Bullet runs passing (topology right, coverage ≥ 0.9, centreline ≤ 0.10 m): **{len(good)}/{len(bullet)}**; "
              f"ATE ≤ 3 % of the distance travelled: **{len(ate_ok)}/{len(bullet)}**."]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--worlds", nargs="+", default=WORLDS)
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--bodies", nargs="+", default=["bullet", "kinematic"], choices=["bullet", "kinematic"])
    ap.add_argument("--max-minutes", type=float, default=20.0, help="wall-time budget per Bullet run")
    ap.add_argument("--max-steps", type=int, default=400)
    ap.add_argument("--n-jobs", type=int, default=1)
    ap.add_argument("--table", default=None)
    ap.add_argument("--pictures", default=None)
    a = ap.parse_args(argv)
    ts = [Task(w, s, condition="explore", mapper=b,
               params={"max_steps": a.max_steps, "max_minutes": a.max_minutes if b == "bullet" else None,
                       "pictures": a.pictures})
          for w in a.worlds for s in a.seeds for b in a.bodies]
    rows = run_sweep(ts, explore_task, Path(a.out) / "rows.jsonl", n_jobs=a.n_jobs)
    md = table(rows)
    print(md)
    if a.table:
        Path(a.table).write_text("# Bullet exploration table (issue 14)\n\nMade by `python -m experiments.bullet_explore_table "
                                 f"--out DIR --seeds {' '.join(map(str, a.seeds))} --max-minutes {a.max_minutes:g}`.\n\n{md}\n")
    print(json.dumps({"rows": len(rows)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

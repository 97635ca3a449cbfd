"""Curved-pipe walks (issue 14): does the Bullet gait follow generated curved pipes?

    python -m experiments.curved_walks --out runs/cw [--seeds 0 1 ...] [--steps 20] [--n-jobs 2]
        [--table experiments/results/curved_walks.md]

Per seed: a ``sim.worlds.builder.curved_pipe`` (16 m; width and largest curvature drawn from the
seed: widths 0.3–0.6 m, curvature 0.3–1.0 /m, i.e. bend radius ≥ 1 m), ``STEPS`` forward gait
steps without sweeps (``sim.commands.walk.walk``, the code behind ``mhmap walk``). A run passes
when no step is ``anchor_failed`` and the summed estimated travel is within 15 % of the true one
(the issue's target: in ≥ 90 % of runs). Each step's estimated and true GPAC motion is kept in the
row for the step confusion table. Rows are reused when the script runs again.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from experiments.runner import Task, run_sweep

WIDTHS = (0.3, 0.4, 0.5, 0.6)


def world_of(seed: int):
    from sim.worlds.builder import curved_pipe
    rng = np.random.default_rng(10_000 + seed)
    width = float(WIDTHS[seed % len(WIDTHS)])
    k = float(np.round(rng.uniform(0.3, 1.0), 2))
    return curved_pipe(seed=seed, width=width, max_curvature=k, name=f"curved_{seed}_w{width:g}_k{k:g}")


def walk_task(task: Task, out: Path) -> dict:
    from sim.commands.walk import walk
    w = world_of(task.seed)
    from experiments.step_confusion import track_entry
    steps = walk(w, "f" * int(task.params["steps"]), seed=0, out=out)["steps"]
    true = float(sum(st["travel_true"] for st in steps))
    est = float(sum(st["travel_est"] for st in steps))
    statuses = [st["status"] for st in steps]
    err = abs(est - true) / max(abs(true), 1e-9)
    track = [track_entry(st["status"], st["motion_est"], st["motion_true"], st.get("reference_spread"), st["stages"])
             for st in steps]
    return {"world_name": w.name, "width": w.pipe_width, "travel_true_m": round(true, 3), "travel_est_m": round(est, 3),
            "travel_err_pct": round(100 * err, 1), "statuses": {k: statuses.count(k) for k in dict.fromkeys(statuses)},
            "anchor_failed": statuses.count("anchor_failed"),
            "pass": bool(statuses.count("anchor_failed") == 0 and err <= 0.15), "track": track}


def table(rows: list) -> str:
    lines = ["| seed | world | true travel m | estimated m | error % | statuses | pass |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.get("status") != "done":
            lines.append(f"| {r['seed']} | error: {r.get('exit_reason')} | | | | | |")
            continue
        lines.append(f"| {r['seed']} | {r['world_name']} | {r['travel_true_m']:.2f} | {r['travel_est_m']:.2f} | "
                     f"{r['travel_err_pct']:.1f} | {r['statuses']} | {'✓' if r['pass'] else '✗'} |")
    ok = [r for r in rows if r.get("pass")]
    lines += ["", f"Runs with no `anchor_failed` and the estimate within 15 % of the true travel: **{len(ok)}/{len(rows)}** "
                  f"(target ≥ 90 %)."]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", nargs="+", type=int, default=list(range(8)))
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--n-jobs", type=int, default=1)
    ap.add_argument("--table", default=None)
    a = ap.parse_args(argv)
    ts = [Task(f"curved_{s}", s, condition="walk", mapper="bullet", params={"steps": a.steps}) for s in a.seeds]
    rows = run_sweep(ts, walk_task, Path(a.out) / "rows.jsonl", n_jobs=a.n_jobs)
    md = table(rows)
    print(md)
    if a.table:
        Path(a.table).write_text(f"# Curved-pipe walks (issue 14), Bullet body\n\n{md}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Mapper comparison of issue 5: worlds straight, T_side, T_bottom, Y, X, L, 60° × seeds × mappers
naive / axis / junction — synth + evaluate → a markdown table (topology right, coverage,
centreline error, ATE).

    python -m experiments.mapper_table --out runs/mapper_table [--seeds 5] [--mappers naive,axis,junction]
                                       [--n-jobs 2] [--backend dask --scheduler ADDRESS]

Runs go through ``experiments.runner``: every run directory is kept under --out/runs; results.jsonl
has a row per run and finished rows are reused (delete a row to redo its run); table.md the
summary.
"""
from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

import numpy as np

from experiments.runner import Task, add_backend_args, run_sweep

WORLDS = ["straight", "T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction",
          "L_left_junction", "60_left_junction"]
MAPPERS = ["naive", "axis", "junction"]


def synth_and_score(task: Task, run_dir: Path) -> dict:
    """The runner task: ``mhmap synth`` of the task's world, seed and mapper, scored."""
    from sim.synth_job import synth
    from sim.evaluate import evaluate
    synth(task.world, task.seed, run_dir, task.mapper, progress=False)
    r = evaluate(run_dir, task.world)
    r.pop("run", None)
    return r


def summary_cells(rs: list[dict]) -> str:
    """The 'runs | topology right | coverage | centreline error | ATE' cells of a group of runs
    (means over the runs that have the figure; a run that failed counts as coverage 0)."""
    def f(k):
        v = [r.get(k, 0.0 if k == "coverage" else None) for r in rs]
        return np.nanmean([math.nan if x is None else x for x in v])
    topo = sum(bool(r.get("topology_ok")) for r in rs)
    return f"{len(rs)} | {topo}/{len(rs)} | {f('coverage'):.3f} | {f('centreline_error'):.3f} | {f('ate'):.3f}"


def table(results: list[dict], worlds, mappers) -> str:
    lines = ["| world | mapper | runs | topology right | coverage | centreline error [m] | ATE [m] |",
             "|---|---|---|---|---|---|---|"]
    for w in worlds:
        for m in mappers:
            rs = [r for r in results if r["world"] == w and r["mapper"] == m]
            if not rs:
                continue
            lines.append(f"| {w} | {m} | {summary_cells(rs)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/mapper_table")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--worlds", default=",".join(WORLDS))
    ap.add_argument("--mappers", default=",".join(MAPPERS))
    add_backend_args(ap)
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    out = Path(a.out)
    worlds, mappers = a.worlds.split(","), a.mappers.split(",")
    tasks = [Task(w, seed, "nominal", m, cls="builtin") for seed in range(a.seeds) for w in worlds for m in mappers]
    rows = run_sweep(tasks, synth_and_score, out / "results.jsonl", a.n_jobs, a.backend, a.scheduler)
    for r in rows:
        print(f"{r['world']:18s} {r['mapper']:9s} s{r['seed']} topo={r.get('topology_ok')} cov={r.get('coverage')} "
              f"cl={r.get('centreline_error')} ate={r.get('ate')} {r['status']} "
              f"{r['exit_reason'] if r['status'] != 'done' else ''}")
    (out / "table.md").write_text(table(rows, worlds, mappers) + "\n")
    print(table(rows, worlds, mappers))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

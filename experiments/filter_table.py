"""Issue 6 table: the particle filter (pf) against the junction mapper on the *same* synthetic
experiences — worlds straight, T_side, T_bottom, Y, X, L, 60° × seeds — nominal and noisy
(joint-angle noise σ = 0.01 rad, motion-estimate noise doubled): topology right, coverage,
centreline error, ATE.

    python -m experiments.filter_table --out runs/filter_table [--seeds 5] [--particles 40] [--conditions nominal,noisy]
                                       [--n-jobs 2] [--filter-jobs 1] [--backend dask --scheduler ADDRESS]

Per (condition, world, seed) one experience is generated (``sim.synthetic``) and saved under
--out; each mapper maps it through the pipeline into its own run directory, which
``sim.evaluate`` scores. Runs go through ``experiments.runner``: results.jsonl has every run
(finished rows reused), table.md the summary. ``--n-jobs`` is the number of runs at a time,
``--filter-jobs`` the particle filter's own workers within a run.
"""
from __future__ import annotations

import argparse
import dataclasses
import logging
import os
from pathlib import Path

import numpy as np

from experiments.mapper_table import summary_cells
from experiments.runner import Task, add_backend_args, run_sweep

WORLDS = ["straight", "T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction",
          "L_left_junction", "60_left_junction"]
MAPPERS = ["pf", "junction"]
CONDITIONS = {"nominal": dict(joint_noise=0.0, motion_scale=1.0),
              "noisy": dict(joint_noise=0.01, motion_scale=2.0)}


def experience(world, seed, cond, out: Path):
    """The (condition, world, seed) experience, made once and shared by the mappers' runs
    (written to a temporary name and renamed, so parallel runs never read half a file)."""
    from mhmap.io.experience import Experience
    from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticSource
    p = out / f"exp__{cond}__{Path(world).stem}__s{seed}.npz"
    if p.exists():
        return Experience.load(p)
    c = CONDITIONS[cond]
    exp = SyntheticSource(world, seed=seed, joint_noise=c["joint_noise"],
                          motion_noise=np.asarray(DEFAULT_MOTION_NOISE) * c["motion_scale"]).run("explore")
    tmp = p.with_name(f"{p.stem}.{os.getpid()}.tmp.npz")
    exp.save(tmp)
    os.replace(tmp, p)
    return exp


def map_and_score(task: Task, run_dir: Path) -> dict:
    """The runner task: map the shared experience with the task's mapper, score the run."""
    from mhmap.config import MhmapConfig
    from mhmap.pipeline import MappingPipeline
    from sim.evaluate import evaluate
    exp = experience(task.world, task.seed, task.condition, run_dir.parent.parent)
    cfg = MhmapConfig()
    cfg = dataclasses.replace(cfg, filter=dataclasses.replace(cfg.filter, n_particles=task.params["particles"],
                                                              n_jobs=task.params["filter_jobs"]))
    MappingPipeline(cfg, task.mapper, task.seed, command="filter_table").run(exp, run_dir, progress=False)
    r = evaluate(run_dir, task.world)
    r.pop("run", None)
    return r


def table(results, worlds, mappers, conds) -> str:
    lines = ["| condition | world | mapper | runs | topology right | coverage | centreline error [m] | ATE [m] |",
             "|---|---|---|---|---|---|---|---|"]
    for c in conds:
        for w in worlds:
            for m in mappers:
                rs = [r for r in results if r["world"] == w and r["mapper"] == m and r["condition"] == c]
                if not rs:
                    continue
                lines.append(f"| {c} | {w} | {m} | {summary_cells(rs)} |")
        for m in mappers:
            rs = [r for r in results if r["mapper"] == m and r["condition"] == c]
            if rs:
                lines.append(f"| {c} | **all** | {m} | {summary_cells(rs)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/filter_table")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--seed-list", default=None, help="comma-separated seeds (overrides --seeds)")
    ap.add_argument("--worlds", default=",".join(WORLDS))
    ap.add_argument("--mappers", default=",".join(MAPPERS))
    ap.add_argument("--conditions", default="nominal,noisy")
    ap.add_argument("--particles", type=int, default=40)
    ap.add_argument("--filter-jobs", type=int, default=1, help="the particle filter's workers within one run")
    add_backend_args(ap)
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    out = Path(a.out)
    worlds, mappers, conds = a.worlds.split(","), a.mappers.split(","), a.conditions.split(",")
    for c in conds:
        if c not in CONDITIONS:
            ap.error(f"unknown condition {c!r}; expected {sorted(CONDITIONS)}")
    seeds = range(a.seeds) if not a.seed_list else [int(v) for v in a.seed_list.split(",")]
    params = {"particles": a.particles, "filter_jobs": a.filter_jobs}
    tasks = [Task(w, seed, c, m, cls="builtin", params=params) for c in conds for seed in seeds for w in worlds for m in mappers]
    rows = run_sweep(tasks, map_and_score, out / "results.jsonl", a.n_jobs, a.backend, a.scheduler)
    for r in rows:
        print(f"{r['condition']:7s} {r['world']:18s} {r['mapper']:9s} s{r['seed']} topo={r.get('topology_ok')} "
              f"cov={r.get('coverage')} cl={r.get('centreline_error')} ate={r.get('ate')} t={r.get('wall_s')} "
              f"{r['exit_reason'] if r['status'] != 'done' else ''}")
    (out / "table.md").write_text(table(rows, worlds, mappers, conds) + "\n")
    print(table(rows, worlds, mappers, conds))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

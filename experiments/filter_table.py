"""Issue 6 table: the particle filter (pf) against the junction mapper on the *same* synthetic
experiences — worlds straight, T_side, T_bottom, Y, X, L, 60° × seeds — nominal and noisy
(joint-angle noise σ = 0.01 rad, motion-estimate noise doubled): topology right, coverage,
centreline error, ATE.

    python -m experiments.filter_table --out runs/filter_table [--seeds 5] [--particles 40] [--conditions nominal,noisy]

Per (condition, world, seed) one experience is generated (``sim.synthetic``) and saved; each mapper
maps it through the pipeline into its own run directory, which ``sim.evaluate`` scores. Finished
runs are reused; results.jsonl has every run, table.md the summary.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

from experiments.mapper_table import summary_cells

WORLDS = ["straight", "T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction",
          "L_left_junction", "60_left_junction"]
MAPPERS = ["pf", "junction"]
CONDITIONS = {"nominal": dict(joint_noise=0.0, motion_scale=1.0),
              "noisy": dict(joint_noise=0.01, motion_scale=2.0)}


def experience(world, seed, cond, out: Path):
    from mhmap.io.experience import Experience
    from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticSource
    p = out / f"exp__{cond}__{world}__s{seed}.npz"
    if p.exists():
        return Experience.load(p)
    c = CONDITIONS[cond]
    exp = SyntheticSource(world, seed=seed, joint_noise=c["joint_noise"],
                          motion_noise=np.asarray(DEFAULT_MOTION_NOISE) * c["motion_scale"]).run("explore")
    exp.save(p)
    return exp


def one(exp, world, seed, cond, mapper, out: Path, particles: int, n_jobs: int) -> dict:
    from mhmap.config import FilterConfig, MhmapConfig
    from mhmap.mapping.pipeline import MappingPipeline
    from sim.evaluate import evaluate
    d = out / f"{cond}__{world}__{mapper}__s{seed}"
    done = d / "run.json"
    t0 = time.perf_counter()
    if not (done.exists() and json.loads(done.read_text()).get("status") == "done"):
        cfg = MhmapConfig()
        cfg = dataclasses.replace(cfg, filter=dataclasses.replace(cfg.filter, n_particles=particles, n_jobs=n_jobs))
        MappingPipeline(cfg, mapper, seed, command="filter_table").run(exp, d, progress=False)
    r = evaluate(d, world)
    r.update(world=world, seed=seed, mapper=mapper, condition=cond, seconds=round(time.perf_counter() - t0, 1))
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
    ap.add_argument("--n-jobs", type=int, default=1)
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    worlds, mappers, conds = a.worlds.split(","), a.mappers.split(","), a.conditions.split(",")
    for c in conds:
        if c not in CONDITIONS:
            ap.error(f"unknown condition {c!r}; expected {sorted(CONDITIONS)}")
    results = []
    with open(out / "results.jsonl", "a") as fh:
        for c in conds:
            for seed in (range(a.seeds) if not a.seed_list else [int(v) for v in a.seed_list.split(",")]):
                for w in worlds:
                    exp = experience(w, seed, c, out)
                    for m in mappers:
                        try:
                            r = one(exp, w, seed, c, m, out, a.particles, a.n_jobs)
                        except Exception as exc:  # one broken run must not lose the table
                            r = {"world": w, "seed": seed, "mapper": m, "condition": c, "topology_ok": False,
                                 "coverage": 0.0, "centreline_error": math.nan, "ate": math.nan,
                                 "error": f"{type(exc).__name__}: {exc}"}
                        results.append(r)
                        fh.write(json.dumps(r, default=str) + "\n")
                        fh.flush()
                        print(f"{c:7s} {w:18s} {m:9s} s{seed} topo={r.get('topology_ok')} cov={r.get('coverage')} "
                              f"cl={r.get('centreline_error')} ate={r.get('ate')} t={r.get('seconds')} {r.get('error', '')}",
                              flush=True)
                        (out / "table.md").write_text(table(results, worlds, mappers, conds) + "\n")
    print(table(results, worlds, mappers, conds))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

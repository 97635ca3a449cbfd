"""Mapper comparison of issue 5: worlds straight, T_side, T_bottom, Y, X, L, 60° × seeds × mappers
naive / axis / junction — synth + evaluate → a markdown table (topology right, coverage,
centreline error, ATE).

    python -m experiments.mapper_table --out runs/mapper_table [--seeds 5] [--mappers naive,axis,junction]

Every run directory is kept under --out; finished runs are reused (delete a directory to redo
it); results.jsonl collects the per-run scores and table.md the summary.
"""
from __future__ import annotations

import argparse
import json
import logging
import math
from pathlib import Path

import numpy as np

WORLDS = ["straight", "T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction",
          "L_left_junction", "60_left_junction"]
MAPPERS = ["naive", "axis", "junction"]


def one(world: str, seed: int, mapper: str, out: Path) -> dict:
    from sim.commands.synth import synth
    from sim.evaluate import evaluate
    d = out / f"{world}__{mapper}__s{seed}"
    done = d / "run.json"
    if not (done.exists() and json.loads(done.read_text()).get("status") == "done"):
        synth(world, seed, d, mapper, progress=False)
    r = evaluate(d, world)
    r.update(world=world, seed=seed, mapper=mapper)
    return r


def summary_cells(rs: list[dict]) -> str:
    """The 'runs | topology right | coverage | centreline error | ATE' cells of a group of runs
    (means over the runs that have the figure)."""
    def f(k):
        v = [r.get(k) for r in rs]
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
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    worlds, mappers = a.worlds.split(","), a.mappers.split(",")
    results = []
    with open(out / "results.jsonl", "w") as fh:
        for seed in range(a.seeds):
            for w in worlds:
                for m in mappers:
                    try:
                        r = one(w, seed, m, out)
                    except Exception as exc:  # one broken run must not lose the table
                        r = {"world": w, "seed": seed, "mapper": m, "topology_ok": False, "coverage": 0.0,
                             "centreline_error": math.nan, "ate": math.nan, "error": f"{type(exc).__name__}: {exc}"}
                    results.append(r)
                    fh.write(json.dumps(r, default=str) + "\n")
                    fh.flush()
                    print(f"{w:18s} {m:9s} s{seed} topo={r['topology_ok']} cov={r.get('coverage')} "
                          f"cl={r.get('centreline_error')} ate={r.get('ate')} {r.get('error', '')}", flush=True)
                    (out / "table.md").write_text(table(results, worlds, mappers) + "\n")
    print(table(results, worlds, mappers))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

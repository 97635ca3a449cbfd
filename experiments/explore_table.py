"""The exploration table (issue 13): the Explorer with the kinematic body against the
route-planned synthetic experiences of ``mhmap synth``, on the built-in worlds × seeds.

    python -m experiments.explore_table --out runs/xt [--worlds ...] [--seeds 0 1 2 3 4] [--n-jobs 1]
        [--navigate]  [--table experiments/results/explore_table.md] [--set SECTION.KEY=VALUE ...]

Per run: exit reason, moves (concertina steps), nodes, the fraction of the true centreline a
leading tip passed within 0.2 m of (``visited``), ``sim.evaluate`` (topology, coverage,
centreline error, ATE) and wall time; the synth route's moves and scores beside it. Rows are
appended to ``OUT/rows.jsonl`` as runs finish and reused when the script runs again. With
``--navigate``: from the end of every seed-0 exploration, ``mhmap navigate`` to the far end of
every mapped arm (each map terminal), true arrival error of the leading tip.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from experiments.runner import add_set_args, config_of_sets, passed

WORLDS = ["straight", "T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction", "L_left_junction",
          "60_left_junction"]


def run_name(kind: str, world: str, seed: int) -> str:
    """The run directory of one row of the table, under ``--out``."""
    return f"{kind}_{world}_s{seed}"


def run_explore(world: str, seed: int, out: Path, cfg=None) -> dict:
    from sim.evaluate import evaluate
    from sim.exploration import explore_world
    t0 = time.perf_counter()
    s = explore_world(world, seed, out, body="kinematic", mapper="pf", cfg=cfg, progress=False, max_steps=400)
    ev = evaluate(out, world)
    return {"kind": "explore", "world": world, "seed": seed, "exit_reason": s["exit_reason"], "moves": s["moves"],
            "nodes": s["nodes"], "visited": s["visited"], "wall_s": round(time.perf_counter() - t0, 1),
            **{k: ev.get(k) for k in ("topology_ok", "coverage", "centreline_error", "ate")}, "pass": passed(ev)}


def run_synth(world: str, seed: int, out: Path, cfg=None) -> dict:
    from sim.synth_job import synth
    from sim.evaluate import evaluate
    t0 = time.perf_counter()
    synth(world, seed, out, mapper="pf", cfg=cfg, progress=False)
    from mhmap.io.experience import Experience
    exp = Experience.load(out)
    moves = sum(1 for n in exp.nodes if n.action in ("f", "b"))
    ev = evaluate(out, world)
    return {"kind": "synth", "world": world, "seed": seed, "moves": moves, "nodes": len(exp),
            "wall_s": round(time.perf_counter() - t0, 1),
            **{k: ev.get(k) for k in ("topology_ok", "coverage", "centreline_error", "ate")}, "pass": passed(ev)}


def run_navigation(world: str, run_dir: Path, out: Path) -> list[dict]:
    """From the end of one exploration: to every terminal of its map, in turn from the
    exploration's final state (each trip starts there)."""
    from sim.navigation import navigate_run, map_terminals
    rows = []
    for tid, xy in enumerate(map_terminals(run_dir)):
        r = navigate_run(run_dir, out / f"t{tid}", target=xy, max_steps=80, progress=False)
        rows.append({"kind": "navigate", "world": world, "terminal": tid, "target": [round(v, 3) for v in xy],
                     "exit_reason": r["exit_reason"], "moves": r["moves"], "arrival_error": r["arrival_error"],
                     "believed_error": r["believed_error"]})
    return rows


def table(rows: list[dict]) -> str:
    ex = {(r["world"], r["seed"]): r for r in rows if r["kind"] == "explore"}
    sy = {(r["world"], r["seed"]): r for r in rows if r["kind"] == "synth"}
    lines = ["| world | runs | complete | visited ≥ 0.95 | map passes | coverage | centreline [m] | ATE [m] | moves | "
             "synth: map passes | synth coverage | synth moves | moves / synth moves |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    worlds = list(dict.fromkeys(w for w, _ in ex))
    tot = {"n": 0, "c": 0, "v": 0, "p": 0, "sp": 0}
    for w in worlds + ["**all**"]:
        keys = [k for k in ex if k[0] == w] if w != "**all**" else list(ex)
        e = [ex[k] for k in keys]
        s = [sy[k] for k in keys if k in sy]
        if not e:
            continue
        n = len(e)
        comp = sum(r["exit_reason"] == "complete" for r in e)
        vis = sum(r["visited"] >= 0.95 for r in e)
        ok = sum(r["pass"] for r in e)
        m = lambda rs, k: float(np.mean([r[k] for r in rs if r.get(k) is not None])) if rs else float("nan")
        eff = [ex[k]["moves"] / sy[k]["moves"] for k in keys if k in sy and sy[k]["moves"]]
        lines.append(f"| {w} | {n} | {comp}/{n} | {vis}/{n} | {ok}/{n} | {m(e, 'coverage'):.3f} | {m(e, 'centreline_error'):.3f} | "
                     f"{m(e, 'ate'):.3f} | {m(e, 'moves'):.1f} | {sum(r['pass'] for r in s)}/{len(s)} | "
                     f"{m(s, 'coverage'):.3f} | {m(s, 'moves'):.1f} | {np.mean(eff) if eff else float('nan'):.2f} |")
    per = ["", "| world | seed | exit | moves | visited | topology | coverage | centreline [m] | ATE [m] | pass | synth pass | synth coverage | synth moves | wall [s] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for k in sorted(ex, key=lambda k: (WORLDS.index(k[0]) if k[0] in WORLDS else 99, k[1])):
        r, s = ex[k], sy.get(k, {})
        per.append(f"| {k[0]} | {k[1]} | {r['exit_reason']} | {r['moves']} | {r['visited']:.3f} | {r['topology_ok']} | "
                   f"{r['coverage']:.3f} | {r['centreline_error']:.3f} | {r['ate']:.3f} | {r['pass']} | {s.get('pass', '')} | "
                   f"{s.get('coverage', float('nan')):.3f} | {s.get('moves', '')} | {r['wall_s']} |")
    nav = [r for r in rows if r["kind"] == "navigate"]
    out = "\n".join(lines + per)
    if nav:
        errs = np.array([r["arrival_error"] for r in nav], float)
        out += ("\n\n**Navigation** (seed-0 explorations, to every map terminal; arrival error = true leading tip "
                f"to target): {int(np.sum(errs <= 0.5))}/{len(errs)} trips within 0.5 m, median {np.median(errs):.3f} m, "
                f"max {errs.max():.3f} m.\n\n| world | terminal | target | exit | moves | true arrival error [m] | believed error [m] |\n"
                "|---|---|---|---|---|---|---|\n")
        out += "\n".join(f"| {r['world']} | {r['terminal']} | {r['target']} | {r['exit_reason']} | {r['moves']} | "
                         f"{r['arrival_error']:.3f} | {r['believed_error']:.3f} |" for r in nav)
    return out + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--worlds", nargs="*", default=WORLDS)
    ap.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--kinds", nargs="*", default=["explore", "synth"])
    ap.add_argument("--navigate", action="store_true")
    ap.add_argument("--n-jobs", type=int, default=1)
    ap.add_argument("--table", default=None, help="write the markdown table here")
    add_set_args(ap)
    a = ap.parse_args(argv)
    cfg = config_of_sets(ap, a.set)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "rows.jsonl"
    rows = [json.loads(l) for l in rows_path.read_text().splitlines()] if rows_path.exists() else []
    done = {(r["kind"], r["world"], r.get("seed")) for r in rows}
    tasks = [(k, w, s) for w in a.worlds for s in a.seeds for k in a.kinds if (k, w, s) not in done]

    def one(k, w, s):
        fn = run_explore if k == "explore" else run_synth
        return fn(w, s, out / run_name(k, w, s), cfg)

    from joblib import Parallel, delayed
    from tqdm import tqdm
    with open(rows_path, "a") as fh:
        for r in tqdm(Parallel(n_jobs=a.n_jobs, return_as="generator")(delayed(one)(*t) for t in tasks),
                      total=len(tasks), desc="runs"):
            fh.write(json.dumps(r) + "\n")
            fh.flush()
            rows.append(r)
    if a.navigate and not any(r["kind"] == "navigate" for r in rows):
        with open(rows_path, "a") as fh:
            for w in a.worlds:
                for r in run_navigation(w, out / f"explore_{w}_s0", out / f"nav_{w}"):
                    fh.write(json.dumps(r) + "\n")
                    rows.append(r)
    text = table(rows)
    print(text)
    if a.table:
        Path(a.table).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The two readings of the map targets, side by side: strict (the map where it lies, tied to the
known start pose) and aligned (after the rigid motion that best lays the believed node poses on
the true ones; ``sim.evaluate``), re-scored from finished run directories without re-running.

    python -m experiments.aligned_reading DIR [DIR ...] [--md OUT.md]

Each DIR is a table's output: a generalization table (``results.jsonl`` and ``runs/KEY``, the
generated worlds regenerated from their seed) or an exploration table (``rows.jsonl`` and
``KIND_WORLD_sSEED``, the built-in worlds). Prints per world class (generated) or per world
(built-in) the runs that pass each reading, and the runs that pass only when aligned: their
failure is where the map lies (drift from the start), not its shape. Analysis only (it reads
the truth).
"""
from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

from experiments.runner import passed


def rescored(table_dir) -> list[dict]:
    """One row per finished run of ``table_dir``: its group, world, seed and both readings."""
    from sim.evaluate import evaluate
    d = Path(table_dir)
    out = []
    if (d / "results.jsonl").exists():
        from sim.generator import generate_world
        for line in (d / "results.jsonl").read_text().splitlines():
            r = json.loads(line)
            run = d / "runs" / r["key"]
            if r.get("status", "done") != "done" or not (run / "map.json").exists():
                continue
            gen_seed = int(r["world"].rsplit("_", 1)[1])          # gen_CLASS_SEED (generalize.tasks_for)
            out.append({"group": r["class"], "world": r["world"], "seed": r["seed"],
                        **evaluate(run, generate_world(gen_seed, r["class"]))})
    elif (d / "rows.jsonl").exists():
        from experiments.explore_table import run_name
        for line in (d / "rows.jsonl").read_text().splitlines():
            r = json.loads(line)
            run = d / run_name(r["kind"], r["world"], r["seed"])
            if not (run / "map.json").exists():
                continue
            out.append({"group": r["world"], "world": r["world"], "seed": r["seed"], **evaluate(run, r["world"])})
    else:
        raise FileNotFoundError(f"{d}: neither results.jsonl (generalize) nor rows.jsonl (explore_table)")
    return out


def table(rows: list[dict], title: str) -> str:
    groups = defaultdict(list)
    for r in rows:
        groups[r["group"]].append(r)
    lines = [f"**{title}**", "", "| group | runs | strict pass | aligned pass | mean coverage strict / aligned | mean abs dθ of the fit [rad] |",
             "|---|---|---|---|---|---|"]
    for g in sorted(groups) + ["all"]:
        rs = rows if g == "all" else groups[g]
        cov = sum(r["coverage"] for r in rs) / len(rs)
        acov = sum(r.get("aligned_coverage", r["coverage"]) for r in rs) / len(rs)
        dth = sum(abs(r.get("alignment", [0, 0, 0])[2]) for r in rs) / len(rs)
        lines.append(f"| {g} | {len(rs)} | {sum(passed(r) for r in rs)} | {sum(passed(r, 'aligned_') for r in rs)} "
                     f"| {cov:.3f} / {acov:.3f} | {dth:.4f} |")
    only = [r for r in rows if passed(r, "aligned_") and not passed(r)]
    worse = [r for r in rows if passed(r) and not passed(r, "aligned_")]
    lines += ["", f"Pass only when aligned ({len(only)}): " + ", ".join(f"{r['world']} s{r['seed']}" for r in only)]
    if worse:
        lines.append(f"Pass strict but not aligned ({len(worse)}): " + ", ".join(f"{r['world']} s{r['seed']}" for r in worse))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--md", help="also append the tables to this markdown file")
    a = ap.parse_args(argv)
    try:
        text = "\n".join(table(rescored(d), d) for d in a.dirs)
    except (FileNotFoundError, ValueError, KeyError) as exc:
        ap.error(str(exc))
    print(text)
    if a.md:
        with open(a.md, "a") as fh:
            fh.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

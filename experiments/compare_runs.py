"""Paired comparison of two sets of scored runs: a candidate change against the main code.

    python -m experiments.compare_runs BASE.jsonl CANDIDATE.jsonl [BASE2.jsonl CANDIDATE2.jsonl ...]

Each file is a row file of ``experiments.explore_table`` (``rows.jsonl``: one row per kind,
world and seed) or of ``experiments.generalize`` (``results.jsonl``: one row per condition,
world, seed and mapper). Files come in pairs (base, candidate); rows are paired by their run
key, so a change is judged run by run, not by totals alone. Printed per row group (explore /
synth / generated): runs paired, passes in each, the runs whose pass flag flipped each way,
the two-sided sign-test p-value of those flips (exact binomial, ties dropped), and the mean
coverage and centreline error of each. The maps of this project are chaotic in their inputs —
a small change reshuffles which runs pass — so a difference of a few flips on 35 runs is within
that noise; the sign test says how unlikely the flips are under "no effect".

A run passes as in ``sim.evaluate`` / the issue tables: topology right, coverage ≥ 0.9 and
centreline error ≤ 0.10 m (:func:`experiments.runner.passed`).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from experiments.runner import json_lines, passed


class RowsError(ValueError):
    pass


def load_rows(path) -> dict:
    """{run key: row} of a row file; the key is (group, world, seed) with group the explore
    table's kind or ``generated:<condition>:<mapper>`` for generalize rows."""
    p = Path(path)
    if not p.exists():
        raise RowsError(f"{p}: no such row file")
    out = {}
    for n, r in json_lines(p, RowsError):
        if "world" not in r or "seed" not in r:
            raise RowsError(f"{p}:{n}: a row needs 'world' and 'seed', got keys {sorted(r)}")
        group = r["kind"] if "kind" in r else f"generated:{r.get('condition', '?')}:{r.get('mapper', '?')}"
        out[(group, r["world"], int(r["seed"]))] = r
    if not out:
        raise RowsError(f"{p}: no rows")
    return out


def sign_test(better: int, worse: int) -> float:
    """Two-sided exact sign test of ``better`` against ``worse`` flips (ties dropped)."""
    n = better + worse
    if n == 0:
        return 1.0
    k = min(better, worse)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0 ** n
    return min(1.0, 2.0 * tail)


def _mean(rows, key) -> float:
    v = [r.get(key) for r in rows]
    v = [x for x in v if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)]
    return sum(v) / len(v) if v else math.nan


def compare(base: dict, cand: dict) -> list[dict]:
    """One summary per row group over the runs present in both."""
    groups = sorted({k[0] for k in base} & {k[0] for k in cand})
    out = []
    for g in groups:
        keys = sorted(k for k in base if k[0] == g and k in cand)
        b = [base[k] for k in keys]
        c = [cand[k] for k in keys]
        better = [k for k, x, y in zip(keys, b, c) if not passed(x) and passed(y)]
        worse = [k for k, x, y in zip(keys, b, c) if passed(x) and not passed(y)]
        out.append({"group": g, "runs": len(keys), "base_pass": sum(map(passed, b)), "cand_pass": sum(map(passed, c)),
                    "better": better, "worse": worse, "p": sign_test(len(better), len(worse)),
                    "base_coverage": _mean(b, "coverage"), "cand_coverage": _mean(c, "coverage"),
                    "base_centreline": _mean(b, "centreline_error"), "cand_centreline": _mean(c, "centreline_error"),
                    "unpaired": len({k for k in base if k[0] == g} ^ {k for k in cand if k[0] == g})})
    return out


def report(summaries: list[dict]) -> str:
    lines = ["| group | runs | pass base | pass candidate | better / worse | sign test p | coverage base / cand "
             "| centreline base / cand [m] |", "|---|---|---|---|---|---|---|---|"]
    for s in summaries:
        lines.append(f"| {s['group']} | {s['runs']} | {s['base_pass']} | {s['cand_pass']} | {len(s['better'])} / "
                     f"{len(s['worse'])} | {s['p']:.3f} | {s['base_coverage']:.3f} / {s['cand_coverage']:.3f} | "
                     f"{s['base_centreline']:.3f} / {s['cand_centreline']:.3f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", help="row files in pairs: BASE CANDIDATE [BASE CANDIDATE ...]")
    a = ap.parse_args(argv)
    if len(a.files) % 2:
        ap.error(f"row files come in pairs (base, candidate); got {len(a.files)} files")
    base, cand = {}, {}
    for i in range(0, len(a.files), 2):
        for d, f in ((base, a.files[i]), (cand, a.files[i + 1])):
            try:
                d.update(load_rows(f))
            except RowsError as exc:
                ap.exit(2, f"compare_runs: {exc}\n")
    summaries = compare(base, cand)
    if not summaries:
        ap.exit(2, "compare_runs: the base and candidate files share no row group\n")
    print(report(summaries))
    for s in summaries:
        if s["unpaired"]:
            print(f"{s['group']}: {s['unpaired']} runs are in only one of the two sets (left out)")
        for tag, ks in (("better", s["better"]), ("worse", s["worse"])):
            if ks:
                print(f"{s['group']} {tag}: " + ", ".join(f"{w} s{sd}" for _, w, sd in ks))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

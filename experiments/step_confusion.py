"""The step confusion table (issue 14): is a Bullet step the gait calls ``ok`` one whose motion
estimate can be trusted?

    python -m experiments.step_confusion ROWS.jsonl [ROWS.jsonl ...] [--md FILE]

Reads the per-step records of ``experiments.steer_matrix`` rows (``track``: the gait's raw
status, the odometer's GPAC step motion and the true one, harness truth) and prints, per status,
the steps and their estimate error — the distance between the estimated and the true step
translation, and the heading difference — with the fraction of steps within 0.1 m.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

LIMIT = 0.10   # [m] an ok step's estimate should be within this of the truth (issue 14)


def track_entry(status: str, motion_est, motion_true, spread, stages: dict) -> dict:
    """One step as the experiment scripts record it for this table: the gait's raw status, the
    estimated and true GPAC step motion, the reference spread and each stage's status."""
    return {"raw_status": status, "motion_est": np.round(np.asarray(motion_est, float), 4).tolist(),
            "motion_true": np.round(np.asarray(motion_true, float), 4).tolist(), "reference_spread": spread,
            "stage_status": {k: v.get("status") for k, v in stages.items() if isinstance(v, dict)}}


def steps(paths) -> list[dict]:
    out = []
    for p in paths:
        for line in Path(p).read_text().splitlines():
            if not line.strip():
                continue
            r = json.loads(line)
            for i, t in enumerate(r.get("track", [])):
                if "motion_est" not in t:
                    continue
                e, g = np.asarray(t["motion_est"], float), np.asarray(t["motion_true"], float)
                dth = (e[2] - g[2] + math.pi) % (2 * math.pi) - math.pi
                out.append({"run": r.get("key"), "i": i, "status": t["raw_status"], "err": float(np.hypot(*(e[:2] - g[:2]))),
                            "err_theta": float(dth), "true_travel": float(g[0]), "est_travel": float(e[0]),
                            "spread": t.get("reference_spread"), "stages": t.get("stage_status", {})})
    return out


def kind(s: dict) -> str:
    """The step as the gait knows it: its status and, for an ok step, whether a recovery or the
    tail catch-up made it (the robot's own signals, no truth)."""
    st = s["status"]
    if st != "ok":
        return st
    stages = s["stages"]
    if "catch_up" in stages:
        return "ok (catch-up)"
    if "front_extend_retries" in stages:
        return "ok (after a retry)"
    return "ok"


def table(rows: list[dict]) -> str:
    lines = ["| status | steps | error median m | error p95 m | ≤ 0.1 m | heading error rms rad | heading p95 rad |",
             "|---|---|---|---|---|---|---|"]
    groups: dict = {}
    for s in rows:
        groups.setdefault(kind(s), []).append(s)
    order = ["ok", "ok (after a retry)", "ok (catch-up)", "slipped", "stalled", "anchor_failed"]
    for k in sorted(groups, key=lambda k: order.index(k) if k in order else 99):
        g = groups[k]
        e = np.array([s["err"] for s in g])
        th = np.abs(np.array([s["err_theta"] for s in g]))
        lines.append(f"| {k} | {len(g)} | {np.median(e):.3f} | {np.percentile(e, 95):.3f} | "
                     f"{np.mean(e <= LIMIT):.0%} | {np.sqrt(np.mean(th ** 2)):.3f} | {np.percentile(th, 95):.3f} |")
    ok = [s for s in rows if s["status"] == "ok"]
    if ok:
        frac = np.mean([s["err"] <= LIMIT for s in ok])
        lines += ["", f"Steps called `ok`: **{frac:.1%}** within {LIMIT:g} m of the true step (target ≥ 95 %), "
                      f"{len(ok)} of {len(rows)} recorded steps."]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("rows", nargs="+")
    ap.add_argument("--md", default=None)
    a = ap.parse_args(argv)
    md = table(steps(a.rows))
    print(md)
    if a.md:
        Path(a.md).write_text(md + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The odometer's systematic error per step class, from recorded Bullet explorations (a free
step's heading is biased +0.015…+0.025 rad; experiments/results/bullet_explore_table.md,
session 33, where subtracting it was measured and deleted).

    python -m experiments.odometry_bias RUN_DIR [RUN_DIR ...]

A step node's recorded motion is the GPAC motion from the previous step node's rest posture
(the odometer registers one rest posture per step; the in-place node between them carries no
motion), so its truth is the true GPAC motion between those two step nodes
(``truth_gpac_pose``, harness only). Per (direction, class): the number of steps and the
median, mean and robust σ (1.4826 × median |error − median|) of estimate − truth in x, y, θ.
Analysis only (it reads the truth); the brain never runs it.
"""
from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from mhmap.geometry.poses import relative, wrap_angle
from mhmap.io.experience import Experience


def step_errors(exp: Experience) -> list[tuple[str, str, np.ndarray]]:
    """(direction, class, estimate − truth) of every step node with recorded truth."""
    out, last = [], None
    for n in exp.nodes:
        if n.truth_gpac_pose is None:
            continue
        if n.action in ("f", "b") and last is not None:
            err = np.asarray(n.motion, float) - relative(last.truth_gpac_pose, n.truth_gpac_pose)
            err[2] = wrap_angle(err[2])
            out.append((n.action, str(n.extra.get("step_class", "?")), err))
        if n.action != "0" or last is None:
            last = n
    return out


def table(errors: list[tuple[str, str, np.ndarray]]) -> str:
    groups = defaultdict(list)
    for d, c, e in errors:
        groups[(d, c)].append(e)
    f = lambda v: " / ".join(f"{x:+.4f}" for x in v)
    lines = ["| move | class | steps | median x / y / θ | mean x / y / θ | robust σ x / y / θ |", "|---|---|---|---|---|---|"]
    for (d, c), es in sorted(groups.items(), key=lambda kv: (kv[0][0], -len(kv[1]))):
        a = np.array(es)
        med = np.median(a, axis=0)
        rob = 1.4826 * np.median(np.abs(a - med), axis=0)
        lines.append(f"| {d} | {c} | {len(a)} | {f(med)} | {f(a.mean(axis=0))} | {f(rob)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="run directories (or experience files) of Bullet explorations")
    a = ap.parse_args(argv)
    errs = []
    for r in a.runs:
        errs += step_errors(Experience.load(Path(r)))
    if not errs:
        raise SystemExit("odometry_bias: no step node with recorded truth in the given runs")
    print(table(errs))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

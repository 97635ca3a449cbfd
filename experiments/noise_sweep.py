"""Issue 15 "Noise": mapping and sensing against joint-angle noise and motion-noise scale.

    python -m experiments.noise_sweep map --out runs/noise [--mapper pf] [--seeds 0,1,2]
        [--worlds straight,...] [--conditions j0_m1,j0.01_m2,...]
    python -m experiments.noise_sweep sensing [--sigmas 0,0.005,0.01,0.02] [--seed 0]
    python -m experiments.noise_sweep figure --out runs/noise --fig experiments/results/noise.png

``map``: condition ``j{σ}_m{k}`` = joint-angle noise σ [rad] on every recorded joint angle and
the synthetic motion noise ``k × DEFAULT_MOTION_NOISE`` per gait step (``sim.synthetic``); each
(condition, world, seed) experience is made once (``--out``/exp) and mapped with the shipped
configuration (the heading terms of 8.6 follow the node's recorded motion σ; the variants
``follow`` — every term follows — and ``fixed`` — the constants — were measured worse and
deleted, their rows stay in experiments/results/noise.md).
Runs go through ``experiments.runner`` (finished rows reused); scored by ``sim.evaluate``.

``sensing``: the spatial-curve error under joint noise — every node of the explore route sensed
(``SpatialSensor``), its curves placed by the node's true pose, distance to the true centreline
(straight, curved and bend worlds) and false branches (more than two leaves where the pipe has
no junction) per joint σ.
"""
from __future__ import annotations

import argparse
import logging
import os
import re
from pathlib import Path

import numpy as np

from experiments.runner import PASS_CENTRELINE, PASS_COVERAGE, Task, _mean, passed, run_sweep

WORLDS = ["straight", "T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction",
          "L_left_junction", "60_left_junction"]
VARIANTS = ("heading",)
_COND = re.compile(r"^j(?P<j>[0-9.]+)_m(?P<m>[0-9.]+)$")


def parse_condition(cond: str) -> tuple[float, float]:
    """(joint σ [rad], motion-noise scale) of a condition name ``j{σ}_m{k}``."""
    m = _COND.match(cond)
    if not m:
        raise ValueError(f"condition {cond!r}: expected j<joint sigma>_m<motion scale>, e.g. j0.01_m2")
    return float(m["j"]), float(m["m"])


def experience(world, seed, cond, out: Path):
    from mhmap.io.experience import Experience
    from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticSource
    out.mkdir(parents=True, exist_ok=True)
    p = out / f"exp__{cond}__{Path(world).stem}__s{seed}.npz"
    if p.exists():
        return Experience.load(p)
    j, k = parse_condition(cond)
    exp = SyntheticSource(world, seed=seed, joint_noise=j, motion_noise=np.asarray(DEFAULT_MOTION_NOISE) * k).run("explore")
    tmp = p.with_name(f"{p.stem}.{os.getpid()}.tmp.npz")
    exp.save(tmp)
    os.replace(tmp, p)
    return exp


def map_task(task: Task, run_dir: Path) -> dict:
    from mhmap.config import MhmapConfig
    from mhmap.pipeline import MappingPipeline
    from sim.evaluate import evaluate
    logging.getLogger("mhmap").setLevel(logging.WARNING)
    cond, variant = task.condition.rsplit("__", 1)
    exp = experience(task.world, task.seed, cond, Path(task.params["out"]) / "exp")
    cfg = MhmapConfig()
    MappingPipeline(cfg, task.mapper, task.seed, command="noise_sweep").run(exp, run_dir, progress=False)
    r = evaluate(run_dir, task.world)
    r.pop("run", None)
    return r


def summary(rows) -> str:
    lines = ["| condition (joint σ, motion ×) | variant | runs | pass | topology right | mean coverage | centreline [m] | ATE [m] |",
             "|---|---|---|---|---|---|---|---|"]
    keys = sorted({r["condition"] for r in rows}, key=lambda c: (parse_condition(c.rsplit("__", 1)[0]), c))
    for c in keys:
        rs = [r for r in rows if r["condition"] == c]
        cond, var = c.rsplit("__", 1)
        j, k = parse_condition(cond)
        lines.append(f"| {j:g} rad, ×{k:g} | {var} | {len(rs)} | {sum(map(passed, rs))}/{len(rs)} | "
                     f"{sum(bool(r.get('topology_ok')) for r in rs)}/{len(rs)} | {_mean(rs, 'coverage'):.3f} | "
                     f"{_mean(rs, 'centreline_error'):.3f} | {_mean(rs, 'ate'):.3f} |")
    return "\n".join(lines)


def figure(rows, path) -> Path:
    """Pass rate and mean coverage against joint σ (motion ×1) and motion scale (joint σ 0),
    one line per variant; the combined noisy condition (0.01, ×2) as markers."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    by: dict = {}
    for r in rows:
        cond, var = r["condition"].rsplit("__", 1)
        by.setdefault((parse_condition(cond), var), []).append(r)
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.2), sharey=True)
    for ax, axis, label in ((axes[0], 0, "joint-angle noise σ [rad] (motion noise ×1)"),
                            (axes[1], 1, "motion-noise scale (joint σ 0)")):
        for var, ls in zip(VARIANTS, ("-", "--", ":")):
            pts = dict((jk, rs) for (jk, v), rs in by.items() if v == var and jk[1 - axis] == (1.0 if axis == 0 else 0.0))
            if pts and (0.0, 1.0) not in pts and ((0.0, 1.0), "follow") in by:
                pts[(0.0, 1.0)] = by[((0.0, 1.0), "heading")]   # nominal σ: every variant is the same map
            pts = sorted(pts.items())
            if not pts:
                continue
            xs = [jk[axis] for jk, _ in pts]
            ax.plot(xs, [np.mean([passed(r) for r in rs]) for _, rs in pts], "o" + ls, color="C0", label=f"pass rate ({var})")
            ax.plot(xs, [np.nan_to_num(_mean(rs, "coverage")) for _, rs in pts], "s" + ls, color="C1",
                    label=f"mean coverage ({var})")
        ax.axhline(PASS_COVERAGE, color="k", lw=0.6, ls=":")
        ax.set_xlabel(label)
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
    for var, mk in zip(VARIANTS, ("*", "x", "P")):
        rs = by.get(((0.01, 2.0), var))
        if rs:
            axes[1].plot([2.0], [np.mean([passed(r) for r in rs])], mk, color="C3", ms=10,
                         label=f"pass, joint 0.01 + motion ×2 ({var})")
            axes[1].plot([2.0], [_mean(rs, "coverage")], mk, color="C2", ms=10,
                         label=f"coverage, joint 0.01 + motion ×2 ({var})")
    axes[0].legend(fontsize=7, title="motion σ nominal: every variant is the same map", title_fontsize=7)
    axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    n = {len(rs) for rs in by.values()}
    fig.suptitle(f"pf mapper, built-in worlds; runs per point: {sorted(n)} (pass: topology, coverage ≥ {PASS_COVERAGE}, "
                 f"centreline ≤ {PASS_CENTRELINE} m)", fontsize=9)
    from experiments.runner import save_figure
    return save_figure(fig, path)


def sensing(sigmas, seed: int, worlds) -> list[dict]:
    """Spatial-curve error per joint σ (see the module docstring)."""
    from mhmap.geometry.poses import transform_points
    from mhmap.sensing import SpatialSensor
    from sim.synthetic import SyntheticSource
    from sim.truth import truth_of
    from sim.worlds import load_world
    from sim.worlds.builder import curved_pipe
    sensor = SpatialSensor()
    out = []
    for name in worlds:
        w = curved_pipe(seed=int(name.split("_")[1])) if name.startswith("curved_") else load_world(name)
        tr = truth_of(w)
        for s in sigmas:
            exp = SyntheticSource(w, seed=seed, joint_noise=s).run("explore")
            d, p95, false_br, empty, ncurves = [], [], 0, 0, []
            for rec in exp.nodes:
                sn = sensor.process(rec)
                curves = [transform_points(rec.truth_body_pose, c.points) for c in sn.curves]
                if not curves:
                    empty += 1
                    continue
                dd = np.concatenate([tr.distance_to_centreline(c) for c in curves])
                d.append(float(dd.mean()))
                p95.append(float(np.percentile(dd, 95)))
                ncurves.append(len(curves))
                false_br += (sn.n_leaves > 2) and not len(tr.junctions)
            out.append(dict(world=name, sigma=s, nodes=len(exp.nodes), mean_d=float(np.mean(d)), p95_d=float(np.mean(p95)),
                            max_d=float(np.max(d)), false_branch=int(false_br), empty=empty,
                            mean_curves=float(np.mean(ncurves))))
            r = out[-1]
            print(f"{name:18s} σ={s:<6g} nodes {r['nodes']:3d}  mean d {r['mean_d']:.3f}  p95 {r['p95_d']:.3f}  "
                  f"worst node {r['max_d']:.3f}  false branches {r['false_branch']}  no curve {r['empty']}  "
                  f"curves/node {r['mean_curves']:.2f}", flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("map")
    m.add_argument("--out", default="runs/noise")
    m.add_argument("--mapper", default="pf")
    m.add_argument("--seeds", default="0,1,2")
    m.add_argument("--worlds", default=",".join(WORLDS))
    m.add_argument("--conditions", default="j0_m1,j0.01_m2")
    m.add_argument("--variants", default="heading")
    m.add_argument("--n-jobs", type=int, default=1)
    s = sub.add_parser("sensing")
    s.add_argument("--sigmas", default="0,0.005,0.01,0.02")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--worlds", default="straight,curved_0,L_left_junction,T_side_junction")
    f = sub.add_parser("figure")
    f.add_argument("--out", default="runs/noise")
    f.add_argument("--fig", default="experiments/results/noise.png")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if a.cmd == "sensing":
        sensing([float(v) for v in a.sigmas.split(",")], a.seed, a.worlds.split(","))
        return 0
    from experiments.runner import read_rows
    if a.cmd == "figure":
        rows = list(read_rows(Path(a.out) / "results.jsonl").values())
        print(figure(rows, a.fig))
        print(summary(rows))
        return 0
    variants = a.variants.split(",")
    for v in variants:
        if v not in VARIANTS:
            ap.error(f"unknown variant {v!r}; expected {VARIANTS}")
    conds = a.conditions.split(",")
    for c in conds:
        try:
            parse_condition(c)
        except ValueError as exc:
            ap.error(str(exc))
    out = Path(a.out)
    params = {"out": str(out)}
    tasks = [Task(w, int(seed), f"{c}__{v}", a.mapper, cls="builtin", params=params)
             for c in conds for seed in a.seeds.split(",") for w in a.worlds.split(",") for v in variants]
    rows = run_sweep(tasks, map_task, out / "results.jsonl", a.n_jobs, "loky", None)
    (out / "table.md").write_text(summary(rows) + "\n")
    print(summary(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Map-accuracy diagnostics and quick subsets (the study in experiments/results/map_accuracy.md).

    python -m experiments.map_accuracy subset OUT [--filter key=json ...] [--kinds explore synth]
        [--runs straight:0,1,2,3,4 Y_junction:0,1,2,3,4] [--n-jobs 2]
    python -m experiments.map_accuracy errors RUN_DIR           # per-node est − true pose
    python -m experiments.map_accuracy bow RUN_DIR [--nodes 20 26]  # sensed curve placed at the true pose
    python -m experiments.map_accuracy truemap RUN_DIR K        # skeleton of nodes < K at their true poses,
                                                                # and node K's fits started at the truth

``subset`` explores (kinematic body, pf mapper, 400 moves) and / or synthesizes the given
(world, seed) runs with ``FilterConfig`` / ``LocalizeConfig`` overrides (``--filter
n_particles=40``, ``--filter L.motion_gate_theta=0.12``), scores them with ``sim.evaluate`` and
prints the pass count and mean coverage per kind. The other commands read a run directory
(``experience.npz``, ``trajectory.csv``); they use the harness truth and are analysis only.
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np


def _cfg(specs):
    """``key=value`` overrides of the filter section, ``L.key=value`` of mapping.localize."""
    from mhmap.config import MhmapConfig
    from mhmap.config_io import apply_set
    c = MhmapConfig()
    for kv in specs or []:
        k, v = kv.split("=", 1)
        c = apply_set(c, f"mapping.localize.{k[2:]}={v}" if k.startswith("L.") else f"filter.{k}={v}")
    return c


def one(out, specs, kind, world, seed) -> dict:
    from sim.evaluate import evaluate
    d = Path(out) / f"{kind}_{world}_s{seed}"
    t0 = time.time()
    cfg = _cfg(specs)
    extra = {}
    if kind == "explore":
        from sim.exploration import explore_world
        s = explore_world(world, seed, d, body="kinematic", mapper="pf", cfg=cfg, progress=False, max_steps=400)
        extra = {"exit": s["exit_reason"], "moves": s["moves"]}
    else:
        from sim.synth_job import synth
        synth(world, seed, d, mapper="pf", cfg=cfg, progress=False)
    ev = evaluate(d, world)
    ok = bool(ev["topology_ok"]) and ev["coverage"] >= 0.9 and ev["centreline_error"] <= 0.1
    return dict(kind=kind, world=world, seed=seed, topo=ev["topology_ok"], cov=ev["coverage"], cl=ev["centreline_error"],
                ate=ev.get("ate"), ok=ok, t=round(time.time() - t0), **extra)


def subset(a) -> None:
    from joblib import Parallel, delayed
    tasks = [(k, w, int(s)) for r in a.runs for w, ss in [r.split(":")] for s in ss.split(",") for k in a.kinds]
    Path(a.out).mkdir(parents=True, exist_ok=True)
    rows = Parallel(n_jobs=a.n_jobs)(delayed(one)(a.out, a.filter, *t) for t in tasks)
    with open(Path(a.out) / "rows.jsonl", "w") as fh:
        for r in rows:
            fh.write(json.dumps(r) + "\n")
            print(r)
    for k in a.kinds:
        rr = [r for r in rows if r["kind"] == k]
        print(k, "pass", sum(r["ok"] for r in rr), "/", len(rr), "coverage", round(float(np.mean([r["cov"] for r in rr])), 3))


def errors(a) -> None:
    for r in csv.DictReader(open(Path(a.run) / "trajectory.csv")):
        e = np.array([float(r[f"est_{c}"]) for c in ("x", "y", "theta")])
        t = np.array([float(r[f"true_{c}"]) for c in ("x", "y", "theta")])
        print(r["node"], r["action"], r["sweep"], "true", np.round(t, 3), "est-true", np.round(e - t, 3))


def _nodes(run):
    from mhmap.config import MhmapConfig
    from mhmap.io.experience import Experience
    from mhmap.mapping.node_geometry import node_geometry
    from mhmap.sensing.pipeline import SpatialSensor
    cfg = MhmapConfig()
    sensor = SpatialSensor(cfg)
    exp = Experience.load(run)
    return cfg, [(rec, node_geometry(rec, sensor.process(rec), cfg.robot, cfg.gpac)) for rec in exp.nodes]


def bow(a) -> None:
    """The sensed curve at the node's true pose: its lateral offset [mm] against the distance
    from the GPAC origin (for a pipe along the world x axis at y = 0, e.g. ``straight``)."""
    from mhmap.geometry.poses import transform_points
    cfg, nodes = _nodes(a.run)
    for rec, ng in nodes[a.nodes[0]:a.nodes[1]]:
        w = transform_points(rec.truth_gpac_pose, np.asarray(ng.curve))
        d = np.hypot(*(w - rec.truth_gpac_pose[:2]).T)
        i = np.argsort(d)[::6]
        print(rec.node, rec.sweep, [(round(float(d[j]), 1), round(float(w[j, 1]) * 1000)) for j in i])


def truemap(a) -> None:
    """Skeleton of nodes < K at their true poses (lateral offset of its splices from y = 0) and
    node K's motion / contained fits started at its true pose."""
    from mhmap.mapping.localize import contained_fit, motion_fit
    from mhmap.mapping.skeleton_map import SkeletonMap
    cfg, nodes = _nodes(a.run)
    m = SkeletonMap(cfg.mapping.divergence, cfg.mapping.icp, cfg.mapping.skeleton_map)
    for rec, ng in nodes[:a.k]:
        m.add_pose(rec.node, rec.truth_gpac_pose, ng.curve, ng.hull)
    for sp in m.global_splices():
        sp = np.asarray(sp)
        print("splice", np.round(sp[::10], 3).tolist())
    rec, ng = nodes[a.k]
    for fn in (contained_fit, motion_fit):
        b = fn(ng.curve, rec.truth_gpac_pose, m.global_splices(), cfg, cfg.mapping.localize)
        print(fn.__name__, None if b is None else np.round(np.asarray(b.pose) - rec.truth_gpac_pose, 4))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("subset")
    s.add_argument("out")
    s.add_argument("--filter", nargs="*", default=[])
    s.add_argument("--kinds", nargs="*", default=["explore", "synth"])
    s.add_argument("--runs", nargs="*", default=["straight:0,1,2,3,4", "Y_junction:0,1,2,3,4"])
    s.add_argument("--n-jobs", type=int, default=2)
    e = sub.add_parser("errors")
    e.add_argument("run")
    b = sub.add_parser("bow")
    b.add_argument("run")
    b.add_argument("--nodes", nargs=2, type=int, default=[20, 26])
    t = sub.add_parser("truemap")
    t.add_argument("run")
    t.add_argument("k", type=int)
    a = ap.parse_args(argv)
    {"subset": subset, "errors": errors, "bow": bow, "truemap": truemap}[a.cmd](a)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

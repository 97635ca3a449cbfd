"""The fits' own error: each node fitted onto a map of the earlier nodes placed at their TRUE poses.

    python -m experiments.fit_error RUN_DIR [RUN_DIR ...] [--set SECTION.KEY=VALUE ...] [--rows OUT.jsonl]
    python -m experiments.fit_error RUN_DIR --plot NODE --out PNG

``--plot`` draws one node's fit: the true-pose map's splices near it, the last member curves,
and the node's curve at its true pose, at the motion fit and at the prediction (the picture that
showed the hooked skeleton tip, generalize.md session 27).

For every node of a recorded experience (``experience.npz`` with the harness truth) that moves
(not the in-place second sweep of a rest posture), the nodes before it are added to one skeleton
map at their true GPAC poses; the node is then fitted on that map's local splices as the pf
mapper fits it (:func:`mhmap.mapping.localize.motion_fit` from the previous true pose ⊕ the
recorded motion, with the node's own σ-scaled gates), and, where its curve is contained in the
map, by the 8.10 relocalization (:func:`mhmap.mapping.localize.contained_fit`) started at the
truth. The printed heading errors (fit − truth) are the mapper's own, free of drift: with a
perfect map behind it, a fit that is right gives 0. The odometry's heading error of the same
steps is printed beside them. Analysis only (it reads the truth); the brain never runs it.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mhmap.geometry.poses import wrap_angle


def fit_errors(run, cfg, radius: float = 4.0, plot: tuple | None = None) -> list[dict]:
    """One row per moving node of ``run`` (a run directory or an
    :class:`~mhmap.io.experience.Experience`): odometry heading error, the motion fit's and the
    relocalization's heading and lateral error against the truth. ``plot`` (node, png path):
    stop at that node and draw its fit (:func:`_plot_fit`)."""
    from mhmap.geometry.poses import compose, relative
    from mhmap.io.experience import Experience
    from mhmap.mapping.localize import contained_fit, motion_fit
    from mhmap.mapping.motion_noise import node_params
    from mhmap.mapping.node_geometry import node_geometry
    from mhmap.mapping.skeleton import SkeletonError
    from mhmap.mapping.skeleton_map import SkeletonMap
    from mhmap.sensing.pipeline import SpatialSensor
    sensor = SpatialSensor(cfg)
    exp = run if hasattr(run, "nodes") else Experience.load(run)
    m = SkeletonMap(cfg.mapping.divergence, cfg.mapping.icp, cfg.mapping.skeleton_map)
    rows, prev = [], None
    for rec in exp.nodes:
        if rec.truth_gpac_pose is None:
            raise SystemExit(f"{run}: node {rec.node} has no truth pose (a recorded robot run?)")
        ng = node_geometry(rec, sensor.process(rec), cfg.robot, cfg.gpac)
        true = np.asarray(rec.truth_gpac_pose, float)
        if prev is not None and rec.action != "0":
            pred = compose(prev, rec.motion)
            lp = node_params(rec, cfg, cfg.mapping.localize)
            try:
                splices = m.local_splices(prev, radius, cfg.mapping.localize.dedupe_dist)
            except SkeletonError:
                splices = []
            row = dict(node=int(rec.node), action=rec.action, sweep=rec.sweep, odometry=wrap_angle(float(pred[2] - true[2])))
            fits = {}
            for name, fn, start in (("motion", motion_fit, pred), ("contained", contained_fit, true)):
                b = fits[name] = fn(ng.curve, start, splices, cfg, lp) if splices else None
                row[name] = None if b is None else wrap_angle(float(b.pose[2] - true[2]))
                row[name + "_lateral"] = None if b is None else float(relative(true, b.pose)[1])
                row[name + "_kind"] = None if b is None else b.kind
            rows.append(row)
            if plot is not None and int(rec.node) == plot[0]:
                _plot_fit(plot[1], m, splices, ng.curve, true, pred, fits["motion"])
                return rows
        res = m.add_pose(rec.node, true, ng.curve, ng.hull, regenerate=False)
        m.regenerate(res["skeletons"])
        m.merge_skeletons()
        prev = true
    return rows


def _plot_fit(out, m, splices, curve, true, pred, fit) -> None:
    """The picture of one node's fit on the true-pose map ``m`` (see the module doc)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mhmap.geometry.poses import transform_points
    fig, ax = plt.subplots(figsize=(12, 6))
    for i, s in enumerate(splices):
        ax.plot(*np.asarray(s).T, "-", color="0.6", lw=3, label="the map's splices near the node" if i == 0 else None)
    for k in m.node_ids[-6:]:
        ax.plot(*m.world_curve(k).T, "-", color="y", lw=0.7)
    ax.plot(*transform_points(true, curve).T, "g-", label="curve at the true pose")
    ax.plot(*transform_points(pred, curve).T, "b:", label="at the prediction")
    if fit is not None:
        ax.plot(*transform_points(fit.pose, curve).T, "r-",
                label=f"at the motion fit ({fit.kind}, heading error {wrap_angle(float(fit.pose[2] - true[2])):+.4f} rad)")
    ax.legend(fontsize=8)
    ax.grid(True)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def summary(rows: list[dict]) -> dict:
    """Heading error sd and mean [rad] of the odometry, the motion fits (by the fit's kind) and
    the relocalizations, over the rows where each exists."""
    out = {"nodes": len(rows), "odometry": _stats([r["odometry"] for r in rows])}
    for kind in ("extending", "contained"):
        out[f"motion_{kind}"] = _stats([r["motion"] for r in rows if r["motion_kind"] == kind])
    out["relocalized"] = _stats([r["contained"] for r in rows if r["contained"] is not None])
    out["motion_refused"] = sum(r["motion"] is None for r in rows)
    return out


def _stats(v) -> dict:
    v = np.asarray([x for x in v if x is not None], float)
    if not len(v):
        return {"n": 0}
    return {"n": int(len(v)), "sd": round(float(v.std()), 4), "mean": round(float(v.mean()), 4)}


def main(argv=None) -> int:
    from mhmap.config import MhmapConfig
    from mhmap.config_io import apply_sets
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--rows", help="append every node's row (with its run) to this JSON-lines file")
    ap.add_argument("--plot", type=int, metavar="NODE", help="draw this node's fit (one run) into --out")
    ap.add_argument("--out", help="the PNG of --plot")
    a = ap.parse_args(argv)
    if a.plot is not None and (len(a.runs) != 1 or not a.out):
        ap.error("--plot NODE takes one RUN_DIR and --out PNG")
    cfg = apply_sets(MhmapConfig(), a.set)
    for run in a.runs:
        rows = fit_errors(run, cfg, plot=None if a.plot is None else (a.plot, a.out))
        print(Path(run).name, json.dumps(summary(rows)))
        if a.rows:
            with open(a.rows, "a") as fh:
                for r in rows:
                    fh.write(json.dumps(dict(r, run=str(run))) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

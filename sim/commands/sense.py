"""``mhmap sense``: sweep along a route and write the spatial curves (chapter 2).

This command measures *sensing*, not mapping: every node's curves are placed in the world frame
by the node's **true** pose. Writes ``curves.json``
``{"nodes": [{"node": k, "sweep": "front"|"back", "leaves": n, "curves": [[[x, y], ...], ...]}]}``
(plus ``status``, ``features`` and the true pose per node, and a ``meta`` block), the
experience itself (``experience.npz``) and, unless ``--no-pictures``, one PNG per node
(``pictures/node_XXXX.png``: posture image, alpha hull, medial axis and curves in the node frame;
the curves over the true walls in the world frame).
"""
from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np

from mhmap.geometry.poses import transform_points
from mhmap.sensing import SpatialSensor

log = logging.getLogger(__name__)


def _experience(args):
    from mhmap.cli import UserError
    source = getattr(args, "source", "synthetic") or "synthetic"
    if source == "bullet":
        try:
            import sim.bullet_probe  # noqa: F401
            from sim import control_stack  # noqa: F401  (the locomotion issue's sweeps)
        except ImportError:
            raise UserError("bullet source not available yet") from None
        raise UserError("bullet source not available yet")
    if source != "synthetic":
        raise UserError(f"unknown source {source!r} (synthetic, bullet)")
    from sim.synthetic import SyntheticSource
    from sim.worlds import load_world
    world = load_world(args.world)
    return world, SyntheticSource(world, seed=int(args.seed)).run("explore")


def node_entry(rec, sensed) -> dict:
    pose = np.asarray(rec.truth_body_pose, float)
    curves = [np.round(transform_points(pose, c.points), 4).tolist() for c in sensed.curves]
    feats = [{"kind": f.kind, "xy": np.round(transform_points(pose, f.xy[None])[0], 4).tolist(),
              "confidence": round(f.confidence, 3), "score": round(f.score, 3)} for f in sensed.features]
    return {"node": int(rec.node), "sweep": rec.sweep, "leaves": int(sensed.n_leaves), "status": sensed.status,
            "true_pose": np.round(pose, 5).tolist(), "curves": curves, "features": feats}


def draw_node(path, world, rec, sensed) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = sensed.grid
    pose = np.asarray(rec.truth_body_pose, float)
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 5.5))
    ys, xs = np.nonzero(sensed.hull_image)
    if len(xs):
        pad = 8
        x0, x1, y0, y1 = xs.min() - pad, xs.max() + pad, ys.min() - pad, ys.max() + pad
    else:
        x0 = y0 = grid.centre - 20
        x1 = y1 = grid.centre + 20
    sub = sensed.hull_image[y0:y1 + 1, x0:x1 + 1].astype(float) * 0.35 + sensed.posture.image[y0:y1 + 1, x0:x1 + 1] * 0.65
    ext = [(x0 - grid.centre - 0.5) * grid.cell, (x1 - grid.centre + 0.5) * grid.cell,
           (y0 - grid.centre - 0.5) * grid.cell, (y1 - grid.centre + 0.5) * grid.cell]
    a.imshow(sub, origin="lower", extent=ext, cmap="Greys", vmin=0, vmax=1.2, interpolation="nearest")
    from mhmap.sensing.hull import polygons_of
    for poly in polygons_of(sensed.hull):
        hx, hy = poly.exterior.xy
        a.plot(hx, hy, "-", color="tab:blue", lw=1, label="alpha hull")
    if sensed.axis is not None and sensed.axis.tree.number_of_nodes():
        tp = sensed.axis.tree_points()
        a.plot(tp[:, 0], tp[:, 1], ".", color="tab:orange", ms=2, label="medial axis")
        lp = sensed.axis.leaf_points()
        a.plot(lp[:, 0], lp[:, 1], "o", color="tab:red", ms=5, label="leaves")
    for i, c in enumerate(sensed.curves):
        a.plot(c.points[:, 0], c.points[:, 1], "-", lw=1.5, color=f"C{2 + i % 6}")
        b.plot(*transform_points(pose, c.points).T, "-", lw=1.5, color=f"C{2 + i % 6}")
    for f in sensed.features:
        mk = {"bloom": "*", "arch": "^", "bend": "s"}[f.kind]
        a.plot(*f.xy, mk, color="magenta", ms=12, label=f"{f.kind} {f.confidence:.2f}")
        b.plot(*transform_points(pose, f.xy[None])[0], mk, color="magenta", ms=12)
    a.set_aspect("equal")
    h, lab = a.get_legend_handles_labels()
    uniq = dict(zip(lab, h))
    a.legend(uniq.values(), uniq.keys(), fontsize=7, loc="upper right")
    a.set_title(f"node {rec.node} ({rec.sweep} sweep, {len(rec.snapshots)} snapshots): {sensed.n_leaves} leaves, "
                f"{len(sensed.curves)} curves, {sensed.status}", fontsize=9)
    for w in world.walls:
        w = np.asarray(w)
        b.plot(w[:, 0], w[:, 1], "k-", lw=1)
    free = transform_points(pose, sensed.posture.free_points())
    b.plot(free[:, 0], free[:, 1], ",", color="0.5")
    b.plot(*pose[:2], "k+", ms=10)
    b.set_aspect("equal")
    b.set_title(f"{world.name}: curves placed by the true pose", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run(args) -> int:
    t0 = time.perf_counter()
    world, exp = _experience(args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sensor = SpatialSensor()
    pictures = not getattr(args, "no_pictures", False)
    if pictures:
        (out / "pictures").mkdir(exist_ok=True)
    entries = []
    t_sense = 0.0
    for rec in exp.nodes:
        ts = time.perf_counter()
        sensed = sensor.process(rec)
        t_sense += time.perf_counter() - ts
        entries.append(node_entry(rec, sensed))
        if pictures:
            draw_node(out / "pictures" / f"node_{rec.node:04d}.png", world, rec, sensed)
    exp.save(out / "experience.npz")
    meta = dict(exp.meta, sensing_seconds=round(t_sense, 3), seconds=round(time.perf_counter() - t0, 3))
    (out / "curves.json").write_text(json.dumps({"meta": meta, "nodes": entries}))
    n_branch = sum(e["leaves"] > 2 for e in entries)
    print(f"{world.name}: {len(entries)} nodes sensed ({n_branch} branched) in {t_sense:.1f} s -> {out / 'curves.json'}")
    return 0

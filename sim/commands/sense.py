"""``mhmap sense``: sweep along a route and write the spatial curves (chapter 2).

This command measures *sensing*, not mapping: every node's curves are placed in the world frame
by the node's **true** pose. Writes ``curves.json``
``{"nodes": [{"node": k, "sweep": "front"|"back", "leaves": n, "curves": [[[x, y], ...], ...]}]}``
(plus ``status``, ``features`` and the true pose per node, and a ``meta`` block), the
experience itself (``experience.npz``) and, unless ``--no-pictures``, one PNG per node
(``pictures/node_XXXX.png``: posture image, alpha hull, medial axis and curves in the node frame;
the curves over the true walls in the world frame).

Sources: ``synthetic`` (default; :mod:`sim.synthetic`, the explore route) or ``bullet``
(:mod:`sim.bullet_source`: the initial anchor then ``args.steps`` (default 3) forward concertina
steps in Bullet, a front and a back sweep at every rest posture). Bullet nodes also carry, in
curves.json, ``snapshot_pose_error``: the brain's snapshot poses against the true ones.
"""
from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np

from mhmap.geometry.poses import transform_points
from mhmap.sensing import SpatialSensor
from sim.bullet_source import snapshot_pose_error

log = logging.getLogger(__name__)


DEFAULT_BULLET_STEPS = 3


def _experience(args):
    from mhmap.errors import UserError
    from sim.worlds import load_world
    source = getattr(args, "source", "synthetic") or "synthetic"
    if source not in ("synthetic", "bullet"):
        raise UserError(f"unknown source {source!r} (synthetic, bullet)")
    world = load_world(args.world)
    if source == "bullet":
        steps = getattr(args, "steps", None)
        steps = DEFAULT_BULLET_STEPS if steps is None else int(steps)
        if steps < 0:
            raise UserError(f"--steps must be >= 0, got {steps}")
        try:
            from sim.bullet_source import BulletSource
        except ImportError as exc:
            raise UserError(f"bullet source not available: {exc}") from None
        log.info("bullet source: %d gait steps with front/back sweeps in %s", steps, world.name)
        return world, BulletSource(world, seed=int(args.seed)).run(steps)
    from sim.synthetic import SyntheticSource
    return world, SyntheticSource(world, seed=int(args.seed)).run("explore")


def node_entry(rec, sensed) -> dict:
    if rec.truth_body_pose is None:
        raise ValueError(f"node {rec.node}: no true body pose (this command places curves by the truth)")
    pose = np.asarray(rec.truth_body_pose, float)
    curves = [np.round(transform_points(pose, c.points), 4).tolist() for c in sensed.curves]
    feats = [{"kind": f.kind, "xy": np.round(transform_points(pose, f.xy[None])[0], 4).tolist(),
              "confidence": round(f.confidence, 3), "score": round(f.score, 3)} for f in sensed.features]
    entry = {"node": int(rec.node), "sweep": rec.sweep, "leaves": int(sensed.n_leaves), "status": sensed.status,
             "true_pose": np.round(pose, 5).tolist(), "curves": curves, "features": feats}
    err = snapshot_pose_error(rec)
    if err is not None:                     # Bullet records: brain's snapshot poses vs the truth
        entry["snapshot_pose_error"] = {k: round(v, 4) for k, v in err.items()}
    return entry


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
    if len(free):                       # zoom on this node's swept region (long pipes squash otherwise)
        pad = max(0.5, 1.5 * float(getattr(world, "pipe_width", 0.4)))
        b.set_xlim(free[:, 0].min() - pad, free[:, 0].max() + pad)
        b.set_ylim(free[:, 1].min() - pad, free[:, 1].max() + pad)
    b.set_aspect("equal")
    b.set_title(f"{world.name}: curves placed by the true pose", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run(args) -> int:
    t0 = time.perf_counter()
    world, exp = _experience(args)
    res = sense_experience(world, exp, args.out, pictures=not getattr(args, "no_pictures", False), t0=t0)
    src = exp.meta.get("source", "synthetic")
    print(f"{world.name} ({src}): {res['nodes']} nodes sensed ({res['branched']} branched) in "
          f"{res['sensing_seconds']:.1f} s -> {res['path']}")
    return 0


def sense_experience(world, exp, out, pictures: bool = True, sensor: SpatialSensor | None = None, t0=None) -> dict:
    """Sense every node of ``exp`` and write ``out``/curves.json, experience.npz and the pictures."""
    t0 = time.perf_counter() if t0 is None else t0
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sensor = SpatialSensor() if sensor is None else sensor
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
    path = out / "curves.json"
    path.write_text(json.dumps({"meta": meta, "nodes": entries}))
    return {"path": path, "nodes": len(entries), "branched": sum(e["leaves"] > 2 for e in entries),
            "sensing_seconds": t_sense, "entries": entries}

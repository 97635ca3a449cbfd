"""Sensing metrics on Bullet sweeps (issue 4, last "must show"): ``python -m experiments.sensing_bullet``.

Runs :class:`sim.bullet_source.BulletSource` (the initial anchor then ``--steps`` forward concertina
steps, a front and a back sweep at every rest posture) in ``--world`` — or loads a recorded
``--experience`` — senses every node with ``SpatialSensor`` and places its curves in the world by
the node's true pose, as ``mhmap sense`` does. Printed per node and as a summary, with the same
definitions as :mod:`experiments.sensing_metrics` (synthetic):

* ``d mean`` / ``d p95``: distance of the spatial-curve points to the true centreline [m];
* ``span``: extent of the curves along the centreline over the extent of the posture image;
* ``d swept``: mean distance of the curve points that lie along the *swept* stretch (centreline
  extent of the cells the sweep added beyond the rest body) — the part of the curve the sweep
  actually measured, the rest being the anchored body's own gross posture;
* ``swept len``: that stretch's length [m] (measured on the image placed by the true snapshot
  poses, so that pose errors do not count as sweep); ``reach``: the largest distance of a swept cell from
  the centreline (W/2 − ½·segment width means the body touched the wall);
* ``d anchor`` / ``err anch``: ``d mean`` and the pose error when the snapshot poses come from
  :func:`anchor_aligned_poses` (joint angles only: the anchored half laid onto the rest posture);
* ``pose err``: the brain's snapshot poses (reference-pose body estimates) against the true
  ones, max position error [m]; ``d true-pose``: ``d mean`` when the same snapshots are placed by
  the true snapshot poses instead (isolates the pose-estimate error from the sweep geometry).

With ``--out DIR`` the pictures and curves.json of ``mhmap sense`` are written too.
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

from mhmap.geometry.poses import transform_points
from mhmap.io.experience import Experience
from mhmap.sensing import SpatialSensor, posture_image
from sim.bullet_source import BulletSource, snapshot_pose_error, true_snapshot_poses
from sim.truth import truth_of
from sim.worlds import load_world


def centreline_arc(truth):
    """Arc length along the (single or nearest) centreline polyline of world points."""
    from scipy.spatial import cKDTree
    polys = truth.centreline
    arcs = [np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]) for p in polys]
    offs = np.concatenate([[0.0], np.cumsum([a[-1] + 1000.0 for a in arcs])])[:-1]   # polylines kept apart
    pts = np.vstack(polys)
    arc = np.concatenate([a + o for a, o in zip(arcs, offs)])
    tree = cKDTree(pts)
    return lambda q: arc[tree.query(np.asarray(q, float).reshape(-1, 2))[1]]


def swept_points(rec, sensed, robot) -> np.ndarray:
    """Node-frame centres of the free cells the sweep added beyond the rest posture's body (dilated by 2 cells)."""
    import cv2
    rest = posture_image(rec.rest_phi[None], np.zeros((1, 3)), robot)
    # two cells of tolerance around the rest body: a cm of drift must not count as sweep
    foot = cv2.dilate(rest.image, np.ones((5, 5), np.uint8))
    extra = sensed.posture.image & (1 - foot)
    iy, ix = np.nonzero(extra)
    return sensed.grid.to_point(np.column_stack([ix, iy]))


def node_metrics(rec, sensed, truth, arc, robot) -> dict:
    pose = np.asarray(rec.truth_body_pose, float)
    m = {"node": rec.node, "sweep": rec.sweep, "status": sensed.status, "leaves": sensed.n_leaves,
         "snaps": len(rec.snapshots)}
    free = transform_points(pose, sensed.posture.free_points())
    sw = swept_points(rec, sensed, robot)
    sw = transform_points(pose, sw) if len(sw) else np.zeros((0, 2))
    m["swept_cells"] = len(sw)
    if len(sw):
        a = arc(sw)
        m["swept_len"] = float(a.max() - a.min())
        m["reach"] = float(truth.distance_to_centreline(sw).max())
        lo, hi = a.min(), a.max()
    else:
        m["swept_len"], m["reach"], lo, hi = 0.0, 0.0, np.inf, -np.inf
    curves = [transform_points(pose, c.points) for c in sensed.curves]
    if curves:
        pts = np.vstack(curves)
        d = truth.distance_to_centreline(pts)
        m["d_mean"], m["d_p95"] = float(d.mean()), float(np.percentile(d, 95))
        sf, sc = arc(free), arc(pts)
        m["span"] = float(min((sc.max() - sc.min()) / max(sf.max() - sf.min(), 1e-9), 1.0))
        inside = (sc >= lo) & (sc <= hi)
        m["d_swept"] = float(d[inside].mean()) if inside.any() else np.nan
    else:
        m.update(d_mean=np.nan, d_p95=np.nan, span=0.0, d_swept=np.nan)
    err = snapshot_pose_error(rec)
    m["pose_err"] = err["pos_max"] if err else np.nan
    m["pose_err_theta"] = err["theta_max"] if err else np.nan
    return m


def anchor_aligned_poses(rec, robot) -> np.ndarray:
    """Snapshot poses from joint angles only, by the idea of reference stabilization (2.5.2) but
    against the rest posture: the anchored half holds still during a sweep, so snapshot s's
    body-frame pose in the node frame is the rigid transform (least squares, Kabsch) that lays
    its anchored half's joint points onto those of the rest posture at the identity."""
    from mhmap.geometry.kinematics import joint_points
    from mhmap.geometry.poses import rigid_fit
    from mhmap.sensing.posture_image import anchored_segments
    sel = anchored_segments(rec.sweep, robot)
    ref = joint_points(rec.rest_phi, robot.seg_length, root=robot.body_index)[sel]
    return np.array([rigid_fit(joint_points(p, robot.seg_length, root=robot.body_index)[sel], ref) for p in rec.snapshots])


def true_pose_record(rec):
    """The same record with its snapshots placed by the true snapshot poses (or None)."""
    tru = true_snapshot_poses(rec)
    if tru is None or len(tru) != len(rec.snapshots):
        return None
    return replace(rec, snapshot_poses=tru)


def evaluate(world, exp, sensor=None) -> list[dict]:
    sensor = SpatialSensor() if sensor is None else sensor
    truth = truth_of(world)
    arc = centreline_arc(truth)
    rows = []
    for rec in exp.nodes:
        sn = sensor.process(rec)
        robot = sensor.robot
        m = node_metrics(rec, sn, truth, arc, robot)
        arec = replace(rec, snapshot_poses=anchor_aligned_poses(rec, robot))
        am = node_metrics(arec, sensor.process(arec), truth, arc, robot)
        m["d_anchor"], m["span_anchor"], m["pose_err_anchor"] = am["d_mean"], am["span"], am["pose_err"]
        trec = true_pose_record(rec)
        if trec is not None:
            tm = node_metrics(trec, sensor.process(trec), truth, arc, robot)
            m["d_true_pose"], m["span_true_pose"] = tm["d_mean"], tm["span"]
            # the sweep's physical extent: from the image placed by the true snapshot poses
            m["swept_len"], m["reach"], m["swept_cells"] = tm["swept_len"], tm["reach"], tm["swept_cells"]
        else:
            m["d_true_pose"] = m["span_true_pose"] = np.nan
        m["sweep_status"] = rec.extra.get("sweep_status", "")
        m["step_status"] = rec.extra.get("step_status", "")
        rows.append(m)
    return rows


def print_rows(name, rows) -> None:
    print(f"== {name}: spatial curves of Bullet sweeps against the true centreline")
    print(f"{'node':>4s} {'sweep':5s} {'step':8s} {'snaps':>5s} {'leaves':>6s} {'d mean':>7s} {'d p95':>6s} {'d swept':>7s} "
          f"{'span':>5s} {'swept len':>9s} {'reach':>5s} {'pose err':>8s} {'d anchor':>8s} {'err anch':>8s} {'d true-pose':>11s}")
    for m in rows:
        print(f"{m['node']:4d} {m['sweep']:5s} {m['step_status']:8s} {m['snaps']:5d} {m['leaves']:6d} {m['d_mean']:7.3f} "
              f"{m['d_p95']:6.3f} {m['d_swept']:7.3f} {100 * m['span']:4.0f}% {m['swept_len']:9.2f} {m['reach']:5.2f} "
              f"{m['pose_err']:8.3f} {m['d_anchor']:8.3f} {m['pose_err_anchor']:8.3f} {m['d_true_pose']:11.3f}")
    f = lambda k: np.nanmean([m[k] for m in rows])
    print(f"mean over {len(rows)} nodes: d {f('d_mean'):.3f} m (swept stretch {f('d_swept'):.3f} m; anchored-half "
          f"poses {f('d_anchor'):.3f} m, span {100 * f('span_anchor'):.0f}%; true snapshot poses "
          f"{f('d_true_pose'):.3f} m), span {100 * f('span'):.0f}% (min {100 * min(m['span'] for m in rows):.0f}%), "
          f"swept length {f('swept_len'):.2f} m, reach {f('reach'):.2f} m, snapshot pose error {f('pose_err'):.3f} m / "
          f"{f('pose_err_theta'):.3f} rad (anchored-half poses {f('pose_err_anchor'):.3f} m)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="straight")
    ap.add_argument("--curved", type=int, help="use sim.worlds.builder.curved_pipe(seed=CURVED) instead of --world")
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--experience", help="a recorded experience.npz instead of a new Bullet run")
    ap.add_argument("--save", help="save the Bullet experience here (.npz)")
    ap.add_argument("--out", help="also write curves.json + pictures (as mhmap sense) here")
    a = ap.parse_args(argv)
    if a.curved is not None:
        from sim.worlds.builder import curved_pipe
        world = curved_pipe(seed=a.curved)
    else:
        world = load_world(a.world)
    t0 = time.perf_counter()
    if a.experience:
        exp = Experience.load(a.experience)
    else:
        exp = BulletSource(world, seed=a.seed).run(a.steps)
        if a.save:
            exp.save(a.save)
    t1 = time.perf_counter()
    rows = evaluate(world, exp)
    print_rows(world.name, rows)
    if a.out:
        from sim.commands.sense import sense_experience
        sense_experience(world, exp, a.out)
    print(f"(bullet {t1 - t0:.0f} s, sensing+metrics {time.perf_counter() - t1:.1f} s)")


if __name__ == "__main__":
    main()

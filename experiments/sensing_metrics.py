"""Sensing metrics on the synthetic source (issue 4): run with ``python -m experiments.sensing_metrics``.

For every world, the synthetic source drives the body along the explore route (seeded), every
node is sensed by ``SpatialSensor`` and its curves are placed in the world by the node's true
pose. Printed:
  * straight / curved pipes: mean distance of the spatial curves to the true centreline, and
    the fraction of the swept length (extent of the posture image along the centreline) that
    the curves span;
  * T, Y, X junctions: of the nodes whose sweep entered a third arm of a junction (free cells
    more than W/2 + 0.2 m from the junction centre in three arms), how many have a branched
    axis (> 2 leaves); and how many nodes branch without having entered one (false branches);
  * L and 60° bends: fraction of nodes with exactly one curve (two leaves), and the distance;
  * bloom firing rates: nodes whose image reaches within one pipe width of a junction, against
    nodes of the straight / curved pipes.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from mhmap.geometry.poses import transform_points
from mhmap.sensing import SpatialSensor
from sim.synthetic import SyntheticSource
from sim.truth import truth_of
from sim.worlds import load_world
from sim.worlds.builder import curved_pipe


def _centreline_arc(truth):
    pts = np.vstack(truth.centreline)
    if len(truth.centreline) != 1:
        return None
    p = truth.centreline[0]
    d = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    from scipy.spatial import cKDTree
    tree = cKDTree(p)
    return lambda q: d[tree.query(q)[1]]


def sense_world(world, seed, sensor):
    exp = SyntheticSource(world, seed=seed).run("explore")
    out = []
    for rec in exp.nodes:
        sn = sensor.process(rec)
        pose = rec.truth_body_pose
        out.append(dict(rec=rec, sn=sn, free=transform_points(pose, sn.posture.free_points()),
                        curves=[transform_points(pose, c.points) for c in sn.curves]))
    return out


def arms_entered(free, truth, width, depth=0.2):
    """Max over junctions of the number of incident arms holding ≥ 3 free cells beyond the junction region."""
    g = truth.graph
    best = 0
    from scipy.spatial import cKDTree
    for j in [n for n in g.nodes if g.degree(n) >= 3]:
        c = g.nodes[j]["xy"]
        far = free[np.linalg.norm(free - c, axis=1) > width / 2 + depth]
        near = far[np.linalg.norm(far - c, axis=1) < 3.0]
        if not len(near):
            continue
        arms = []
        for nb in g.neighbors(j):
            arms.append(np.asarray(g.edges[j, nb]["points"]))
        trees = [cKDTree(a) for a in arms]
        dd = np.column_stack([t.query(near)[0] for t in trees])
        counts = np.bincount(np.argmin(dd, axis=1), minlength=len(arms))
        best = max(best, int((counts >= 3).sum()))
    return best


def near_junction(free, truth, width):
    return bool(len(truth.junctions)) and bool(np.min(np.linalg.norm(free[:, None, :] - truth.junctions[None], axis=2)) < width)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--curved", type=int, default=2, help="number of random curved pipes")
    a = ap.parse_args(argv)
    sensor = SpatialSensor()
    rows = []
    bloom_j, bloom_s = [], []
    t0 = time.perf_counter()
    pipes = [("straight", load_world("straight"))] + [(f"curved_{k}", curved_pipe(seed=k)) for k in range(a.curved)]
    print("== pipes: distance of spatial curves to the true centreline, span of the swept length")
    print(f"{'world':16s} {'nodes':>5s} {'mean d [m]':>10s} {'p95 d [m]':>9s} {'span mean':>9s} {'span min':>8s} {'1 curve':>7s}")
    for name, w in pipes:
        tr = truth_of(w)
        arc = _centreline_arc(tr)
        res = sense_world(w, a.seed, sensor)
        dists, spans, single = [], [], []
        for r in res:
            if not r["curves"]:
                continue
            d = np.concatenate([tr.distance_to_centreline(c) for c in r["curves"]])
            dists.append(d.mean())
            sf = arc(r["free"])
            sc = np.concatenate([arc(c) for c in r["curves"]])
            spans.append(min((sc.max() - sc.min()) / max(sf.max() - sf.min(), 1e-9), 1.0))
            single.append(r["sn"].n_leaves == 2)
            bloom_s.append(any(f.kind == "bloom" for f in r["sn"].features))
        print(f"{name:16s} {len(res):5d} {np.mean(dists):10.3f} {np.percentile(dists, 95):9.3f} "
              f"{100 * np.mean(spans):8.1f}% {100 * np.min(spans):7.1f}% {100 * np.mean(single):6.1f}%")
    print("\n== junctions: branching of the axis when the sweep entered a third arm")
    print(f"{'world':18s} {'nodes':>5s} {'entered':>7s} {'branched':>8s} {'rate':>6s} {'false br.':>9s} {'mean d [m]':>10s}")
    for name in ("T_side_junction", "T_bottom_junction", "Y_junction", "cross_junction"):
        w = load_world(name)
        tr = truth_of(w)
        res = sense_world(w, a.seed, sensor)
        entered = branched = false_br = 0
        dists = []
        for r in res:
            k = arms_entered(r["free"], tr, w.pipe_width)
            b = r["sn"].n_leaves > 2
            if k >= 3:
                entered += 1
                branched += b
            else:
                false_br += b
            if r["curves"]:
                dists.append(np.mean(np.concatenate([tr.distance_to_centreline(c) for c in r["curves"]])))
            if near_junction(r["free"], tr, w.pipe_width):
                bloom_j.append(any(f.kind == "bloom" for f in r["sn"].features))
        rate = f"{100 * branched / entered:5.1f}%" if entered else "   n/a"
        print(f"{name:18s} {len(res):5d} {entered:7d} {branched:8d} {rate:>6s} {false_br:9d} {np.mean(dists):10.3f}")
    print("\n== bends: one curve that follows the bend")
    print(f"{'world':18s} {'nodes':>5s} {'1 curve':>7s} {'>2 leaves':>9s} {'mean d [m]':>10s} {'bend feat.':>10s}")
    for name in ("L_left_junction", "60_left_junction"):
        w = load_world(name)
        tr = truth_of(w)
        res = sense_world(w, a.seed, sensor)
        one = np.mean([r["sn"].n_leaves == 2 for r in res])
        many = sum(r["sn"].n_leaves > 2 for r in res)
        d = np.mean([np.mean(np.concatenate([tr.distance_to_centreline(c) for c in r["curves"]])) for r in res if r["curves"]])
        nb = np.mean([any(f.kind == "bend" for f in r["sn"].features) for r in res])
        print(f"{name:18s} {len(res):5d} {100 * one:6.1f}% {many:9d} {d:10.3f} {100 * nb:9.1f}%")
    print("\n== bloom firing rate (nodes with >= 1 bloom)")
    print(f"near a junction (T/Y/X worlds): {100 * np.mean(bloom_j):5.1f}% of {len(bloom_j)} nodes")
    print(f"straight and curved pipes:      {100 * np.mean(bloom_s):5.1f}% of {len(bloom_s)} nodes")
    print(f"\n({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()

"""``mhmap bench sensing``: time from posture snapshots to spatial curves per node, and the
posture-image rasterization kernel (numba) against its plain-numpy reference and OpenCV.

Inputs are made here (the brain's benchmarks do not import the simulator): sweeps of a
concertina-like rest posture whose free half swings through ``S`` snapshots, front and back,
seeded. Each rasterizer is warmed up first (numba compiled or loaded from its cache); all are
timed on the same rectangles in this one run, and the ratios are printed.
"""
from __future__ import annotations

import time

import numpy as np

from ..io.experience import NodeRecord
from ..sensing import SpatialSensor, snapshot_rectangles
from ..sensing.posture_image import Grid
from ..sensing.raster_kernel import FILLERS


def make_sweeps(n_nodes: int, n_snap: int = 48, seed: int = 0) -> list[NodeRecord]:
    rng = np.random.default_rng(seed)
    nodes = []
    j = np.arange(39)
    for k in range(n_nodes):
        rest = 0.45 * np.sin(2 * np.pi * j / 10.0 + rng.uniform(0, 2 * np.pi))
        sweep = "front" if k % 2 == 0 else "back"
        free = j >= 20 if sweep == "front" else j < 19
        snaps = np.repeat(rest[None], n_snap, 0)
        swing = rng.uniform(-0.35, 0.35, (n_snap - 1, 1)) * np.linspace(0.2, 1.0, int(free.sum()))[None, ::(1 if sweep == "front" else -1)]
        snaps[1:, free] = rest[free] * rng.uniform(0.2, 1.0, (n_snap - 1, 1)) + swing
        nodes.append(NodeRecord(node=k, sweep=sweep, action="0", rest_phi=rest, snapshots=snaps,
                                snapshot_poses=np.zeros((n_snap, 3)), motion=np.zeros(3)))
    return nodes


def _median(fn, repeats):
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def main(args) -> int:
    quick = bool(getattr(args, "quick", False))
    n_nodes = 4 if quick else 20
    nodes = make_sweeps(n_nodes)
    grid = Grid.from_config()
    rects = grid.to_pixel(np.concatenate([snapshot_rectangles(n.snapshots, n.snapshot_poses) for n in nodes[:2]]))
    print(f"rasterization of {len(rects)} segment rectangles ({len(rects) // 40} snapshots) into a {grid.n}x{grid.n} grid")
    times = {}
    for name, fill in FILLERS.items():
        times[name] = _median(lambda: fill(np.zeros((grid.n, grid.n), np.uint8), rects), 5 if quick else 30)
    for name, t in times.items():
        print(f"  {name:7s} {t * 1e3:8.3f} ms")
    print(f"  ratio numpy reference / numba kernel: {times['numpy'] / times['numba']:.1f}x; "
          f"opencv / numba: {times['opencv'] / times['numba']:.1f}x")
    sensor = SpatialSensor()
    sensor.process(nodes[0])                     # warm-up
    per = []
    stages = {}
    for n in nodes:
        t0 = time.perf_counter()
        sn = sensor.process(n)
        per.append(time.perf_counter() - t0)
        for k, v in sn.timings.items():
            stages.setdefault(k, []).append(v)
    print(f"snapshots -> spatial curves, {len(nodes)} nodes of {len(nodes[0].snapshots)} snapshots: "
          f"median {np.median(per) * 1e3:.1f} ms/node (max {np.max(per) * 1e3:.1f} ms)")
    print("  by stage (median ms): " + ", ".join(f"{k} {np.median(v) * 1e3:.1f}" for k, v in stages.items()))
    return 0

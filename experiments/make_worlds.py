"""Write generated worlds (``sim.generator``) as world files, optionally with pictures.

    python -m experiments.make_worlds --n 60 --seed0 1000 --out DIR [--cls curved] [--png]

Each world is ``DIR/gen_<class>_<seed>.json`` in the DESIGN.md format (loadable by
``mhmap check-world``); with ``--png`` also ``DIR/gen_<class>_<seed>.png``: the walls, the
ground-truth centreline with its junctions and dead ends, and the straight robot at its start.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from sim.generator import CLASSES, generated_worlds


def save_world_png(world, path) -> None:
    """The world's walls, its ground-truth graph and the start body, as a PNG."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mhmap.config import RobotConfig
    from sim.truth import truth_of
    tr = truth_of(world)
    fig, ax = plt.subplots(figsize=(7, 7))
    for w in world.walls:
        ax.plot(list(w[:, 0]) + [w[0, 0]], list(w[:, 1]) + [w[0, 1]], "k-", lw=1)
    for c in tr.centreline:
        ax.plot(c[:, 0], c[:, 1], "b-", lw=0.8, alpha=0.6)
    if len(tr.junctions):
        ax.plot(tr.junctions[:, 0], tr.junctions[:, 1], "ro", ms=6, label=f"{tr.n_junctions} junctions")
    ax.plot(tr.dead_ends[:, 0], tr.dead_ends[:, 1], "gs", ms=5, label=f"{len(tr.dead_ends)} dead ends")
    x, y, th = world.start
    half = RobotConfig().n_segments * RobotConfig().seg_length / 2
    ax.plot([x - half * math.cos(th), x + half * math.cos(th)], [y - half * math.sin(th), y + half * math.sin(th)],
            "m-", lw=3, label="robot at start")
    ax.set_aspect("equal")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"{world.name}: {world.extra.get('pipe_length')} m, widths {world.extra.get('widths')}", fontsize=9)
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--seed0", type=int, default=1000)
    ap.add_argument("--cls", default=None, choices=CLASSES, help="one class for all (default: cycle with the seed)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--png", action="store_true", help="also write a picture of each world")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    for w in generated_worlds(a.n, a.seed0, a.cls):
        w.save(out / f"{w.name}.json")
        if a.png:
            save_world_png(w, out / f"{w.name}.png")
        print(f"{w.name}: {w.extra['junctions']} junctions, {w.extra['dead_ends']} dead ends, "
              f"{w.extra['pipe_length']} m, widths {w.extra['widths']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``mhmap worlds`` and ``mhmap check-world``."""
from __future__ import annotations

import json

from sim.truth import truth_of
from sim.worlds import BUILTIN_WORLDS, load_world


def summary(world) -> dict:
    tr = truth_of(world)
    minx, miny, maxx, maxy = world.bounds
    return {"name": world.name, "source": world.source, "pipe_width": world.pipe_width,
            "start": [round(float(v), 4) for v in world.start], "walls": len(world.walls),
            "pipe_length": round(tr.length, 2), "junctions": tr.n_junctions, "dead_ends": len(tr.dead_ends),
            "free_area": round(world.free_space.area, 3),
            "bounds": [round(minx, 3), round(miny, 3), round(maxx, 3), round(maxy, 3)]}


def run_worlds(args) -> int:
    rows = [summary(load_world(n)) for n in BUILTIN_WORLDS]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    print(f"{'name':20s} {'pipe length [m]':>15s} {'junctions':>9s} {'dead ends':>9s} {'width [m]':>9s}")
    for r in rows:
        print(f"{r['name']:20s} {r['pipe_length']:15.2f} {r['junctions']:9d} {r['dead_ends']:9d} {r['pipe_width']:9.2f}")
    return 0


def run_check_world(args) -> int:
    w = load_world(args.world)          # WorldError → one line, exit 2 (mhmap.cli)
    s = summary(w)
    if args.json:
        print(json.dumps({"valid": True, **s}, indent=1))
    else:
        print(f"{s['source']}: valid world {s['name']!r}: {s['walls']} walls, pipe width {s['pipe_width']:g} m, "
              f"pipe length {s['pipe_length']:.2f} m, {s['junctions']} junction(s), {s['dead_ends']} dead end(s), "
              f"start ({s['start'][0]:g}, {s['start'][1]:g}, {s['start'][2]:g})")
    return 0

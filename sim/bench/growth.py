"""``mhmap bench growth``: the particle-filter mapper's cost per node against the node count on a
long pipe network (issue 17: the cost of a node should not grow with the map).

The network (``sim.worlds.builder.world_from_pipes``): a straight main pipe with side arms
alternating left and right; the synthetic source explores every arm (``sim.synthetic``), and
the experience is mapped with the pf mapper, one worker. From the population record of each node
(``seconds``: the whole ``add_node``; ``update_seconds``: the particles' ICP update of it) the
table prints the mean cost per block of nodes, the rest of the node (seconds − update), and the
ratio of the mean over the last 30 nodes to that over nodes 30–60; ``growth.png`` (written in a
temporary directory unless ``--out``, path printed) plots both against the node index, and the
peak resident memory of the process (``getrusage``) is printed after the experience and after
the mapping. Wall figures depend on machine load: the load average is printed beside them.

That single pass measures nodes 30–60 and the last 30 minutes apart, and this machine's speed
drifts over minutes (the same code gave ×1.32–2.42 in one evening, its early nodes 35 or 50 ms
from one run to the next). So the bench also *replays* the two blocks interleaved
(:func:`replayed_costs`): the mapper is pickled just before each block (warm-up nodes included),
and each block is run again from its pickle ``--repeats`` times, early and late alternating; a
node's cost is the minimum over the repeats (the same deterministic work each time: the mapper
carries its random generator). The ratio of those means is printed beside the single pass's.
"""
from __future__ import annotations

import os
import pickle
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

ARM_SPACING = 5.0


def network(n_arms: int = 5, arm: float = 5.0, width: float = 0.4):
    """Main pipe from x = −5 past the last arm, ``n_arms`` side arms of length ``arm`` at
    x = 2, 7, 12, … alternating up and down."""
    from ..worlds.builder import world_from_pipes
    xs = [2.0 + ARM_SPACING * i for i in range(n_arms)]
    main = [(-5.0, 0.0), (xs[-1] + 3.0, 0.0)]
    arms = [[(x, 0.0), (x, arm if i % 2 == 0 else -arm)] for i, x in enumerate(xs)]
    length = (main[1][0] - main[0][0]) + n_arms * arm
    return world_from_pipes(f"growth_{n_arms}arms_{length:g}m", [main] + arms, width,
                            generator="bench_growth", params={"n_arms": n_arms, "arm": arm, "width": width}), length


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far [MB] (Linux reports kB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def node_costs(records) -> tuple[np.ndarray, np.ndarray]:
    s = np.array([float(r.get("seconds", 0.0)) for r in records])
    u = np.array([float(r.get("update_seconds", 0.0)) for r in records])
    return s, u


def live_hypotheses(records) -> np.ndarray:
    """The number of map hypotheses alive after each node (each adds the node to its own map)."""
    return np.array([max(1, len(r.get("hypotheses") or [])) for r in records], float)


def growth_ratio(seconds: np.ndarray) -> float:
    """Mean cost of the last 30 nodes over the mean of nodes 30–60 (nan when too short)."""
    if len(seconds) < 90:
        return float("nan")
    return float(seconds[-30:].mean() / seconds[30:60].mean())


def peak_ratio(seconds: np.ndarray) -> float:
    """Mean cost of the costliest block of 30 nodes from node 30 on over that of nodes 30–60
    (the last block alone can fall as skeletons merge: the peak shows growth too)."""
    if len(seconds) < 90:
        return float("nan")
    blocks = [seconds[a:a + 30].mean() for a in range(30, len(seconds) - 29, 30)]
    return float(max(blocks) / seconds[30:60].mean())


WARMUP = 5


def replayed_costs(cfg, experience, blocks, repeats: int) -> list[np.ndarray]:
    """Per-node ``add_node`` seconds of each block (start, stop) of ``experience``, the minimum
    over ``repeats`` (≥ 1) replays run interleaved (block 1, block 2, …, block 1, …) from the mapper
    pickled ``WARMUP`` nodes before each block (those nodes run untimed, to warm the caches a
    pickle does not carry). One pf mapper is built and fed the experience once to make the
    pickles."""
    from mhmap.mappers import make_mapper
    from mhmap.pipeline import start_pose
    from mhmap.sensing.pipeline import SpatialSensor
    if repeats < 1:
        raise ValueError(f"replayed_costs: repeats must be >= 1, got {repeats}")
    sensor = SpatialSensor(cfg)
    sensed = [sensor.process(r) for r in experience.nodes[:max(b for _, b in blocks)]]
    starts = {max(0, a - WARMUP) for a, _ in blocks}
    mapper = make_mapper("pf", cfg, np.random.default_rng(0))
    mapper.set_origin(start_pose(experience))
    snaps = {}
    for i, (rec, sn) in enumerate(zip(experience.nodes, sensed)):
        if i in starts:
            snaps[i] = pickle.dumps(mapper)
        mapper.add_node(rec, sn)
    best = [np.full(b - a, np.inf) for a, b in blocks]
    for _ in range(repeats):
        for k, (a, b) in enumerate(blocks):
            m = pickle.loads(snaps[max(0, a - WARMUP)])
            for i in range(max(0, a - WARMUP), b):
                t0 = time.perf_counter()
                m.add_node(experience.nodes[i], sensed[i])
                dt = time.perf_counter() - t0
                if i >= a:
                    best[k][i - a] = min(best[k][i - a], dt)
    return best


def save_png(path: Path, seconds: np.ndarray, update: np.ndarray, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    k = np.arange(len(seconds))
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(k, seconds, ".", ms=3, color="0.6", label="node (add_node)")
    ax.plot(k, seconds - update, ".", ms=3, color="tab:orange", alpha=0.6, label="rest of the node")
    w = 15
    if len(seconds) > w:
        ker = np.ones(w) / w
        ax.plot(k[w - 1:], np.convolve(seconds, ker, "valid"), color="k", label=f"node, mean of {w}")
        ax.plot(k[w - 1:], np.convolve(seconds - update, ker, "valid"), color="tab:red", label=f"rest, mean of {w}")
    ax.set_xlabel("node")
    ax.set_ylabel("seconds")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(args) -> int:
    from mhmap.config import MhmapConfig
    from mhmap.config_io import apply_overrides
    from mhmap.pipeline import MappingPipeline
    from ..synthetic import SyntheticSource

    quick = bool(getattr(args, "quick", False))
    repeats = getattr(args, "repeats", None)
    repeats = (2 if quick else 5) if repeats is None else int(repeats)
    if repeats < 0:
        raise SystemExit(f"bench growth: --repeats must be >= 0 (0: no replay), got {repeats}")
    world, length = network(n_arms=1, arm=2.0) if quick else network()
    src = SyntheticSource(world, seed=0)
    t0 = time.perf_counter()
    exp = src.run("explore", max_nodes=40 if quick else None)
    t_src = time.perf_counter() - t0
    rss_exp = peak_rss_mb()
    out = Path(args.out) if getattr(args, "out", None) else Path(tempfile.mkdtemp(prefix="mhmap_bench_growth_"))
    cfg = apply_overrides(MhmapConfig(), getattr(args, "particles", None))
    t0 = time.perf_counter()
    MappingPipeline(cfg, "pf", 0, command="bench growth").run(exp, out, progress=False)
    wall = time.perf_counter() - t0
    from mhmap.filter.population import load_population
    recs = load_population(out)
    s, u = node_costs(recs)
    h = live_hypotheses(recs)
    load = os.getloadavg()
    print(f"{world.name}: {len(recs)} nodes (experience {t_src:.1f} s), pf mapper, "
          f"{cfg.filter.n_particles} particles, 1 worker; load average {load[0]:.2f} {load[1]:.2f}")
    print(f"{'nodes':>11}{'node [s]':>10}{'update [s]':>12}{'rest [s]':>10}{'hypotheses':>12}")
    step = 10 if quick else 30
    for a in range(0, len(s), step):
        b = min(a + step, len(s))
        print(f"{f'{a}-{b - 1}':>11}{s[a:b].mean():>10.3f}{u[a:b].mean():>12.3f}{(s[a:b] - u[a:b]).mean():>10.3f}"
              f"{h[a:b].mean():>12.2f}")
    r = growth_ratio(s)
    rr = growth_ratio(s - u)
    print(f"mapping wall {wall:.1f} s (add_node total {s.sum():.1f} s: update {u.sum():.1f} s, rest {(s - u).sum():.1f} s)")
    if np.isfinite(r):
        print(f"growth: mean node cost, last 30 / nodes 30-60: x{r:.2f} (node), x{rr:.2f} (rest of the node)")
        print(f"growth: costliest block of 30 / nodes 30-60: x{peak_ratio(s):.2f} (node), x{peak_ratio(s - u):.2f} (rest)")
        print(f"growth per live hypothesis (each hypothesis adds every node to its own map): last 30 / nodes 30-60 "
              f"x{growth_ratio(s / h):.2f} (node), costliest block x{peak_ratio(s / h):.2f}")
    print(f"peak resident memory: {rss_exp:.0f} MB after the experience, {peak_rss_mb():.0f} MB after the mapping")
    if len(s) >= 90 and repeats > 0:
        t0 = time.perf_counter()
        early, late = replayed_costs(cfg, exp, [(30, 60), (len(s) - 30, len(s))], repeats)
        print(f"growth, blocks replayed interleaved (min of {repeats}, {time.perf_counter() - t0:.0f} s): "
              f"nodes 30-60 {early.mean():.3f} s, last 30 {late.mean():.3f} s: x{late.mean() / early.mean():.2f}; "
              f"per live hypothesis x{(late / h[-30:]).mean() / (early / h[30:60]).mean():.2f}")
    png = out / "growth.png"
    save_png(png, s, u, f"{world.name}: pf node cost vs node (load {load[0]:.1f})")
    print(f"picture: {png}")
    return 0

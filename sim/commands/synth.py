"""``mhmap synth --world W --seed N --out DIR [--mapper ...]``: a synthetic experience along a
route that visits every arm (``sim.synthetic``), saved first as ``experience.npz``, then mapped
(``mhmap.mapping.pipeline``), then pictured over the true walls (``map_over_walls.png``)."""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from mhmap.cli import UserError
from mhmap.commands.replay import apply_overrides
from mhmap.config import MhmapConfig
from mhmap.mapping.factory import MapperError, make_mapper
from mhmap.mapping.pipeline import MappingPipeline, PipelineError
from mhmap.viz.map_plot import save_map_png
from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticError, SyntheticSource
from sim.worlds import load_world

log = logging.getLogger(__name__)


def synth(world, seed: int, out, mapper: str = "junction", cfg: MhmapConfig | None = None,
          joint_noise: float | None = None, motion_noise_scale: float | None = None, progress: bool = True) -> dict:
    cfg = cfg or MhmapConfig()
    w = load_world(world)
    out = Path(out)
    make_mapper(mapper, cfg, np.random.default_rng(seed))       # refuse an unavailable mapper before work
    scale = 1.0 if motion_noise_scale is None else float(motion_noise_scale)
    if scale < 0 or (joint_noise is not None and joint_noise < 0):
        raise UserError("noise levels must be non-negative")
    src = SyntheticSource(w, seed=seed, joint_noise=joint_noise or 0.0,
                          motion_noise=np.asarray(DEFAULT_MOTION_NOISE) * scale)
    exp = src.run("explore")
    out.mkdir(parents=True, exist_ok=True)
    exp.save(out / "experience.npz")
    m = MappingPipeline(cfg, mapper, seed, command="synth").run(exp, out, progress=progress)
    save_map_over_walls(out, m, w, f"{w.name} seed {seed} — {mapper} mapper over the true walls")
    return m


def save_map_over_walls(out: Path, map_dict: dict, world, title: str) -> None:
    """``out``/map_over_walls.png: the map, the estimated and the true node poses of the run's
    trajectory.csv, over the world's walls (harness picture)."""
    from mhmap.io.run_dir import read_trajectory
    rows = read_trajectory(Path(out) / "trajectory.csv")
    est, true = ([[float(r[f"{col}_{k}"]) for k in ("x", "y", "theta")] for r in rows] for col in ("est", "true"))
    save_map_png(Path(out) / "map_over_walls.png", map_dict, poses=np.array(est).reshape(-1, 3),
                 walls=world.walls, true_poses=np.array(true).reshape(-1, 3), title=title)


def run(args) -> int:
    cfg = apply_overrides(MhmapConfig(), args.particles, args.n_jobs)
    try:
        m = synth(args.world, args.seed, args.out, args.mapper, cfg, args.joint_noise, args.motion_noise_scale)
    except (MapperError, PipelineError, SyntheticError) as exc:
        raise UserError(str(exc)) from None
    print(f"{args.world} seed {args.seed}: {args.mapper} map with {len(m['skeletons'])} skeletons, "
          f"{len(m['junctions'])} junctions -> {args.out}")
    return 0

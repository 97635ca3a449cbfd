"""The job behind ``mhmap synth``: a synthetic experience along a route that visits every arm
(``sim.synthetic``, planned on the true centreline graph), saved first as ``experience.npz``, then
mapped (``mhmap.pipeline``), then pictured over the true walls (``map_over_walls.png``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mhmap.config import MhmapConfig
from mhmap.errors import UserError
from mhmap.mappers import make_mapper
from mhmap.pipeline import MappingPipeline

from .pictures import save_map_over_walls
from .synthetic import DEFAULT_MOTION_NOISE, SyntheticSource
from .worlds import load_world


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

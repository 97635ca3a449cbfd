"""``mhmap replay EXPERIENCE_OR_RUN_DIR --out DIR [--mapper ...]``: map a recorded experience
offline (no Bullet) and write the run artifacts of DESIGN.md.

Given a run directory, its ``run.json`` says which mapper, seed and configuration recorded it;
those are used (unless ``--mapper`` names another mapper than the default, or ``--config FILE``
another configuration; ``--set`` overrides apply on top) so the replay gives the same map as the
recording run. The experience is read and checked before anything is written.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path

from ..config import MhmapConfig, from_dict
from ..config_io import apply_overrides, apply_sets, load_toml
from ..errors import UserError
from ..io.experience import Experience
from ..pipeline import MappingPipeline

log = logging.getLogger(__name__)

DEFAULT_MAPPER = "pf"


def recorded_job(path: Path) -> dict:
    """Mapper, seed and configuration of the run directory that holds ``path`` (if any)."""
    run_dir = path if path.is_dir() else path.parent
    rj = run_dir / "run.json"
    if not rj.exists():
        return {}
    try:
        info = json.loads(rj.read_text())
    except json.JSONDecodeError as exc:
        raise UserError(f"{rj}: not JSON ({exc.msg} at line {exc.lineno})") from None
    cfg = info.get("config") or {}
    return {"mapper": cfg.get("mapper"), "seed": info.get("seed"), "mhmap": cfg.get("mhmap")}


def run(args) -> int:
    src = Path(args.experience)
    if not src.exists():
        raise UserError(f"{src}: no such experience file or run directory")
    exp = Experience.load(src)          # ExperienceError: one clean line, nothing written yet
    job = recorded_job(src)
    mapper = args.mapper
    if job.get("mapper") and mapper == DEFAULT_MAPPER and job["mapper"] != mapper:
        mapper = job["mapper"]
    seed = job.get("seed")
    if seed is None:
        seed = exp.meta.get("seed", 0)
    if getattr(args, "config", None):
        cfg = load_toml(args.config)
    else:
        try:
            cfg = from_dict(MhmapConfig, job.get("mhmap")) if job.get("mhmap") else MhmapConfig()
        except ValueError as exc:
            raise UserError(f"{src}: recorded configuration not usable ({exc}); replay it with --config FILE") from None
    cfg = apply_overrides(apply_sets(cfg, getattr(args, "set", None)), getattr(args, "particles", None), getattr(args, "n_jobs", None))
    out = Path(args.out)
    m = MappingPipeline(cfg, mapper, int(seed or 0), command="replay").run(exp, out, progress=True)
    print(f"replayed {len(exp)} nodes of {src} with the {mapper} mapper: {len(m['skeletons'])} skeletons, "
          f"{len(m['junctions'])} junctions -> {out}")
    return 0

"""``mhmap replay EXPERIENCE_OR_RUN_DIR --out DIR [--mapper ...]``: map a recorded experience
offline (no Bullet) and write the run artifacts of DESIGN.md.

Given a run directory, its ``run.json`` says which mapper, seed and configuration recorded it;
those are used (unless ``--mapper`` names another mapper than the default) so the replay gives the
same map as the recording run. The experience is read and checked before anything is written.
"""
from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

from ..cli import UserError
from ..config import MhmapConfig, from_dict
from ..io.experience import Experience, ExperienceError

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


def apply_overrides(cfg: MhmapConfig, particles=None, n_jobs=None) -> MhmapConfig:
    f = cfg.filter
    if particles is not None:
        if particles < 1:
            raise UserError(f"--particles must be at least 1, got {particles}")
        f = dataclasses.replace(f, n_particles=int(particles))
    if n_jobs is not None:
        f = dataclasses.replace(f, n_jobs=int(n_jobs))
    return dataclasses.replace(cfg, filter=f)


def run(args) -> int:
    from ..mapping.factory import MapperError
    from ..mapping.pipeline import MappingPipeline, PipelineError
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
    try:
        cfg = from_dict(MhmapConfig, job.get("mhmap")) if job.get("mhmap") else MhmapConfig()
    except (TypeError, ValueError) as exc:
        raise UserError(f"{src}: recorded configuration not usable ({exc})") from None
    cfg = apply_overrides(cfg, getattr(args, "particles", None), getattr(args, "n_jobs", None))
    out = Path(args.out)
    try:
        pipe = MappingPipeline(cfg, mapper, int(seed or 0), command="replay")
        m = pipe.run(exp, out, progress=True)
    except (MapperError, PipelineError) as exc:
        raise UserError(str(exc)) from None
    print(f"replayed {len(exp)} nodes of {src} with the {mapper} mapper: {len(m['skeletons'])} skeletons, "
          f"{len(m['junctions'])} junctions -> {out}")
    return 0

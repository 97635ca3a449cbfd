"""Bullet explorations replayed with and without the odometer's per-step σ (issue 14): the
mapping's share of a closed-loop result, on the very same experiences.

    python -m experiments.replay_sigma --runs 'runs/bxt/runs/*bullet*' --out runs/rs [--n-jobs 2]

Each run directory's ``experience.npz`` is mapped again (``MappingPipeline``, pf, the run's seed)
twice: as recorded (``extra["motion_sigma"]`` per step, the mapper of this checkout) and with the
σ stripped (every step at the nominal σ: the mapper before the σ existed). ``--variants`` adds
``first_as_ok``: the walk's first step (class ``first``) given the ``ok`` class's σ. Prints one
JSON row per replay and the means.
"""
from __future__ import annotations

import argparse
import glob
import json
from pathlib import Path

VARIANTS = ("nominal", "recorded", "first_as_ok")
DEFAULT_VARIANTS = ("nominal", "recorded")


def replay(run_dir: str, variant: str, out: str) -> dict:
    from experiments.runner import passed
    from mhmap.config import MhmapConfig, StepSigmaConfig
    from mhmap.io.experience import Experience
    from mhmap.pipeline import MappingPipeline
    from sim.evaluate import evaluate
    world = json.loads((Path(run_dir) / "run.json").read_text())["world"]
    exp = Experience.load(run_dir)
    if variant == "nominal":
        for n in exp.nodes:
            n.extra = {k: v for k, v in n.extra.items() if k != "motion_sigma"}
    elif variant == "first_as_ok":
        for n in exp.nodes:
            if n.extra.get("step_class") == "first":
                n.extra = {**n.extra, "motion_sigma": list(StepSigmaConfig().ok)}
    dest = Path(out) / variant / Path(run_dir).name
    MappingPipeline(MhmapConfig(), "pf", int(exp.meta.get("seed", 0) or 0), command="replay").run(exp, dest, progress=False)
    ev = evaluate(dest, world)
    return {"variant": variant, "world": world, **{k: ev.get(k) for k in ("topology_ok", "coverage", "centreline_error", "ate")},
            "pass": passed(ev)}


def main(argv=None) -> int:
    from joblib import Parallel, delayed
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", required=True, help="glob of run directories")
    ap.add_argument("--out", required=True)
    ap.add_argument("--n-jobs", type=int, default=1)
    ap.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(DEFAULT_VARIANTS))
    a = ap.parse_args(argv)
    runs = sorted(glob.glob(a.runs))
    if not runs:
        raise SystemExit(f"replay_sigma: no run directory matches {a.runs!r}")
    rows = Parallel(n_jobs=a.n_jobs)(delayed(replay)(r, v, a.out) for v in a.variants for r in runs)
    for r in rows:
        print(json.dumps(r))
    for v in a.variants:
        rs = [r for r in rows if r["variant"] == v]
        print(f"{v:11s} mean coverage {sum(r['coverage'] for r in rs) / len(rs):.3f}, centreline "
              f"{sum(r['centreline_error'] for r in rs) / len(rs):.3f} m, ATE {sum(r['ate'] for r in rs) / len(rs):.3f} m, "
              f"topology {sum(bool(r['topology_ok']) for r in rs)}/{len(rs)}, pass {sum(bool(r['pass']) for r in rs)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

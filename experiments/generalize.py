"""Issue 15's generalization table: generated worlds (``sim.generator``) × seeds ×
conditions, each explored and mapped, scored by ``sim.evaluate``, grouped by world class.

    python -m experiments.generalize --out runs/generalize [--n 60 --seed0 2000] [--seeds 1]
        [--conditions nominal,noisy] [--mapper pf] [--source synth|explore] [--classes curved,bend]
        [--n-jobs 2 | --backend dask --scheduler ADDRESS] [--md experiments/results/generalize.md]
        [--pictures experiments/results/generalize]

Tune on the generator seeds 1000–1059 and report on 2000–2059 (not tuned on). Sources:

* ``synth`` — a route-planned synthetic experience visiting every arm (``sim.commands.synth``,
  the experience of chapters 2–5 without physics), mapped by the mapper;
* ``explore`` — the kinematic body driven by the Explorer (``sim.exploration.explore_world``,
  the closed loop of DESIGN.md "The robot loop"); needs that function on the branch.

Conditions: ``nominal``; ``noisy`` = joint σ 0.01 rad and motion noise × 2 (``joint`` and ``motion2``:
each of the two alone); ``exact`` = no joint
and no motion noise (the odometry is the truth: a mapper that makes such a map worse than dead
reckoning, which is exact here, introduces its own error — experiments/results/map_accuracy.md,
session 12). A run passes when
the topology is right, coverage ≥ 0.9 and the centreline error ≤ 0.10 m. Rows go to
``--out``/results.jsonl through ``experiments.runner`` (finished runs reused); the summary to
``--out``/table.md (and ``--md``), the failures' ``map_over_walls.png`` to ``--pictures``.
The worlds are regenerated from their seed inside each run, so workers need no world files.
"""
from __future__ import annotations

import argparse
import logging
import shutil
from pathlib import Path

from experiments.runner import Task, add_backend_args, add_set_args, config_of_sets, passed, run_sweep, save_summary_figure, summary_markdown
from sim.generator import CLASSES, generate_world

CONDITIONS = {"nominal": dict(joint_noise=0.0, motion_scale=1.0),
              "noisy": dict(joint_noise=0.01, motion_scale=2.0),
              "joint": dict(joint_noise=0.01, motion_scale=1.0),       # the noisy condition's two parts apart
              "motion2": dict(joint_noise=0.0, motion_scale=2.0),
              "exact": dict(joint_noise=0.0, motion_scale=0.0)}
SOURCES = ("synth", "explore")


def run_seed(gen_seed: int, seed: int) -> int:
    """The seed a world's run draws its noise (and the mapper its particles) from: its generator
    seed and the run seed together. Before session 19 every world's run used the run seed alone,
    so all the worlds of a set drew the same motion-noise sequence, and one bad draw early in that
    sequence weighed on all of them at once (experiments/results/generalize.md, session 19)."""
    return 1000 * int(gen_seed) + int(seed)


def explore_and_score(task: Task, run_dir: Path) -> dict:
    """The runner task: regenerate the world from its seed, explore it (``params['source']``),
    map it with the task's mapper and score the run directory."""
    from sim.evaluate import evaluate
    from mhmap.config import MhmapConfig
    from mhmap.config_io import apply_sets
    p = task.params
    cfg = apply_sets(MhmapConfig(), p.get("sets", ()))
    world = generate_world(p["gen_seed"], task.cls)
    noise = dict(joint_noise=p["joint_noise"], motion_noise_scale=p["motion_scale"])
    seed = run_seed(p["gen_seed"], task.seed)
    if p["source"] == "synth":
        from sim.synth_job import synth
        synth(world, seed, run_dir, task.mapper, cfg=cfg, progress=False, **noise)
        exit_reason = "complete"
    else:
        from sim import exploration
        summary = exploration.explore_world(world, seed, run_dir, body="kinematic", mapper=task.mapper,
                                            cfg=cfg, progress=False, max_steps=600, **noise)
        exit_reason = summary["exit_reason"]
    r = evaluate(run_dir, world)
    r.pop("run", None)
    r.update(exit_reason=exit_reason, pipe_length=world.extra["pipe_length"], widths=world.extra["widths"],
             junction_kinds=world.extra["junction_kinds"])
    return r


def tasks_for(n: int, seed0: int, seeds, conditions, mapper: str, source: str, classes=None, sets=()) -> list:
    """The runs of a table; ``sets`` (``SECTION.KEY=VALUE`` strings) override the configuration of
    every run, as ``mhmap explore --set`` does."""
    out = []
    for gs in range(seed0, seed0 + n):
        cls = CLASSES[gs % len(CLASSES)]
        if classes and cls not in classes:
            continue
        for c in conditions:
            for s in seeds:
                out.append(Task(f"gen_{cls}_{gs}", s, c, mapper, cls=cls,
                                params={"gen_seed": gs, "source": source, "sets": list(sets), **CONDITIONS[c]}))
    return out


def report(rows: list, header: str) -> str:
    fails = [r for r in rows if not passed(r)]
    lines = [header, "", summary_markdown(rows), "", f"Failures ({len(fails)} of {len(rows)}):", ""]
    for r in fails:
        why = r["exit_reason"] if r.get("status") != "done" else (
            f"topology {'ok' if r.get('topology_ok') else 'wrong'} ({r.get('map_junctions')} of "
            f"{r.get('true_junctions')} junctions), coverage {r.get('coverage')}, centreline {r.get('centreline_error')} m, "
            f"ATE {r.get('ate')} m")
        lines.append(f"- `{r['key']}`: {why}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/generalize")
    ap.add_argument("--n", type=int, default=60, help="generated worlds (generator seeds seed0 … seed0+n-1)")
    ap.add_argument("--seed0", type=int, default=2000, help="first generator seed (tuning 1000, report 2000)")
    ap.add_argument("--seeds", type=int, default=1, help="run seeds per world")
    ap.add_argument("--conditions", default="nominal,noisy")
    ap.add_argument("--mapper", default="pf")
    ap.add_argument("--source", default="synth", choices=SOURCES)
    ap.add_argument("--classes", default=None, help=f"comma-separated subset of {','.join(CLASSES)}")
    ap.add_argument("--md", default=None, help="also write the report to this markdown file")
    ap.add_argument("--pictures", default=None, help="copy the failed runs' map_over_walls.png here")
    add_set_args(ap)
    add_backend_args(ap)
    a = ap.parse_args(argv)
    config_of_sets(ap, a.set)          # a bad key or value fails here; each run applies them itself
    logging.basicConfig(level=logging.WARNING)
    conds = a.conditions.split(",")
    for c in conds:
        if c not in CONDITIONS:
            ap.error(f"unknown condition {c!r}; expected {sorted(CONDITIONS)}")
    classes = a.classes.split(",") if a.classes else None
    for c in classes or []:
        if c not in CLASSES:
            ap.error(f"unknown class {c!r}; expected {', '.join(CLASSES)}")
    out = Path(a.out)
    tasks = tasks_for(a.n, a.seed0, range(a.seeds), conds, a.mapper, a.source, classes, a.set)
    rows = run_sweep(tasks, explore_and_score, out / "results.jsonl", a.n_jobs, a.backend, a.scheduler)
    header = (f"Generated worlds {a.seed0}–{a.seed0 + a.n - 1}{' (' + a.classes + ')' if a.classes else ''}, "
              f"{a.seeds} seed(s), {a.source} source, {a.mapper} mapper, conditions {', '.join(conds)}: {len(rows)} runs.")
    text = report(rows, header)
    (out / "table.md").write_text(text)
    save_summary_figure(rows, out / "summary.png", title=header[:90])
    if a.md:
        Path(a.md).parent.mkdir(parents=True, exist_ok=True)
        Path(a.md).write_text(text)
    if a.pictures:
        pics = Path(a.pictures)
        pics.mkdir(parents=True, exist_ok=True)
        for r in rows:
            png = out / "runs" / r["key"] / "map_over_walls.png"
            if not passed(r) and png.exists():
                shutil.copy(png, pics / f"{r['key']}.png")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""experiments.generalize: its tasks, and the seam for the closed-loop exploration source."""
import numpy as np

import sim.exploration
from experiments.generalize import explore_and_score, tasks_for
from experiments.runner import run_task


def test_tasks_cover_classes_conditions_and_seeds():
    ts = tasks_for(6, 2000, range(2), ["nominal", "noisy"], "pf", "synth")
    assert len(ts) == 24 and len({t.key for t in ts}) == 24
    assert {t.cls for t in ts} == {"curved", "bend", "junction1", "junction2", "junction3", "widths"}
    noisy = next(t for t in ts if t.condition == "noisy")
    assert noisy.params["joint_noise"] == 0.01 and noisy.params["motion_scale"] == 2.0
    assert [t.world for t in tasks_for(6, 2000, [0], ["nominal"], "pf", "synth", classes=["curved"])] == ["gen_curved_2004"]


def test_explore_source_calls_the_exploration_job(monkeypatch, tmp_path):
    calls = []

    def fake_explore_world(world, seed, out, body, mapper, joint_noise, motion_noise_scale, progress, max_steps, cfg):
        from mhmap.pipeline import MappingPipeline
        from sim.synthetic import SyntheticSource
        calls.append((world.name, seed, body, mapper, joint_noise, motion_noise_scale, cfg.filter.n_particles))
        exp = SyntheticSource(world, seed=seed).run("explore", max_nodes=3)
        m = MappingPipeline(cfg, mapper, seed, command="test").run(exp, out, progress=False)
        return {**m, "exit_reason": "budget"}

    monkeypatch.setattr(sim.exploration, "explore_world", fake_explore_world)
    task = tasks_for(1, 2004, [0], ["noisy"], "junction", "explore", sets=["filter.n_particles=12"])[0]
    row = run_task(explore_and_score, task, tmp_path)
    assert row["status"] == "done", row.get("traceback")
    # run_seed(2004, 0); the --set reaches the run's configuration
    assert calls == [("gen_curved_2004", 2004000, "kinematic", "junction", 0.01, 2.0, 12)]
    assert row["exit_reason"] == "budget" and row["class"] == "curved" and row["nodes"] == 3
    assert 0 < row["coverage"] < 0.9 and np.isfinite(row["centreline_error"])


def test_each_world_draws_its_own_noise():
    """Worlds of one set and run seed draw different noise: the run seed comes from the world's
    generator seed and the run seed together."""
    from experiments.generalize import run_seed
    seeds = {run_seed(g, s) for g in range(1000, 1060) for s in range(3)}
    assert len(seeds) == 180
    from sim.generator import generate_world
    from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticSource
    from mhmap.geometry.poses import relative
    errs = []
    for g in (1002, 1008):
        exp = SyntheticSource(generate_world(g, "curved"), seed=run_seed(g, 0),
                              motion_noise=DEFAULT_MOTION_NOISE).run("explore", max_nodes=6)
        fr = [n for n in exp.nodes if n.sweep == "front"]
        errs.append([float((b.motion - relative(a.truth_gpac_pose, b.truth_gpac_pose))[0]) for a, b in zip(fr, fr[1:])])
    assert len(errs[0]) >= 2 and errs[0][:2] != errs[1][:2]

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

    def fake_explore_world(world, seed, out, body, mapper, joint_noise, motion_noise_scale, progress, max_steps):
        from mhmap.config import MhmapConfig
        from mhmap.pipeline import MappingPipeline
        from sim.synthetic import SyntheticSource
        calls.append((world.name, seed, body, mapper, joint_noise, motion_noise_scale))
        exp = SyntheticSource(world, seed=seed).run("explore", max_nodes=3)
        m = MappingPipeline(MhmapConfig(), mapper, seed, command="test").run(exp, out, progress=False)
        return {**m, "exit_reason": "budget"}

    monkeypatch.setattr(sim.exploration, "explore_world", fake_explore_world)
    task = tasks_for(1, 2004, [0], ["noisy"], "junction", "explore")[0]
    row = run_task(explore_and_score, task, tmp_path)
    assert row["status"] == "done", row.get("traceback")
    assert calls == [("gen_curved_2004", 0, "kinematic", "junction", 0.01, 2.0)]
    assert row["exit_reason"] == "budget" and row["class"] == "curved" and row["nodes"] == 3
    assert 0 < row["coverage"] < 0.9 and np.isfinite(row["centreline_error"])

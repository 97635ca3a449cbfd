"""``mhmap explore`` with the kinematic body: the online loop end to end, budgets, resume after a
kill (a real SIGKILL of a subprocess), navigation from the final state, bad input."""
import json
import os
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from mhmap.errors import UserError
from mhmap.io.run_dir import read_trajectory
from sim.evaluate import evaluate
from sim.exploration import CHECKPOINT, FINAL_STATE, explore_world
from sim.navigation import map_terminals, navigate_run


@pytest.fixture(scope="module")
def dead_end_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("explore") / "de"
    summary = explore_world("dead_end", 0, out, progress=False)
    return out, summary


def test_explores_a_dead_end_pipe_completely(dead_end_run):
    out, s = dead_end_run
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "done" and info["exit_reason"] == "complete" == s["exit_reason"]
    assert info["config"]["body"] == "kinematic" and "explore" in info["config"]["mhmap"]
    # both ends were felt as dead ends, from stalls that survived the back-off
    assert [lm["kind"] for lm in s["landmarks"]] == ["dead", "dead"]
    steps = info["steps"]
    assert {"target", "action", "steer", "status", "live_hypotheses", "frontiers", "plan"} <= set(steps[0])
    assert {st["action"] for st in steps} == {"f", "b"} and steps[-1]["frontiers"] == 0
    assert info["timings"]["physics"] > 0 and info["timings"]["mapping"] > 0
    rows = read_trajectory(out / "trajectory.csv")
    assert len(rows) == s["nodes"] and rows[0]["action"] == "0"
    assert s["visited"] >= 0.95
    ev = evaluate(out, "dead_end")
    assert ev["topology_ok"] and ev["coverage"] >= 0.9 and ev["centreline_error"] <= 0.1
    assert (out / FINAL_STATE).exists() and not (out / CHECKPOINT).exists()
    assert (out / "map_over_walls.png").stat().st_size > 1000


@pytest.mark.slow
def test_the_online_map_is_the_offline_replay_of_its_experience(dead_end_run, tmp_path):
    from mhmap.config import MhmapConfig
    from mhmap.io.experience import Experience
    from mhmap.pipeline import MappingPipeline
    out, _ = dead_end_run
    exp = Experience.load(out)
    assert exp.meta["source"] == "kinematic" and exp.meta["exit_reason"] == "complete"
    MappingPipeline(MhmapConfig(), "pf", 0, command="replay").run(exp, tmp_path, progress=False)
    assert (tmp_path / "map.json").read_bytes() == (out / "map.json").read_bytes()


@pytest.mark.slow
def test_budget_then_resume_with_a_larger_one_gives_the_same_map(dead_end_run, tmp_path):
    out, s = dead_end_run
    part = tmp_path / "part"
    s1 = explore_world("dead_end", 0, part, progress=False, max_steps=5)
    assert s1["exit_reason"] == "budget" and s1["moves"] == 5
    assert json.loads((part / "run.json").read_text())["exit_reason"] == "budget"
    s2 = explore_world("dead_end", 0, part, progress=False)
    assert s2["exit_reason"] == "complete" and s2["moves"] == s["moves"]
    assert (part / "map.json").read_bytes() == (out / "map.json").read_bytes()


@pytest.mark.slow
def test_killed_with_sigkill_at_a_random_step_resumes_to_the_same_map(dead_end_run, tmp_path):
    out, s = dead_end_run
    k = int(np.random.default_rng(13).integers(3, s["moves"] - 3))
    run = tmp_path / "killed"
    cmd = [sys.executable, "-m", "mhmap.cli", "explore", "--world", "dead_end", "--out", str(run)]
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    ck, t0, moves = run / CHECKPOINT, time.time(), 0
    try:
        while time.time() - t0 < 240 and p.poll() is None:
            if ck.exists():
                try:
                    moves = len(pickle.loads(ck.read_bytes())["explorer"].steps)
                except Exception:       # caught between write and rename: read again
                    moves = 0
                if moves >= k:
                    break
            time.sleep(0.02)
        assert p.poll() is None, "the exploration finished before it could be killed"
        os.kill(p.pid, signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
    assert moves >= k and not (run / FINAL_STATE).exists()
    assert json.loads((run / "run.json").read_text())["status"] == "running"     # it died mid-run
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    info = json.loads((run / "run.json").read_text())
    assert info["exit_reason"] == "complete" and info["resumed_at"] >= k
    assert (run / "map.json").read_bytes() == (out / "map.json").read_bytes()


@pytest.mark.slow
def test_navigates_from_the_final_state_to_the_far_end(dead_end_run, tmp_path):
    out, _ = dead_end_run
    terms = map_terminals(out)
    # the exploration ended with the head at the far wall (x = 3): go to the other end, tail first
    far = min(terms, key=lambda t: t[0])
    r = navigate_run(out, tmp_path / "nav", target=far, max_steps=40, progress=False)
    assert r["exit_reason"] == "arrived" and r["moves"] >= 3 and r["lead"] == "tail"
    assert r["arrival_error"] <= 0.5 and r["believed_error"] <= 0.5
    info = json.loads((tmp_path / "nav" / "run.json").read_text())
    assert info["command"] == "navigate" and info["exit_reason"] == "arrived"
    assert np.allclose(info["navigation"]["target"], far)
    rows = read_trajectory(tmp_path / "nav" / "trajectory.csv")
    assert len(rows) == 2 * sum(1 for st in info["steps"] if st["status"] != "stalled")
    # the exploration's own state is untouched (every trip starts from it)
    assert map_terminals(out) == terms


def test_bad_input_is_refused_before_any_work(tmp_path, dead_end_run):
    with pytest.raises(UserError, match="body"):
        explore_world("dead_end", 0, tmp_path / "a", body="wheels", progress=False)
    with pytest.raises(UserError, match="pf or junction"):
        explore_world("dead_end", 0, tmp_path / "b", mapper="naive", progress=False)
    with pytest.raises(UserError, match="max-steps"):
        explore_world("dead_end", 0, tmp_path / "c", max_steps=-1, progress=False)
    assert not any((tmp_path / d).exists() for d in "abc")
    with pytest.raises(UserError, match="no finished exploration"):
        navigate_run(tmp_path, tmp_path / "n", target=(0.0, 0.0))
    out, _ = dead_end_run
    with pytest.raises(UserError, match="terminals 0..1"):
        navigate_run(out, tmp_path / "n2", terminal=7)
    with pytest.raises(UserError, match="exactly one"):
        navigate_run(out, tmp_path / "n3")


def test_cli_explore_and_navigate_report_one_line(tmp_path, dead_end_run):
    from mhmap.cli import main
    assert main(["explore", "--world", "dead_end", "--body", "kinematic", "--max-steps", "2", "--out", str(tmp_path / "x")]) == 0
    assert json.loads((tmp_path / "x" / "run.json").read_text())["exit_reason"] == "budget"
    assert main(["navigate", str(tmp_path / "nowhere"), "--to", "0", "0", "--out", str(tmp_path / "n")]) == 2

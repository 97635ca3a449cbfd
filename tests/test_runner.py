"""The sweep runner (issue 15): rows, reuse, error rows, and the dask backend matching joblib."""
import json

import pytest

from experiments.runner import (SweepError, Task, passed, read_rows, run_sweep, save_summary_figure,
                                summary_markdown, synth_task)

TINY = [Task("straight", s, "nominal", "junction", cls="builtin", params={"max_nodes": 3}) for s in (0, 1)]


def cheap(task, run_dir):
    if task.seed == 13:
        raise RuntimeError("bad luck")
    return {"coverage": 0.9 + task.seed / 100, "topology_ok": True, "centreline_error": 0.05}


def strip(rows):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_rows_appended_and_reused(tmp_path):
    table = tmp_path / "t.jsonl"
    tasks = [Task("w", s, "c", "m", cls="k") for s in (1, 13, 2)]
    rows = run_sweep(tasks, cheap, table, progress=False, backend="sequential")
    assert [r["seed"] for r in rows] == [1, 13, 2]
    assert rows[0]["status"] == "done" and rows[0]["exit_reason"] == "complete" and rows[0]["class"] == "k"
    assert rows[1]["status"] == "error" and "RuntimeError: bad luck" in rows[1]["exit_reason"]
    assert len(table.read_text().splitlines()) == 3
    # reused: a function that would fail is never called for the rows already in the file
    again = run_sweep(tasks + [Task("w", 3, "c", "m")], lambda t, d: {"coverage": 1.0} if t.seed == 3 else 1 / 0,
                      table, progress=False, backend="sequential")
    assert strip(again[:3]) == strip(rows) and again[3]["coverage"] == 1.0
    assert len(read_rows(table)) == 4
    md = summary_markdown(again)
    assert "| c | k | m | 3 | 2/3 |" in md
    assert save_summary_figure(again, tmp_path / "s.png").stat().st_size > 1000


def test_bad_inputs(tmp_path):
    with pytest.raises(SweepError, match="duplicate tasks"):
        run_sweep([Task("w", 1), Task("w", 1)], cheap, tmp_path / "a.jsonl", progress=False)
    (tmp_path / "b.jsonl").write_text('{"key": "x"}\nnot json\n')
    with pytest.raises(SweepError, match=r"b.jsonl:2: not a JSON row"):
        run_sweep([Task("w", 1)], cheap, tmp_path / "b.jsonl", progress=False)
    with pytest.raises(SweepError, match="unknown backend 'spark'"):
        run_sweep([Task("w", 1)], cheap, tmp_path / "c.jsonl", backend="spark", progress=False)


def test_passed():
    ok = {"status": "done", "topology_ok": True, "coverage": 0.95, "centreline_error": 0.08}
    assert passed(ok)
    assert not passed({**ok, "coverage": 0.85}) and not passed({**ok, "centreline_error": 0.12})
    assert not passed({**ok, "topology_ok": False}) and not passed({**ok, "status": "error"})
    drifted = {**ok, "coverage": 0.7, "aligned_topology_ok": True, "aligned_coverage": 0.97, "aligned_centreline_error": 0.05}
    assert not passed(drifted) and passed(drifted, "aligned_") and not passed(ok, "aligned_")
    md = summary_markdown([{**drifted, "condition": "c", "class": "k", "mapper": "m"}])
    assert "| c | k | m | 1 | 0/1 | 1/1 |" in md
    assert "| c | k | m | 1 | 1/1 | — |" in summary_markdown([{**ok, "condition": "c", "class": "k", "mapper": "m"}])


@pytest.mark.slow
def test_dask_local_cluster_gives_the_joblib_rows(tmp_path):
    import distributed   # a dev dependency (pyproject): missing is a failure, not a skip
    local = run_sweep(TINY, synth_task, tmp_path / "joblib" / "t.jsonl", n_jobs=2, progress=False)
    assert all(r["status"] == "done" for r in local), [r.get("exit_reason") for r in local]
    assert local[0]["nodes"] == 3 and local[0]["topology_ok"]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        remote = run_sweep(TINY, synth_task, tmp_path / "dask" / "t.jsonl", backend="dask",
                           scheduler=cl.scheduler_address, progress=False)
    assert strip(remote) == strip(local)
    assert json.loads((tmp_path / "dask" / "t.jsonl").read_text().splitlines()[0])["world"] == "straight"


SLOW_SWEEP = """
import os, sys, time
sys.path.insert(0, {root!r})
from pathlib import Path
from experiments.runner import Task, run_sweep

def slow(task, run_dir):
    Path({marks!r}, f"{{os.getpid()}}").write_text("started")
    time.sleep(60)
    return {{}}

if __name__ == "__main__":
    run_sweep([Task("w", s, "c", "m") for s in range(4)], slow, {table!r}, n_jobs=2, progress=False)
"""


def test_sigterm_stops_the_sweep_and_its_workers(tmp_path):
    """A sweep killed with SIGTERM (pkill's default) takes its loky workers with it instead of
    leaving them computing, and exits."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path
    marks = tmp_path / "marks"
    marks.mkdir()
    script = tmp_path / "sweep.py"
    script.write_text(SLOW_SWEEP.format(root=str(Path(__file__).resolve().parents[1]), marks=str(marks),
                                        table=str(tmp_path / "rows.jsonl")))
    def alive(pid):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True
    err = tmp_path / "stderr.txt"
    with open(err, "wb") as fh:            # a file, not a pipe: a surviving worker would hold a pipe open
        proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.DEVNULL, stderr=fh)
    workers = []
    try:
        t0 = time.time()
        while len(list(marks.iterdir())) < 2 and time.time() - t0 < 60:
            time.sleep(0.2)
        workers = [int(p.name) for p in marks.iterdir()]
        assert len(workers) == 2 and proc.pid not in workers
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        t1 = time.time()
        while any(alive(w) for w in workers) and time.time() - t1 < 15:
            time.sleep(0.2)
        assert not any(alive(w) for w in workers)
        assert proc.returncode != 0 and b"SweepTerminated" in err.read_bytes()
    finally:
        for w in workers:
            if alive(w):
                os.kill(w, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()

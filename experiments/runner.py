"""One sweep runner for the experiments (issue 15): worlds × seeds × conditions × mappers.

Each run is an independent task: a ``Task`` and a task function ``fn(task, run_dir) -> dict``
(typically: make the experience, map it, score it with ``sim.evaluate``). ``run_sweep``

* reads the table file (JSONL, one row per run) and reuses every row already there — a killed
  sweep resumes where it stopped; delete a row (or the file) to redo a run;
* runs the rest through joblib: its process pool (``backend="loky"``, ``n_jobs`` workers) by
  default, or joblib's dask backend on a ``distributed`` cluster (``backend="dask"``, a
  ``scheduler`` address, or an in-process ``LocalCluster`` when none is given);
* appends each row to the table as it finishes (a tqdm bar counts the runs) — a row is the
  task's identity (world, class, seed, condition, mapper), the function's metrics, the wall
  time, ``status`` (``done`` | ``error``) and ``exit_reason``; a run that raises becomes an
  ``error`` row, it does not stop the sweep;
* returns the rows in task order. ``summary_markdown`` and ``save_summary_figure`` turn them
  into a table grouped by condition × class × mapper and one figure.

    python -m experiments.runner bench [--runs 6]      # runs per minute, 1 vs 2 local workers
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

PASS_COVERAGE = 0.9      # issue 15's pass: topology right, coverage ≥ 0.9, centreline ≤ 0.10 m
PASS_CENTRELINE = 0.10


class SweepError(ValueError):
    """A sweep that cannot start (bad backend, unreadable table); says what and where."""


@dataclass(frozen=True)
class Task:
    """One run: a world (built-in name or file path) × seed × condition × mapper; ``params``
    carries anything else the task function needs (JSON-able)."""
    world: str
    seed: int
    condition: str = "nominal"
    mapper: str = "pf"
    cls: str = ""
    params: dict = field(default_factory=dict, hash=False, compare=False)

    @property
    def key(self) -> str:
        return f"{self.condition}__{Path(self.world).stem}__{self.mapper}__s{self.seed}"

    def identity(self) -> dict:
        return {"key": self.key, "world": Path(self.world).stem, "class": self.cls, "seed": self.seed,
                "condition": self.condition, "mapper": self.mapper}


def json_lines(path, error=None, hint: str = ""):
    """(line number, object) of each non-blank line of a JSON-lines file; a line that is not
    JSON raises ``error`` (default :class:`SweepError`) naming the file and the line."""
    for n, line in enumerate(Path(path).read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            r = json.loads(line)
        except json.JSONDecodeError as exc:
            raise (error or SweepError)(f"{path}:{n}: not a JSON row ({exc.msg}){hint}") from None
        yield n, r


def read_rows(table) -> dict:
    """Rows of a table file by key (the last row of a key wins); a missing file is empty."""
    table = Path(table)
    rows = {}
    if not table.exists():
        return rows
    for n, r in json_lines(table, SweepError, "; fix or delete the line"):
        if "key" not in r:
            raise SweepError(f"{table}:{n}: row has no 'key' (a table written before experiments.runner? "
                             f"use a new --out or delete {table.name})")
        rows[r["key"]] = r
    return rows


def run_task(fn: Callable, task: Task, root) -> dict:
    """Run one task in ``root``/runs/<key> and return its row (never raises)."""
    t0 = time.perf_counter()
    row = task.identity()
    try:
        out = fn(task, Path(root) / "runs" / task.key) or {}
        row.update(out)
        row.setdefault("status", "done")
        row.setdefault("exit_reason", "complete")
    except Exception as exc:  # one broken run must not lose the sweep
        row.update(status="error", exit_reason=f"{type(exc).__name__}: {exc}",
                   traceback=traceback.format_exc(limit=4))
    row.update(task.identity())          # the task's identity wins over the function's keys
    row["wall_s"] = round(time.perf_counter() - t0, 2)
    return row


def _parallel(backend: str, n_jobs: int, scheduler: str | None):
    """(joblib.Parallel, a context to run it in, a closer)."""
    import contextlib
    import joblib
    if backend in ("loky", "multiprocessing", "threading", "sequential"):
        return joblib.Parallel(n_jobs=n_jobs, backend=backend, return_as="generator_unordered"), contextlib.nullcontext(), None
    if backend != "dask":
        raise SweepError(f"runner: unknown backend {backend!r} (loky, threading, sequential, dask)")
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SweepError("runner: --backend dask needs the 'distributed' package (pip install 'dask[distributed]')") from None
    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except OSError as exc:
            raise SweepError(f"runner: cannot reach the dask scheduler at {scheduler!r} ({exc})") from None
    else:
        client = Client(LocalCluster(n_workers=max(n_jobs, 1), threads_per_worker=1, processes=True))
    par = joblib.Parallel(n_jobs=-1, return_as="generator_unordered")
    def close():
        cluster = client.cluster if not scheduler else None
        client.close()
        if cluster is not None:
            cluster.close()
    return par, joblib.parallel_config(backend="dask"), close


class SweepTerminated(KeyboardInterrupt):
    """SIGTERM reached the sweep: raised in the main thread so that joblib stops its workers
    (as for Ctrl-C); the rows written so far stay in the table."""


@contextlib.contextmanager
def _terminate_on_sigterm():
    """SIGTERM as :class:`SweepTerminated` while the sweep runs (the default handler kills the
    main process at once and leaves loky's workers computing their tasks: seen in session 20,
    two benchmarks then measured both cores busy)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    def stop(signum, frame):
        raise SweepTerminated(f"signal {signum}")
    old = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _kill_loky_workers() -> None:
    from joblib.externals.loky import get_reusable_executor
    get_reusable_executor().shutdown(wait=True, kill_workers=True)


def run_sweep(tasks: list, fn: Callable, table, n_jobs: int = 1, backend: str = "loky",
              scheduler: str | None = None, progress: bool = True) -> list:
    """Run every task not already in ``table`` (JSONL) and return all rows in task order."""
    from joblib import delayed
    from tqdm import tqdm
    table = Path(table)
    table.parent.mkdir(parents=True, exist_ok=True)
    keys = [t.key for t in tasks]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise SweepError(f"runner: duplicate tasks {dup[:3]} (world, seed, condition, mapper must differ)")
    rows = read_rows(table)
    todo = [t for t in tasks if t.key not in rows]
    if todo:
        par, ctx, close = _parallel(backend, n_jobs, scheduler)
        try:
            with _terminate_on_sigterm(), ctx, open(table, "a") as fh, \
                    tqdm(total=len(tasks), initial=len(tasks) - len(todo), unit="run", disable=not progress,
                         desc=table.stem) as bar:
                for row in par(delayed(run_task)(fn, t, table.parent) for t in todo):
                    rows[row["key"]] = row
                    fh.write(json.dumps(row, default=_json_default) + "\n")
                    fh.flush()
                    bar.update(1)
        except SweepTerminated:
            if backend == "loky":
                _kill_loky_workers()
            raise
        finally:
            if close:
                close()
    return [rows[k] for k in keys]


def _json_default(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)


def passed(r: dict, reading: str = "") -> bool:
    """Topology right, coverage ≥ 0.9 and centreline ≤ 0.10 m: the strict reading, or with
    ``reading="aligned_"`` the same after the rigid fit of the node poses (``sim.evaluate``)."""
    cl = r.get(reading + "centreline_error")
    return bool(r.get("status", "done") == "done" and r.get(reading + "topology_ok")
                and (r.get(reading + "coverage") or 0) >= PASS_COVERAGE
                and cl is not None and not (isinstance(cl, float) and math.isnan(cl)) and cl <= PASS_CENTRELINE)


def _mean(rs, k):
    v = [r.get(k) for r in rs if isinstance(r.get(k), (int, float)) and not isinstance(r.get(k), bool)]
    v = [x for x in v if not math.isnan(x)]
    return float(np.mean(v)) if v else math.nan


def groups(rows: list, by=("condition", "class", "mapper")) -> dict:
    out: dict = {}
    for r in rows:
        out.setdefault(tuple(r.get(k, "") for k in by), []).append(r)
    return out


def summary_markdown(rows: list, by=("condition", "class", "mapper")) -> str:
    """Markdown table: runs, pass rate (topology right, coverage ≥ 0.9, centreline ≤ 0.10 m),
    the same in the aligned reading (``passed(r, "aligned_")``; — for rows scored before it),
    topology right, mean coverage, centreline error, ATE and wall time, per group and overall."""
    head = ("| " + " | ".join(by) + " | runs | pass | aligned pass | topology right | coverage | centreline error [m] "
            "| ATE [m] | errors | wall [s] |")
    lines = [head, "|" + "---|" * (len(by) + 9)]
    def line(label, rs):
        n = len(rs)
        al = f"{sum(passed(r, 'aligned_') for r in rs)}/{n}" if any("aligned_coverage" in r for r in rs) else "—"
        return (f"| {label} | {n} | {sum(map(passed, rs))}/{n} | {al} | {sum(bool(r.get('topology_ok')) for r in rs)}/{n} | "
                f"{_mean(rs, 'coverage'):.3f} | {_mean(rs, 'centreline_error'):.3f} | {_mean(rs, 'ate'):.3f} | "
                f"{sum(r.get('status') != 'done' for r in rs)} | {_mean(rs, 'wall_s'):.1f} |")
    for g, rs in sorted(groups(rows, by).items()):
        lines.append(line(" | ".join(map(str, g)), rs))
    for c, rs in sorted(groups(rows, ("condition",)).items()):
        lines.append(line(" | ".join([f"**{c[0]}**"] + ["all"] * (len(by) - 1)), rs))
    return "\n".join(lines)


def save_summary_figure(rows: list, path, by=("condition", "class", "mapper"), title: str = "") -> Path:
    """Bars of pass rate and mean coverage per group."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    gs = sorted(groups(rows, by).items())
    labels = ["\n".join(map(str, g)) for g, _ in gs]
    x = np.arange(len(gs))
    fig, ax = plt.subplots(figsize=(max(5, 0.9 * len(gs) + 2), 4))
    ax.bar(x - 0.2, [np.mean([passed(r) for r in rs]) for _, rs in gs], 0.4, label="pass rate")
    ax.bar(x + 0.2, [np.nan_to_num(_mean(rs, "coverage")) for _, rs in gs], 0.4, label="mean coverage")
    ax.axhline(PASS_COVERAGE, color="k", lw=0.8, ls="--")
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8)
    ax.set_title(title or f"{len(rows)} runs", fontsize=9)
    return save_figure(fig, path)


def save_figure(fig, path) -> Path:
    """Lay out, write (folders made) and close a matplotlib figure; returns the path."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def add_backend_args(ap: argparse.ArgumentParser) -> None:
    """The runner's command-line options, shared by the experiments that use it."""
    ap.add_argument("--n-jobs", type=int, default=1, help="local worker processes (joblib) or LocalCluster workers")
    ap.add_argument("--backend", default="loky", choices=["loky", "dask", "sequential"],
                    help="loky: joblib's local process pool; dask: joblib's dask backend")
    ap.add_argument("--scheduler", default=None, help="dask scheduler address, e.g. tcp://10.0.0.5:8786 (with --backend dask)")


def add_set_args(ap: argparse.ArgumentParser) -> None:
    """``--set SECTION.KEY=VALUE`` (repeatable) of an experiment: one configuration override for
    every run, as ``mhmap explore --set``."""
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override one configuration key for every run (as `mhmap explore --set`)")


def config_of_sets(ap: argparse.ArgumentParser, sets):
    """The default configuration with ``sets`` applied; a bad key or value is a usage error of
    ``ap``, raised before any run."""
    from mhmap.config import MhmapConfig
    from mhmap.config_io import apply_sets
    from mhmap.errors import UserError
    try:
        return apply_sets(MhmapConfig(), sets)
    except UserError as e:
        ap.error(str(e))


# --------------------------------------------------------------------------- small synthetic task
def synth_task(task: Task, run_dir: Path) -> dict:
    """A route-planned synthetic experience of ``task.world`` mapped by ``task.mapper`` and scored
    by ``sim.evaluate``; ``params``: joint_noise, motion_scale, max_nodes, particles."""
    import logging
    import dataclasses
    from mhmap.config import MhmapConfig
    from mhmap.pipeline import MappingPipeline
    from sim.evaluate import evaluate
    from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticSource
    logging.getLogger("mhmap").setLevel(logging.WARNING)
    p = task.params
    cfg = MhmapConfig()
    if p.get("particles"):
        cfg = dataclasses.replace(cfg, filter=dataclasses.replace(cfg.filter, n_particles=int(p["particles"])))
    exp = SyntheticSource(task.world, seed=task.seed, joint_noise=float(p.get("joint_noise", 0.0)),
                          motion_noise=np.asarray(DEFAULT_MOTION_NOISE) * float(p.get("motion_scale", 1.0))
                          ).run("explore", max_nodes=p.get("max_nodes"))
    MappingPipeline(cfg, task.mapper, task.seed, command="runner").run(exp, run_dir, progress=False)
    r = evaluate(run_dir, task.world)
    r.pop("run", None)
    return r


def bench(runs: int = 6, max_nodes: int = 12, out=None) -> dict:
    """Runs per minute with 1 and 2 local workers on ``runs`` small synthetic runs (T_side,
    junction mapper, ``max_nodes`` nodes each). With 1 worker joblib runs in this process."""
    import tempfile
    tasks = [Task("T_side_junction", s, "bench", "junction", params={"max_nodes": max_nodes}) for s in range(runs)]
    res = {}
    warm = [Task("T_side_junction", 100 + s, "warm", "junction", params={"max_nodes": max_nodes}) for s in range(2)]
    with tempfile.TemporaryDirectory() as tmp:
        # warm the numba cache, and start the (reused) 2-process pool, so neither figure pays for it
        run_sweep(warm, synth_task, Path(tmp) / "warm1.jsonl", n_jobs=1, progress=False)
        run_sweep(warm, synth_task, Path(tmp) / "warm2.jsonl", n_jobs=2, progress=False)
        for n in (1, 2):
            t0 = time.perf_counter()
            rows = run_sweep(tasks, synth_task, Path(tmp) / f"w{n}.jsonl", n_jobs=n, progress=False)
            dt = time.perf_counter() - t0
            res[n] = {"seconds": round(dt, 1), "runs_per_min": round(60 * len(rows) / dt, 2),
                      "errors": sum(r["status"] != "done" for r in rows)}
    res["ratio"] = round(res[2]["runs_per_min"] / res[1]["runs_per_min"], 2)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("bench", help="runs per minute with 1 vs 2 local workers")
    b.add_argument("--runs", type=int, default=6)
    b.add_argument("--max-nodes", type=int, default=12)
    a = ap.parse_args(argv)
    r = bench(a.runs, a.max_nodes)
    print(f"1 worker: {r[1]['runs_per_min']} runs/min ({r[1]['seconds']} s); 2 workers: {r[2]['runs_per_min']} "
          f"runs/min ({r[2]['seconds']} s); ratio {r['ratio']}x; errors {r[1]['errors']}/{r[2]['errors']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

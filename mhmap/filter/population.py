"""The per-node record of the hypothesis population (issue 6: everything needed to inspect how
the filter reached its map): particles, weights, ESS, resampling, branch grids, map hypotheses,
which survived and why the others were dropped.

Stored as ``population.jsonl`` in the run directory: one JSON object per node, appended and
flushed as the run goes (a killed run keeps every finished node). Floats are rounded to 6
decimals so the file is compact and byte-stable.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterator

import numpy as np

FILENAME = "population.jsonl"


def _clean(o: Any) -> Any:
    if type(o) is float:     # plain floats first: a record is thousands of them, last in the chain below
        return round(o, 6) if math.isfinite(o) else (None if o != o else ("inf" if o > 0 else "-inf"))
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    if isinstance(o, (np.bool_, bool)):
        return bool(o)
    if isinstance(o, (np.integer, int)):
        return int(o)
    if isinstance(o, (np.floating, float)):
        v = float(o)
        if not np.isfinite(v):
            return None if np.isnan(v) else ("inf" if v > 0 else "-inf")
        return round(v, 6)
    return o


def record_line(rec: dict) -> str:
    return json.dumps(_clean(rec), separators=(",", ":"), sort_keys=True)


class PopulationLog:
    """Appends one record per node to ``<run_dir>/population.jsonl`` (or keeps them in memory
    when ``path`` is None)."""

    def __init__(self, path=None):
        self.path = None if path is None else Path(path)
        self.records: list[dict] = []
        if self.path is not None:
            if self.path.is_dir() or self.path.suffix == "":
                self.path = self.path / FILENAME
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text("")

    def append(self, rec: dict) -> None:
        if "node" not in rec:
            raise ValueError("population record needs a 'node' field")
        line = record_line(rec)
        self.records.append(json.loads(line))
        if self.path is not None:
            with open(self.path, "a") as fh:
                fh.write(line + "\n")


def load_population(path) -> list[dict]:
    """All node records of a run directory (or a population.jsonl path)."""
    p = Path(path)
    if p.is_dir():
        p = p / FILENAME
    if not p.exists():
        raise FileNotFoundError(f"{p}: no population record (was the run made with --mapper pf?)")
    out = []
    for k, line in enumerate(p.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{p}:{k}: not a JSON record ({exc})") from None
    return out


def iter_particles(records) -> Iterator[tuple[int, dict]]:
    """(node, particle) pairs over all records (a flat view for plotting)."""
    for r in records:
        for p in r.get("particles", []):
            yield r["node"], p

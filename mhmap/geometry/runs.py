"""Runs of True in a boolean sequence: the one helper behind contiguity (6.2.2 / 8.10.5), the
reference poses' rigid stretch (4.3), corner runs of the gait (5.11) and a divergence's far tip
run (7.2.3)."""
from __future__ import annotations

import numpy as np


def true_runs(mask) -> list[tuple[int, int]]:
    """(start, stop) of every run of True in ``mask``, in order, ``stop`` exclusive."""
    m = np.concatenate(([False], np.asarray(mask, bool).reshape(-1), [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.nonzero(d == 1)[0].tolist(), np.nonzero(d == -1)[0].tolist()))


def longest_run(mask) -> int:
    """Length of the longest run of True (0 if none)."""
    return max((b - a for a, b in true_runs(mask)), default=0)


def longest_run_indices(mask) -> np.ndarray:
    """Indices of the longest run of True, the first one on ties; empty if none."""
    best = (0, 0)
    for a, b in true_runs(mask):
        if b - a > best[1] - best[0]:
            best = (a, b)
    return np.arange(best[0], best[1])


def leading_run(mask) -> int:
    """Length of the run of True that starts the sequence (0 if it starts False)."""
    runs = true_runs(mask)
    return runs[0][1] if runs and runs[0][0] == 0 else 0

"""Weights, effective sample size and systematic resampling of the particle filter
(section 8.14.1, steps 5–6).

Step 6 of 8.14.1 resamples "according to the probability distribution"; resampling every step
throws away diversity for nothing when the weights are nearly uniform, so the filter resamples
only when the effective sample size ESS = 1 / Σ wᵢ² falls below ``FilterConfig.ess_fraction · N``
(the usual rule; the dissertation does not fix one). Systematic resampling uses one uniform draw
from the caller's Generator: the number of copies of particle i is ⌊N·Wᵢ⌋ or ⌈N·Wᵢ⌉ with
expectation N·wᵢ, so the weight distribution is preserved in expectation with low variance.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ..errors import MhmapError


class WeightError(MhmapError, ValueError):
    pass


def normalize_log_weights(log_w) -> np.ndarray:
    """Normalized weights from log weights (−inf allowed). All −inf → uniform over all."""
    lw = np.asarray(log_w, float).reshape(-1)
    if lw.size == 0:
        raise WeightError("normalize_log_weights: no particles")
    if np.any(np.isnan(lw)) or np.any(lw == np.inf):
        raise WeightError(f"normalize_log_weights: log weights must be finite or -inf, got {lw[~np.isfinite(lw)][:3]}")
    m = lw.max()
    if m == -np.inf:
        return np.full(lw.size, 1.0 / lw.size)
    w = np.exp(lw - m)
    return w / w.sum()


def check_weights(weights) -> np.ndarray:
    w = np.asarray(weights, float).reshape(-1)
    if w.size == 0:
        raise WeightError("no particles")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise WeightError("weights must be finite and non-negative")
    s = w.sum()
    if s <= 0:
        raise WeightError("weights sum to zero")
    return w / s


def effective_sample_size(weights) -> float:
    """ESS = 1 / Σ wᵢ² of the normalized weights (1 … N)."""
    w = check_weights(weights)
    return float(1.0 / np.sum(w * w))


def systematic_resample(weights, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Indices of ``n`` (default len(weights)) particles drawn systematically: one offset
    U ~ [0, 1/n), positions U + k/n, each taking the particle whose cumulative weight covers it."""
    w = check_weights(weights)
    n = w.size if n is None else int(n)
    if n <= 0:
        raise WeightError(f"systematic_resample: n must be positive, got {n}")
    positions = (rng.random() + np.arange(n)) / n
    cum = np.cumsum(w)
    cum[-1] = 1.0
    return np.searchsorted(cum, positions, side="right").clip(0, w.size - 1)


@dataclass(frozen=True)
class ResampleOutcome:
    indices: np.ndarray      # (N,) parent of each new particle (identity when not resampled)
    weights: np.ndarray      # (N,) weights after the step (uniform when resampled)
    ess: float               # ESS before resampling
    resampled: bool


def maybe_resample(weights, rng: np.random.Generator, ess_fraction: float) -> ResampleOutcome:
    """Resample systematically when ESS < ess_fraction · N; otherwise keep particles and weights.

    The Generator is advanced only when resampling happens."""
    if not 0.0 <= ess_fraction <= 1.0:
        raise WeightError(f"ess_fraction must be in [0, 1], got {ess_fraction}")
    w = check_weights(weights)
    ess = effective_sample_size(w)
    if ess < ess_fraction * w.size:
        idx = systematic_resample(w, rng)
        return ResampleOutcome(idx, np.full(w.size, 1.0 / w.size), ess, True)
    return ResampleOutcome(np.arange(w.size), w, ess, False)

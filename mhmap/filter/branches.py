"""Branch-location particles (section 8.15).

When a pose diverges and a child skeleton B is created off a parent skeleton A, each pose
particle i places the divergence point at its own arc u′ᵢ on A. The branch point is searched in
the 1-D u-space of A only (its angle is a by-product of the skeleton, 8.15): u-space is cut into
global bins of width ``bin_width``, and particle i tracks the ``n_bins`` (11) bins centred on the
bin of u′ᵢ — 40 × 11 hypotheses by default. Because the bins are global, particles whose windows
overlap share bins; the grid keeps each distinct bin once (:attr:`BranchGrid.unique`) so it is
evaluated once, and the number of evaluations is bounded by the number of bins on A.

Each distinct location is scored by the overlap of the child's full medial axis on the parent
with the child rigidly moved so its branch point sits at that location (8.15: "Evaluation cost =
matchCount * overlapSum"). We read overlapSum as closeness: each matched pair contributes
(D − d)/D ∈ (0, 1], so the score is matchCount × (1 − mean distance / D) — more matched points,
closer, is better; a location where child and parent do not overlap scores 0 (unlikely, 8.15).
Each particle's belief over its 11 bins is its row of scores normalized. A later observation of
the junction (a new member of the child skeleton) re-scores the same distinct locations: the
belief concentrates on the consistent site, and pose particles whose window lacks it lose weight.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from ..errors import MhmapError


class BranchGridError(MhmapError, ValueError):
    pass


def branch_score(n_matches: int, overlap_mean: float, match_dist: float) -> float:
    """8.15 score of one location: matchCount × normalized closeness (see module doc)."""
    if n_matches <= 0 or not np.isfinite(overlap_mean):
        return 0.0
    return float(n_matches) * max(0.0, 1.0 - overlap_mean / match_dist)


@dataclass
class BranchGrid:
    """The branch-location grid of one child skeleton across all pose particles.

    ``bins[i, k]`` is the global bin index of slot k of particle i; ``unique`` the distinct bins
    (sorted) and ``inverse[i, k]`` the position of ``bins[i, k]`` in ``unique``."""
    child: int
    parent: int
    bin_width: float
    parent_length: float
    bins: np.ndarray
    unique: np.ndarray
    inverse: np.ndarray
    scores: np.ndarray | None = None        # (U,) score of each distinct location
    n_evaluations: int = 0                  # how many times score_fn ran (all calls)
    history: list = field(default_factory=list)   # score vectors of successive evaluations

    @property
    def n_particles(self) -> int:
        return self.bins.shape[0]

    def arcs(self, bins=None) -> np.ndarray:
        """Arc length [m] on the parent of bin centres (clamped to the parent)."""
        b = self.unique if bins is None else np.asarray(bins)
        return np.clip(b * self.bin_width, 0.0, self.parent_length)

    def evaluate(self, score_fn: Callable[[float], float]) -> np.ndarray:
        """Score every distinct location once with ``score_fn(arc)``; returns (U,) scores."""
        s = np.array([float(score_fn(float(a))) for a in self.arcs()], float)
        if np.any(~np.isfinite(s)) or np.any(s < 0):
            raise BranchGridError(f"branch {self.child}: scores must be finite and >= 0")
        self.n_evaluations += len(s)
        self.scores = s
        self.history.append(s.copy())
        return s

    def row_scores(self) -> np.ndarray:
        if self.scores is None:
            raise BranchGridError(f"branch {self.child}: grid not evaluated yet")
        return self.scores[self.inverse]

    def row_probabilities(self) -> np.ndarray:
        """(P, n_bins) each particle's belief over its own bins (uniform for an all-zero row)."""
        r = self.row_scores()
        tot = r.sum(axis=1, keepdims=True)
        uni = np.full_like(r, 1.0 / r.shape[1])
        return np.where(tot > 0, r / np.where(tot > 0, tot, 1.0), uni)

    def particle_likelihood(self) -> np.ndarray:
        """(P,) how well each particle's window explains the child: its best slot's score over
        the best score of all distinct locations (1 for the particle holding the best site)."""
        r = self.row_scores()
        top = self.scores.max() if self.scores is not None and len(self.scores) else 0.0
        if top <= 0:
            return np.ones(r.shape[0])
        return r.max(axis=1) / top

    def best_bin(self, particle: int | None = None) -> int:
        """Global bin index of the best location (of one particle's window, or overall)."""
        if self.scores is None:
            raise BranchGridError(f"branch {self.child}: grid not evaluated yet")
        if particle is None:
            return int(self.unique[int(np.argmax(self.scores))])
        row = self.row_scores()[particle]
        return int(self.bins[particle, int(np.argmax(row))])

    def belief(self) -> tuple[np.ndarray, np.ndarray]:
        """(arcs, probability) of the population's branch-location distribution: each particle's
        row probabilities weighted equally, summed per distinct bin."""
        p = self.row_probabilities()
        acc = np.zeros(len(self.unique))
        np.add.at(acc, self.inverse.ravel(), p.ravel() / p.shape[0])
        return self.arcs(), acc

    def select(self, indices) -> "BranchGrid":
        """The grid of the resampled population (rows of the chosen parents)."""
        idx = np.asarray(indices, int)
        g = make_grid_from_bins(self.child, self.parent, self.bins[idx], self.bin_width, self.parent_length)
        if self.scores is not None:
            pos = np.searchsorted(self.unique, g.unique)
            g.scores = self.scores[pos]
        g.n_evaluations = self.n_evaluations
        g.history = list(self.history)
        return g

    def to_record(self) -> dict:
        arcs, prob = self.belief() if self.scores is not None else (self.arcs(), None)
        return {"child": self.child, "parent": self.parent, "bin_width": self.bin_width,
                "unique_bins": self.unique.tolist(), "arcs": arcs.tolist(),
                "scores": None if self.scores is None else self.scores.tolist(),
                "belief": None if prob is None else prob.tolist(),
                "particle_bins": self.bins.tolist(), "n_evaluations": self.n_evaluations}


def make_grid(child: int, parent: int, branch_arcs, parent_length: float, bin_width: float,
              n_bins: int = 11) -> BranchGrid:
    """Grid of ``n_bins`` locations around each particle's branch arc u′ᵢ [m] on the parent."""
    arcs = np.asarray(branch_arcs, float).reshape(-1)
    if arcs.size == 0:
        raise BranchGridError(f"branch {child}: no pose particles")
    if not np.all(np.isfinite(arcs)):
        raise BranchGridError(f"branch {child}: branch arcs must be finite")
    if not bin_width > 0 or not parent_length > 0:
        raise BranchGridError(f"branch {child}: bin_width ({bin_width}) and parent length ({parent_length}) must be > 0")
    if n_bins < 1:
        raise BranchGridError(f"branch {child}: n_bins must be >= 1, got {n_bins}")
    max_bin = int(np.floor(parent_length / bin_width + 1e-9))
    centres = np.clip(np.rint(arcs / bin_width).astype(int), 0, max_bin)
    return make_grid_from_bins(child, parent, windows(centres, n_bins, max_bin), bin_width, parent_length)


def windows(centres, n_bins: int, max_bin: int) -> np.ndarray:
    """(len(centres), n_bins): for each centre bin, ``n_bins`` consecutive bins centred on it,
    shifted to stay within [0, max_bin] when the parent is long enough (else all bins of the
    parent, the end ones repeated)."""
    lo = np.asarray(centres, int) - n_bins // 2
    if max_bin + 1 >= n_bins:
        return np.clip(lo, 0, max_bin + 1 - n_bins)[:, None] + np.arange(n_bins)
    return np.clip(lo[:, None] + np.arange(n_bins), 0, max_bin)


def make_grid_from_bins(child, parent, bins, bin_width, parent_length) -> BranchGrid:
    bins = np.asarray(bins, int)
    unique, inverse = np.unique(bins, return_inverse=True)
    return BranchGrid(child=child, parent=parent, bin_width=float(bin_width), parent_length=float(parent_length),
                      bins=bins, unique=unique, inverse=inverse.reshape(bins.shape))

"""Branch decisions (section 8.16): "skeleton map for each go/nogo branch decision; eliminate
options based on degenerate conditions".

When a node diverges from the map, the filter keeps both map hypotheses: one that *branches*
(a new child skeleton) and one that *localizes the node on an existing arm* (no new branch).
Each map hypothesis carries its share of the pose particles; evidence moves weight between them.
A hypothesis is eliminated only

* on **degenerate** evidence — a branch whose child overlaps its parent nowhere on the branch
  grid (score 0 everywhere: the child is not attached to the map), a no-branch fit that fails
  the 8.10.5 filter, a map whose regeneration fails; or
* on **improbable** evidence — its weight share stays below ``FilterConfig.improbable_weight``
  for ``improbable_nodes`` consecutive nodes; or when no particle of it survives resampling.

The last hypothesis is never discarded: if every hypothesis would go, the one of highest weight
share stays (recorded with the reason it would have been dropped).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..config import FilterConfig


@dataclass(frozen=True)
class Verdict:
    keep: list            # hypothesis ids kept
    dropped: list         # [{"hyp", "reason"}]
    low_counts: dict      # hyp -> consecutive improbable nodes after this one


def judge(shares: dict, low_counts: dict, degenerate: dict, cfg: FilterConfig = FilterConfig()) -> Verdict:
    """Decide which map hypotheses stay.

    ``shares``: hyp → weight share (hyps with no particle have share 0 and count as not
    surviving); ``low_counts``: hyp → consecutive improbable nodes so far; ``degenerate``:
    hyp → reason string for hyps with degenerate evidence this node."""
    if not shares:
        raise ValueError("judge: no hypotheses")
    new_low = {}
    drop = {}
    for h, s in shares.items():
        if h in degenerate:
            drop[h] = f"degenerate: {degenerate[h]}"
            continue
        if s <= 0.0:
            drop[h] = "no particle survived resampling"
            continue
        c = low_counts.get(h, 0) + 1 if s < cfg.improbable_weight else 0
        new_low[h] = c
        if c >= cfg.improbable_nodes:
            drop[h] = f"improbable: weight share < {cfg.improbable_weight} for {c} nodes"
    keep = [h for h in shares if h not in drop]
    if not keep:
        # the last hypothesis consistent with the data is never discarded
        last = max(shares, key=lambda h: (shares[h], -h))
        keep = [last]
        reason = drop.pop(last)
        new_low[last] = 0
        dropped = [{"hyp": h, "reason": r} for h, r in sorted(drop.items())]
        dropped.append({"hyp": last, "reason": f"kept as the last hypothesis (would be: {reason})", "kept": True})
        return Verdict(keep, dropped, new_low)
    return Verdict(sorted(keep), [{"hyp": h, "reason": r} for h, r in sorted(drop.items())],
                   {h: new_low.get(h, 0) for h in keep})

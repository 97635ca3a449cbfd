"""Back off before calling a dead end (5.11.1): a policy over the walk's planned actions.

A Front-Extend that stalls with a straight body is, from the joints alone, a dead end; but a head
that ran into the outer corner of an L bend stalls the same way (Bullet, L_left from starts moved
0.1-0.2 m along the pipe: every later step stalled identically). Before such a stall is taken as
final, the walk steps once the other way and approaches again, so that the head meets the walls
with a different posture. ``StallBackoff`` decides the next action from the planned one and the
statuses of the steps taken; it reads only step statuses and the brain's own pose estimate.
"""
from __future__ import annotations

import math

import numpy as np


class StallBackoff:
    """``after`` consecutive stalls in the planned direction (not tail catch-ups) → one step the
    other way; at most ``max_here`` back-offs until the estimated pose has moved ``reset`` m
    from where the first of them was triggered. ``after`` None = never (the plan as given)."""

    def __init__(self, after: int | None, max_here: int = 2, reset: float = 1.0):
        if after is not None and int(after) < 1:
            raise ValueError(f"StallBackoff: after must be >= 1 or None, got {after}")
        if int(max_here) < 0 or not (reset > 0 and math.isfinite(reset)):
            raise ValueError(f"StallBackoff: need max_here >= 0 and a positive reset, got {max_here}, {reset}")
        self.after, self.max_here, self.reset = after, int(max_here), float(reset)
        self.stalls = 0
        self.backoffs = 0
        self.where = None          # estimated (x, y) where this place's first back-off started
        self.pending = False

    @classmethod
    def from_gait(cls, gait) -> "StallBackoff":
        """The policy ``RecoveryConfig.backoff`` / ``backoff_max`` / ``backoff_reset`` describe."""
        rc = gait.recovery
        return cls(rc.backoff, rc.backoff_max, rc.backoff_reset)

    def action(self, planned: str) -> str:
        """The action to take for the planned one ('f' or 'b')."""
        if planned not in ("f", "b"):
            raise ValueError(f"StallBackoff.action: planned action must be 'f' or 'b', got {planned!r}")
        if self.pending:
            return "b" if planned == "f" else "f"
        return planned

    def record(self, planned: str, taken: str, status: str, stages: dict, pose) -> None:
        """After a step: ``planned``/``taken`` actions, its status and stage log, and the
        estimated pose (x, y, θ) after it."""
        xy = np.asarray(pose, float)[:2]
        if self.where is not None and np.linalg.norm(xy - self.where) > self.reset:
            self.backoffs, self.where = 0, None          # a new place
        if taken != planned:                              # the back-off step itself
            self.pending = False
            return
        if self.after is None:
            return
        if status == "stalled" and "catch_up" not in stages:
            self.stalls += 1
        else:
            self.stalls = 0
        if self.stalls >= self.after and self.backoffs < self.max_here:
            self.pending = True
            self.stalls = 0
            self.backoffs += 1
            if self.where is None:
                self.where = xy.copy()

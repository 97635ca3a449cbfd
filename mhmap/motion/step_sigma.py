"""The odometer's own uncertainty per gait step (issue 14; section 8.6 widths that follow the
robot): a σ (x, y, θ) of the step's GPAC motion chosen by what the gait knows of the step.

The anchor odometry (:mod:`mhmap.control.odometry`) assumes both anchors held. Whether they did
is not observable from the joints (the front anchor's deformation and the references' spread do
not discriminate slip: experiments/results/gait_matrix.md), but the gait knows how the step went:

* ``ok``: Front-Extend was free and no recovery ran;
* ``recovered``: the front was obstructed (or the tail had to catch up) and a recovery — a
  partial or short extension, a retry — got it anchored: the anchors were placed against an
  obstacle, and at a dead end the estimate has been measured 0.5–0.8 m off a step that did not
  move (experiments/results/odometry_sigma.md);
* ``after_recovery``: a free step right after a recovered or slipped one in the same
  direction: it starts from the posture those anchors left (measured: heading error σ 0.12 rad
  against 0.03 for other free steps);
* ``first``: a free step that is the walk's first after the initial anchor (5.11), which forms
  the anchors from the straight start body: measured 0.09–0.20 m short and +0.03…+0.06 rad off
  on every built-in world (experiments/results/odometry_sigma.md, session 17);
* ``slipped``, ``stalled``, ``anchor_failed``: the step's own status.

The σ of each class is :class:`mhmap.config.StepSigmaConfig`, measured in Bullet.
"""
from __future__ import annotations

import numpy as np

from ..config import StepSigmaConfig

CLASSES = ("ok", "first", "recovered", "after_recovery", "slipped", "stalled", "anchor_failed")


def step_class(status: str, stages: dict, previous: str | None = None, first: bool = False) -> str:
    """The step's class from its status, its stage log (``StepResult.stages``), the class of
    the previous step if it went the same way (None otherwise) and whether it is the walk's
    first step after the initial anchor."""
    if status != "ok":
        return status if status in CLASSES else "stalled"
    fe = stages.get("front_extend")
    obstructed = isinstance(fe, dict) and fe.get("status") != "ok"
    if (obstructed or bool(stages.get("partial")) or bool(stages.get("short"))
            or "front_extend_retries" in stages or "catch_up" in stages):
        return "recovered"
    if first:
        return "first"
    return "after_recovery" if previous in ("recovered", "slipped") else "ok"


def class_sigma(cls: str, cfg: StepSigmaConfig = StepSigmaConfig()) -> np.ndarray:
    """σ (x [m], y [m], θ [rad]) of a step's motion estimate for its class."""
    if cls not in CLASSES:
        raise ValueError(f"step class must be one of {CLASSES}, got {cls!r}")
    return np.asarray(getattr(cfg, cls), float).reshape(3)

"""The body as the brain's explorer sees it (DESIGN.md "The robot loop"): moves in, feelings out.

Beside :mod:`mhmap.probe` (the per-tick joint interface the gait drives), this is the per-step
interface the :class:`mhmap.explore.Explorer` drives. The brain sends a :class:`Move` — one
concertina step forward or backward, with an optional *steer* that asks the leading tip to take
the arm on that side at a junction — and gets back a :class:`Felt`: the step's status, the sweep
pair recorded at the new rest posture (front then back, section 2.5.1) and the robot's own motion
estimate with its uncertainty. Nothing in a ``Felt`` comes from ground truth: a body may carry
truth for the harness (``NodeRecord.truth_*``), which the brain never reads.

Implemented by ``sim.kinematic_body.KinematicBody`` and ``sim.bullet_body.BulletBody``; a real
robot's driver would implement the same three members.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .errors import UserError

DIRECTIONS = ("f", "b")
STEERS = ("straight", "left", "right")
STATUSES = ("ok", "stalled", "anchor_failed", "slipped")


class BodyError(UserError):
    """A move the body cannot take as given (a bad direction or steer)."""


@dataclass(frozen=True)
class Move:
    """One concertina step: ``direction`` 'f' (head leads) or 'b' (tail leads); ``steer`` says
    which arm the leading tip should take at a junction, seen in the direction of travel
    ('straight': the straightest)."""
    direction: str
    steer: str = "straight"

    def __post_init__(self):
        if self.direction not in DIRECTIONS:
            raise BodyError(f"move: direction must be one of {DIRECTIONS}, got {self.direction!r}")
        if self.steer not in STEERS:
            raise BodyError(f"move: steer must be one of {STEERS}, got {self.steer!r}")

    def label(self) -> str:
        return self.direction + ("" if self.steer == "straight" else f"/{self.steer}")


@dataclass
class Felt:
    """What the robot felt in one move: ``status`` (one of ``STATUSES``), the sweep nodes taken at
    the rest posture after it (``mhmap.io.experience.NodeRecord``; front then back; empty when the
    body did not move and took no new sweeps), its own GPAC-frame motion estimate (section 4.4.3)
    and the estimate's standard deviation per axis (x, y, θ), and free-form diagnostics."""
    status: str
    nodes: list = field(default_factory=list)
    motion: np.ndarray = field(default_factory=lambda: np.zeros(3))
    motion_sigma: np.ndarray | None = None
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise BodyError(f"felt: status must be one of {STATUSES}, got {self.status!r}")
        self.motion = np.asarray(self.motion, float).reshape(3)
        if self.motion_sigma is not None:
            self.motion_sigma = np.asarray(self.motion_sigma, float).reshape(3)


@runtime_checkable
class Body(Protocol):
    """A robot the explorer can drive one step at a time."""

    def start(self) -> Felt:
        """Anchor at the start pose and take the first sweep pair (action '0')."""

    def move(self, move: Move) -> Felt:
        """One concertina step and, if the body moved, the sweep pair at its new rest posture."""

    def meta(self) -> dict:
        """What the brain is told about the run: at least ``start`` (the known start pose of node
        0's GPAC frame, world frame) and ``source``."""

"""The probe interface: the whole of what the brain may ask of the body (DESIGN.md).

Per control tick of 10 ms the brain may read the 39 actual joint angles φ, set each joint's
target angle α and maximum torque m, and advance one tick. Joint angle sign follows the
dissertation's kinematics (eq. 4.12): θ_{j+1} = θ_j − φ_j, i.e. a positive φ turns the next
segment clockwise seen from above.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Probe(Protocol):
    """A body the brain can drive. Implemented by ``sim.bullet_probe.BulletProbe`` and by
    recorded/synthetic sources; a real robot driver would implement the same four members."""

    @property
    def n_joints(self) -> int:
        """Number of hinge joints (39 for the 40-segment snake)."""

    def read_angles(self) -> np.ndarray:
        """Actual joint angles φ, shape (n_joints,), radians."""

    def set_targets(self, alpha: np.ndarray, max_torque: np.ndarray | float | None = None) -> None:
        """Target joint angles α (n_joints,) and optionally maximum torques m (scalar or per joint)."""

    def step(self, n: int = 1) -> None:
        """Advance ``n`` control ticks of 10 ms."""

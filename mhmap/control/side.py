"""Direction-relative joint numbering (section 5.6: every stage is reversible).

``Side`` maps "t-th joint from the front tip" to a joint index, the front being the head when
moving forwards and the tail when moving backwards.
"""
from __future__ import annotations

import numpy as np

from .fitting import AnchorCurve, chain_angles, fit_curve



class Side:
    """Direction-relative joint numbering: t = 0 is the joint nearest the front tip."""

    def __init__(self, n_joints: int, forward: bool = True):
        self.n = n_joints
        self.forward = bool(forward)

    def joint(self, t: int) -> int:
        if not 0 <= t < self.n:
            raise ValueError(f"joint {t} from the front outside 0..{self.n - 1}")
        return self.n - 1 - t if self.forward else t

    def joints(self, t0: int, t1: int) -> np.ndarray:
        """Joints t0..t1 (inclusive) counted from the front."""
        return np.array([self.joint(t) for t in range(t0, t1 + 1)], int)

    @property
    def index_from_front(self) -> np.ndarray:
        j = np.arange(self.n)
        return (self.n - 1 - j) if self.forward else j

    @property
    def front_segment(self) -> int:
        return self.n if self.forward else 0

    @property
    def rear_segment(self) -> int:
        return 0 if self.forward else self.n

    def apply_chain(self, posture: np.ndarray, root_t: int, angles, toward_front: bool) -> np.ndarray:
        """Write chain angles (root first) into ``posture`` from joint ``root_t`` (from the front)
        towards the front tip or towards the rear."""
        for m, a in enumerate(angles):
            t = root_t - m if toward_front else root_t + m
            if not 0 <= t < self.n:
                break
            posture[self.joint(t)] = a
        return posture

    def chain(self, curve: AnchorCurve, root_t: int, toward_front: bool, seg_length: float, n_max: int | None = None):
        """Fit ``curve`` rooted at joint ``root_t`` onto at most ``n_max`` joints (default: all up
        to that end of the body); returns (angles, n_joints_set, complete)."""
        room = root_t + 1 if toward_front else self.n - root_t
        n_max = room if n_max is None else min(room, int(n_max))
        heads, complete = fit_curve(curve, n_max, seg_length)
        toward_head = toward_front == self.forward
        return chain_angles(heads, toward_head), len(heads), complete

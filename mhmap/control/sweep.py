"""Sensing behaviour (section 5.13): PokeWalls drives Curl over the front (or back) half.

Curl sets the joints from the tip to the top joint j_t through the angle sequence
(0, 25, 30, 0, −25, −30, 0) degrees, each move a smooth transition, compliant (low maximum
torque), waiting for the tip to settle; a posture snapshot is recorded at the end of every
transition. Tip-contact heuristic: if the tip barely moves from the 25° to the 30° posture, the
tip is in contact with the wall. PokeWalls runs Curl for j_t = 6, 8, 10, 8, 6, then returns to the
rest posture. The other half holds the rest posture (HoldPosition, precedence merge).
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry.kinematics import joint_points
from .side import Side
from .stage import Stage


class PokeWalls(Stage):
    name = "sweep"

    def __init__(self, driver, side: Side, cfg, on_snapshot=None):
        super().__init__(driver, side, cfg)
        self.rest = self.cmd.copy()
        self.snapshots: list[np.ndarray] = []
        self.contacts: list[bool] = []
        self.on_snapshot = on_snapshot

    def tops(self):
        c = self.cfg.sweep
        up = list(range(c.top_from, c.top_to + 1, c.top_step))
        return up + up[-2::-1]

    def _tip(self, phi):
        pts = joint_points(phi, self.d.robot.seg_length, root=self.side.rear_segment)
        return pts[-1] if self.side.forward else pts[0]

    def run(self):
        side, cfg, sw = self.side, self.cfg, self.cfg.sweep
        # the whole swept half keeps its control bits set for the whole sweep, so none of its
        # references re-activate between curls with poses taken while it moved compliantly; the
        # still half carries the reference poses (5.13, 4.3.2)
        self.owned[side.joints(0, side.n // 2)] = True
        for top in self.tops():
            js = side.joints(0, top)
            self.owned[js] = True
            trq = np.full(side.n, cfg.torque.high)
            trq[js] = cfg.torque.compliant
            tip_25 = None
            for deg in sw.curl_angles_deg:
                target = self.cmd.copy()
                target[js] = math.radians(deg)
                yield from self.move(target, torque=trq, steps=sw.steps, settle_joints=js)
                snap = self.phi.copy()
                self.snapshots.append(snap)
                if self.on_snapshot:
                    self.on_snapshot(snap)
                if abs(deg) == 25.0:
                    tip_25 = self._tip(self.phi)
                elif abs(deg) == 30.0 and tip_25 is not None:
                    self.contacts.append(bool(np.linalg.norm(self._tip(self.phi) - tip_25) < sw.contact_eps))
        yield from self.move(self.rest, torque=np.full(side.n, cfg.torque.high))
        self.flags["snapshots"] = len(self.snapshots)
        self.flags["tip_contacts"] = int(sum(self.contacts))
        return "ok"

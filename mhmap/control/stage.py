"""Common machinery of the gait stages (sections 5.6, 5.7, 5.10) and the two simplest stages.

Each stage is a time-driven ``GenBehaviour`` stepped by ``Driver`` every 10 ms. Control bits
(prescriptive stability) are 1 on joints the stage has moved since it started and on compliant
joints (a compliant joint is, by design, not immobilized). ``Stage.amplitude_search`` is
Algorithm 5 (5.4), shared by the front and back anchors.
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry.kinematics import joint_points
from .behaviour import GenBehaviour, HoldTransition, Output
from ..config.gait import GaitConfig
from .side import Side


def tip_from_rear(phi, side: Side, seg_length: float) -> np.ndarray:
    """The front tip's position in the frame of the rear segment (kinematics only)."""
    pts = joint_points(phi, seg_length, root=side.rear_segment)
    return pts[-1] if side.forward else pts[0]


class Stage(GenBehaviour):
    """Common machinery of the gait stages: commands, bits, smooth moves and settling."""
    name = "stage"

    def __init__(self, driver, side: Side, cfg: GaitConfig):
        super().__init__()
        self.d = driver
        self.side = side
        self.cfg = cfg
        self.start = driver.alpha.copy()
        self.cmd = driver.alpha.copy()
        self.trq = driver.torque.copy()
        self.touched = np.zeros(side.n, bool)
        self.owned = np.zeros(side.n, bool)     # joints this stage is responsible for moving
        self.flags: dict = {}

    def out(self, alpha=None, torque=None) -> Output:
        if alpha is not None:
            self.cmd = np.asarray(alpha, float).copy()
        if torque is not None:
            self.trq = np.broadcast_to(np.asarray(torque, float), (self.side.n,)).copy()
        self.touched |= np.abs(self.cmd - self.start) > 1e-3
        bits = self.touched | self.owned | (self.trq < self.cfg.torque.high - 1e-9)
        return Output(self.cmd.copy(), self.trq.copy(), bits)

    def steps_for(self, target, base: int | None = None) -> int:
        base = self.cfg.settle.transition_steps if base is None else base
        delta = float(np.nanmax(np.abs(np.asarray(target) - self.cmd))) if np.size(target) else 0.0
        return max(base, int(math.ceil(delta / self.cfg.settle.max_rate)))

    def move(self, target, torque=None, steps: int | None = None, settle_joints=None, settle: bool = True):
        """Smooth move (HoldTransition, section 5.7) to ``target``, then wait (bounded) for the
        given joints to become locally stable (section 5.10)."""
        target = np.where(np.isnan(target), self.cmd, target)
        n = self.steps_for(target) if steps is None else steps
        tr = HoldTransition(self.cmd, target, n)
        if torque is not None:
            self.trq = np.broadcast_to(np.asarray(torque, float), (self.side.n,)).copy()
        while not tr.done:
            o = tr.step()
            yield self.out(o.alpha)
        if settle:
            yield from self.settle(settle_joints)

    def settle(self, joints=None, max_ticks: int | None = None):
        hold = self.d.stab.hold_ticks
        for k in range(self.cfg.settle.settle_max if max_ticks is None else max_ticks):
            yield self.out()
            # at least S_t of fresh samples after the move before trusting the window
            if k >= hold and self.d.stab.all_stable(joints):
                return True
        return False

    def joint_error(self, joints, base=None) -> float:
        """Largest |φ − α| over ``joints`` (section 5.4), less ``base`` (per joint) if given."""
        j = np.asarray(joints, int)
        if not j.size:
            return 0.0
        e = np.abs(self.phi[j] - self.cmd[j])
        if base is not None:
            e = e - np.asarray(base, float)[j]
        return float(np.max(e))

    def _search_entry(self, a_hat: float, flag: bool, js, e0, contact_error: float) -> list:
        """One diagnosis entry of the amplitude search: [A, contact, worst joint from the tip,
        its error, joints from the tip over the threshold]."""
        jj = np.asarray(js, int)
        err = np.abs(self.phi[jj] - self.cmd[jj]) - (0.0 if e0 is None else e0[jj])
        ifr = self.side.index_from_front[jj]
        over = [int(t) for t, x in zip(ifr, err) if x > contact_error]
        w = int(np.argmax(err)) if err.size else 0
        return [round(a_hat, 4), bool(flag), int(ifr[w]) if err.size else -1,
                round(float(err[w]), 3) if err.size else 0.0, over]

    def amplitude_search(self, make, joints_of, start_amp: float = 0.0, relative: bool = False, log=None):
        """Algorithm 5 (5.4). ``make(A)`` → (posture, complete); ``joints_of(A)`` → joints of the
        anchor curve. Returns (result, A) with result "ok", "short" (not enough segments for A)
        or "too_wide" (no contact below the amplitude limit). ``relative``: contact is flagged on
        the joint error in excess of the one each joint had when the search started. ``log`` (a
        list, diagnosis only): one ``_search_entry`` per amplitude tried."""
        a_cfg = self.cfg.anchor
        a_hat, a_min, a_max, da = start_amp, start_amp, math.inf, a_cfg.amp_step
        result = "ok"
        e0 = np.abs(self.phi - self.cmd) if (relative and self.phi is not None) else None
        short_steps = self.cfg.settle.amp_transition_steps
        while (a_max - a_min >= a_cfg.amp_tol) and (da >= a_cfg.amp_min_step):
            a_hat += da
            if a_hat > self.cfg.anchor.amp_limit:
                result = "too_wide"
                break
            posture, complete = make(a_hat)
            if not complete:
                result = "short"
                break
            js = joints_of(a_hat)
            yield from self.move(posture, steps=self.steps_for(posture, short_steps), settle_joints=js)
            flag = self.joint_error(js, e0) > a_cfg.contact_error
            if log is not None:
                log.append(self._search_entry(a_hat, flag, js, e0, a_cfg.contact_error))
            if not flag:
                a_min = a_hat
            else:
                a_max = a_hat
                da /= 2.0
                a_hat = a_min
                posture, _ = make(a_hat)
                yield from self.move(posture, steps=self.steps_for(posture, short_steps), settle_joints=js)
        if result != "ok" and a_min > start_amp:
            posture, _ = make(a_min)
            yield from self.move(posture, settle_joints=joints_of(a_min))
        self.flags.setdefault("amplitudes", []).append(round(a_min, 4))
        return result, a_min

    def tip_from_rear(self, phi) -> np.ndarray:
        """The front tip's position in the frame of the rear segment (kinematics only)."""
        return tip_from_rear(phi, self.side, self.d.robot.seg_length)


class Rest(Stage):
    """Rest-State (5.11): hold the posture (bits 0) until the whole snake is stable, bounded."""
    name = "rest"

    def run(self):
        self.trq = np.full(self.side.n, self.cfg.torque.high)
        ok = yield from self.settle(None, self.cfg.settle.rest_max)
        self.flags["stable"] = bool(ok)
        return "ok"


class Retract(Stage):
    """Back to a given posture (the anchored posture the step started from) by a smooth move at
    high torque (5.11.1: a stall ends the step): after a stalled Front-Extend the front re-forms
    its previous anchor instead of anchoring against the obstacle (straightening against an end
    wall shoved the whole body back by 0.6-1.3 m in Bullet)."""
    name = "retract"

    def __init__(self, driver, side, cfg, posture):
        super().__init__(driver, side, cfg)
        self.posture = np.asarray(posture, float).copy()

    def run(self):
        self.owned[:] = np.abs(self.posture - self.cmd) > 1e-3
        yield from self.move(self.posture, torque=np.full(self.side.n, self.cfg.torque.high))
        return "ok"

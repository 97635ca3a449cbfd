"""One adaptive concertina step as a bounded sequence of stages (section 5.11, Figure 5.13).

``concertina_step``: Rest → Front-Extend (→ the recoveries of ``control.recovery`` when it is
obstructed) → Front-Anchor → Back-Extend → Back-Anchor → Rest, then the slip signs
(``control.slip``). It returns a ``StepResult`` whose status is one of "ok", "stalled" (tip
obstruction during Front-Extend that no recovery got past, or a stage ran out of ticks),
"anchor_failed" (the front anchor failed after its retries) or "slipped" (a weak front anchor,
section 4.2). ``initial_anchor`` makes the first Rest-State from the straight start posture.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .anchors import BackAnchor, BackExtend, FrontAnchor
from .front_extend import FrontExtend, followed_shape
from ..config.gait import GaitConfig
from .recovery import ENDINGS, RECOVERIES
from .side import Side
from .slip import judge_slip
from .stage import Rest


@dataclass
class StepResult:
    status: str
    forward: bool
    ticks: int
    stages: dict = field(default_factory=dict)   # stage name -> {"status", "ticks", flags...}


def _run_stage(driver, stage, budget: int, log: dict):
    t0 = driver.ticks
    status = driver.run(stage, budget)
    log[stage.name] = {"status": status, "ticks": driver.ticks - t0, **stage.flags}
    for cb in getattr(driver, "stage_listeners", ()):     # e.g. a harness reading ground truth
        cb(stage.name, status)
    return status


class Step:
    """What one step carries between its stages and recoveries: the driver, the direction, the
    tick budget, the stage log and the postures and outcomes the recoveries read and set."""

    def __init__(self, driver, forward: bool, cfg: GaitConfig, budget: int | None = None):
        self.d, self.cfg = driver, cfg
        self.side = Side(driver.n, forward)
        self.log: dict = {}
        self.t0 = driver.ticks
        self.budget = cfg.settle.step_max_ticks if budget is None else budget
        self.rest_cmd = self.rest_phi = self.follow = self.first = None
        self.accepted_bias, self.partial, self.short = 0.0, False, False

    def left(self) -> int:
        return max(1, self.budget - (self.d.ticks - self.t0))

    def out_of_time(self) -> bool:
        return self.d.ticks - self.t0 >= self.budget

    def run(self, stage, budget: int | None = None, log: dict | None = None) -> str:
        return _run_stage(self.d, stage, self.left() if budget is None else budget, self.log if log is None else log)

    def rest(self) -> str:
        return self.run(Rest(self.d, self.side, self.cfg), self.cfg.settle.rest_max + 10)

    def retry(self, key: str, **extend) -> tuple[str, dict]:
        """A Front-Extend recovery attempt, logged under front_extend_retries[key]."""
        retries = self.log.setdefault("front_extend_retries", {})
        st = self.run(FrontExtend(self.d, self.side, self.cfg, **extend), log=retries)
        retries[key] = retries.pop("front_extend")
        return st, retries[key]

    def front_anchor(self, keep_shape: bool, budget: int | None = None):
        fa = FrontAnchor(self.d, self.side, self.cfg, keep_shape=keep_shape,
                         skip=self.cfg.anchor.bent_skip if keep_shape else 0)
        return fa, self.run(fa, budget)

    def back_half(self, fa, min_amp: float = 0.0, min_amp_before: float | None = None,
                  budget: int | None = None) -> str:
        """Back-Extend then Back-Anchor behind the front anchor ``fa`` (5.11.3-4); returns the
        Back-Anchor's status."""
        self.run(BackExtend(self.d, self.side, self.cfg, fa.merge, fa.front_angle), budget)
        ba = BackAnchor(self.d, self.side, self.cfg, fa.merge, fa.front_angle,
                        min_amp=min_amp, min_amp_before=min_amp_before)
        return self.run(ba, budget)

    def result(self, status: str) -> StepResult:
        return StepResult(status, self.side.forward, self.d.ticks - self.t0, self.log)


def initial_anchor(driver, forward: bool = True, cfg: GaitConfig = GaitConfig()) -> StepResult:
    """From the straight start posture: Front-Anchor, Back-Anchor, Rest (5.11)."""
    step = Step(driver, forward, cfg)
    half = cfg.settle.step_max_ticks // 2
    fa, st = step.front_anchor(keep_shape=False, budget=half)
    if st != "ok":
        return step.result("anchor_failed" if st == "anchor_failed" else "stalled")
    step.run(BackAnchor(driver, step.side, cfg, fa.merge, fa.front_angle), half)
    step.rest()
    return step.result("ok")


def _extend_front(step: Step, steer_bias: float) -> bool:
    """Rest, then Front-Extend (5.11.1; ``steer_bias`` curls the head, the followed shape of the
    last bent anchor guides it) and, when it is obstructed, the recoveries in order. True when
    the front got somewhere and is to be anchored."""
    d = step.d
    step.rest()
    step.rest_cmd = d.alpha.copy()
    step.rest_phi = None if d.phi is None else np.asarray(d.phi, float).copy()
    step.follow = followed_shape(d, step.side.forward, step.cfg)
    st = step.run(FrontExtend(d, step.side, step.cfg, bias=steer_bias, follow=step.follow))
    step.first = step.log["front_extend"]
    step.first["follow"] = step.follow is not None
    ok = st == "ok" or any(r.attempt(step) for r in RECOVERIES)
    step.log["short"] = step.short
    step.log["partial"] = step.partial
    return ok


def _anchor_and_draw_up(step: Step) -> str:
    """Front-Anchor (keeping the wall-given front shape after a recovery or a followed bend),
    Back-Extend, Back-Anchor, Rest (5.11.2-4), then the slip signs (control.slip)."""
    d, side, cfg, log = step.d, step.side, step.cfg, step.log
    log["turn_bias"] = step.accepted_bias
    followed = step.follow is not None and "front_extend_retries" not in log
    bent = (bool(step.accepted_bias) or step.partial or step.short or followed) and cfg.anchor.keep_bent_front
    fa, st = step.front_anchor(keep_shape=bent)
    # the wall-given front shape the next extension follows (ExtendConfig.follow)
    d.front_shape = (side.forward, fa.base.copy()) if bent else None
    if st != "ok":
        step.rest()
        return "anchor_failed" if st == "anchor_failed" else "stalled"
    # the anchor's own joints: the merge joint itself is re-commanded by the back stages (splice)
    anchor_j = side.joints(0, max(0, fa.merge - 1))
    anchor_phi = d.phi[anchor_j].copy()
    status = "stalled" if step.back_half(fa) == "stalled" else "ok"
    step.rest()
    status = judge_slip(d, log, status, d.phi[anchor_j] - anchor_phi, cfg)
    return "stalled" if step.out_of_time() and status == "ok" else status


def concertina_step(driver, forward: bool = True, cfg: GaitConfig = GaitConfig(), steer_bias: float = 0.0) -> StepResult:
    """One adaptive concertina step (5.11). ``steer_bias`` [rad per lead joint] curls the head
    during the first Front-Extend (the explorer's steer, sign in the joint convention of eq. 4.12);
    the recoveries after an obstruction use their own curls."""
    step = Step(driver, forward, cfg)
    if _extend_front(step, steer_bias):
        return step.result(_anchor_and_draw_up(step))
    for ending in ENDINGS:
        status = ending.end(step)
        if status is not None:
            return step.result(status)
    raise AssertionError("the last ending (Retreat) always ends the step")

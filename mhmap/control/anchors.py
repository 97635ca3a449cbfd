"""The anchoring stages of a concertina step: Front-Anchor (5.11.2), Back-Extend (5.11.3) and
Back-Anchor (5.11.4), each with its amplitude found by Algorithm 5 (5.4); merges as in 5.8."""
from __future__ import annotations

import numpy as np

from .fitting import AnchorCurve, fit_curve
from .shape import back_corner_joints
from .stage import Stage


class FrontAnchor(Stage):
    """Front-Anchor (5.11.2): a 3-point anchor on 1.25 periods of a sine rooted at the merge joint
    (``anchor.front_merge`` from the tip), amplitude by Algorithm 5; on too few segments, retry
    with the merge joint 2 joints further in. With ``keep_shape`` (after a recovery, 5.9) the
    curve goes on top of the wall-given front shape, or, when that shape turns at least
    ``anchor.bent_hook``, the shape itself is held as a rigid hook."""
    name = "front_anchor"

    def __init__(self, driver, side, cfg, keep_shape: bool = False, skip: int = 0):
        super().__init__(driver, side, cfg)
        # skip: the joints nearest the tip that keep their measured (wall-given) shape at the
        # compliant lead torque; the anchor curve goes on the next front_merge + 1 joints (a head
        # turned into a bend stays there instead of being levered out by the sine, 5.9)
        self.skip = max(0, int(skip)) if keep_shape else 0
        self.merge0 = cfg.anchor.front_merge + self.skip
        self.merge = self.merge0
        self.front_angle = 0.0
        # keep_shape: the anchor curve is added on top of the measured front angles (the shape
        # the walls gave a head turned into a bend) instead of a straightened front
        self.keep_shape = bool(keep_shape)
        self.base = np.zeros(side.n)

    def base_for(self, k) -> np.ndarray:
        """Per joint 0..k from the front: the angles the anchor curve is added to."""
        return self.base[self.side.joints(0, k)]

    def _make(self, k):
        a, side, l = self.cfg.anchor, self.side, self.d.robot.seg_length

        def make(amp):
            curve = AnchorCurve((amp, amp), a.front_period, extent=a.front_periods * a.front_period)
            ang, m, complete = side.chain(curve, k, True, l, n_max=k - self.skip + 1)
            p = self.cmd.copy()
            js = side.joints(0, k)
            p[js] = 0.0
            side.apply_chain(p, k, ang, True)
            p[js] += self.base_for(k)
            return p, complete
        return make

    def run(self):
        cfg, side = self.cfg, self.side
        self.owned[side.joints(0, int(cfg.extend.slide_c_to) + 1)] = True
        if self.keep_shape:
            self.base = np.asarray(self.phi, float).copy()
        self.flags["keep_shape"] = self.keep_shape
        turn = abs(float(np.sum(self.base[side.joints(0, self.merge0)])))
        self.flags["front_turn"] = round(turn, 3)
        if self.keep_shape and cfg.anchor.bent_hook is not None and turn >= cfg.anchor.bent_hook:
            return (yield from self._hook())
        for attempt in range(cfg.anchor.front_retries + 1):
            k = self.merge0 + 2 * attempt
            if k + 5 >= side.n:
                break
            result, amp = yield from self._sine(k)
            self.flags["attempts"] = attempt + 1
            if result != "ok":
                self.flags["last_failure"] = result
                continue
            yield from self._deepen(k, amp)
            return "ok"
        return "anchor_failed"

    def _hook(self):
        """Hook anchor (5.9): a head the walls turned into a bend is held rigidly in that shape;
        wedged round the corner it resists the pull of Back-Extend without a sine."""
        cfg, side = self.cfg, self.side
        k = self.merge0
        js = side.joints(0, k)
        yield from self.move(self.base, torque=np.full(side.n, cfg.torque.high), settle_joints=js)
        amp = 0.0
        if cfg.anchor.hook_curl:
            # a bend of constant curvature slides round the corner like a train on its track:
            # curl it tighter than the walls allow (Algorithm 5 on the extra curl per joint,
            # contact = joint error) so that it wedges across the corner
            sign = 1.0 if np.sum(self.base[js]) >= 0 else -1.0

            def make(a):
                p = self.cmd.copy()
                p[js] = self.base[js] + sign * a
                return p, True
            _, amp = yield from self.amplitude_search(make, lambda a: js)
        self.front_angle = float(self.cmd[side.joint(k)])
        self.flags.update(merge=k, amplitude=round(amp, 4), hook=True, attempts=1)
        return "ok"

    def _sine(self, k: int):
        """One attempt at merge joint ``k``: from a straight (or kept) front, Algorithm 5 on the
        sine anchor; returns (result, amplitude)."""
        cfg, side = self.cfg, self.side
        self.flags["skip"] = self.skip
        self.merge = k
        anchor = side.joints(self.skip, k)
        torque = np.full(side.n, cfg.torque.compliant)
        torque[side.joints(int(cfg.extend.slide_c_to) + 2, side.n - 1)] = cfg.torque.high
        torque[side.joints(0, k)] = cfg.torque.high
        if self.skip:
            torque[side.joints(0, self.skip - 1)] = cfg.extend.lead_torque
        start = self.cmd.copy()
        start[side.joints(0, k)] = self.base_for(k)
        yield from self.move(start, torque=torque, settle_joints=anchor)
        return (yield from self.amplitude_search(self._make(k), lambda a: anchor, relative=cfg.anchor.rel_error))

    def contact_amplitude(self, amp: float) -> float:
        """The amplitude the anchor is pressed to from the one Algorithm 5 found: more in a narrow
        pipe (``narrow_margin``), deeper in a wide one (``wide_scale``), then scale and margin."""
        a = self.cfg.anchor
        if a.narrow_margin is not None and amp < a.narrow_margin[0]:
            amp = amp + float(a.narrow_margin[1])
        if a.wide_scale is not None and amp > a.wide_scale[0]:
            amp = amp * float(a.wide_scale[1])
        return amp * a.amp_scale + a.amp_margin

    def _deepen(self, k: int, found: float):
        """Press the found anchor to its ``contact_amplitude`` and record it."""
        amp = self.contact_amplitude(found)
        if amp != found:
            yield from self.move(self._make(k)(amp)[0], settle_joints=self.side.joints(self.skip, k))
        self.front_angle = float(self.cmd[self.side.joint(k)])
        self.flags["merge"] = k
        self.flags["amplitude"] = amp


class BackExtend(Stage):
    """Back-Extend (5.11.3): every joint behind the merge joint goes to 0, compliant."""
    name = "back_extend"

    def __init__(self, driver, side, cfg, merge: int, front_angle: float):
        super().__init__(driver, side, cfg)
        self.merge = merge
        self.front_angle = front_angle

    def run(self):
        side, cfg = self.side, self.cfg
        back = side.joints(self.merge + 1, side.n - 1)
        self.owned[back] = True
        target = self.cmd.copy()
        target[back] = 0.0
        target[side.joint(self.merge)] = self.front_angle
        torque = np.full(side.n, cfg.torque.high)
        torque[back] = cfg.torque.compliant
        yield from self.move(target, torque=torque, settle_joints=side.joints(0, self.merge))
        return "ok"


def period_start_amp(first_joint: int, min_amp: float, before: float | None) -> float:
    """Start amplitude [m] of a Back-Anchor period's search (Algorithm 5): ``min_amp`` when its
    first joint (from the front tip) lies before ``before`` (the corner a tail catch-up pulls the
    body round: the body lies along a wall there and flags contact at once), else 0."""
    if min_amp < 0:
        raise ValueError(f"period_start_amp: min_amp must be >= 0 m, got {min_amp}")
    if before is None or first_joint >= before:
        return 0.0
    return float(min_amp)


class BackAnchor(Stage):
    """Back-Anchor (5.11.4): 2-point anchors, one sine period each with its own amplitude
    (eq. 5.5), rooted at the merge joint and spliced to the front anchor (α_k = α_front + α_back,
    5.8), added until the back segments run out. No jerk test."""
    name = "back_anchor"

    def __init__(self, driver, side, cfg, merge: int, front_angle: float,
                 min_amp: float = 0.0, min_amp_before: float | None = None):
        super().__init__(driver, side, cfg)
        self.merge = merge
        self.front_angle = front_angle
        self.amps: list[float] = []
        # periods whose first joint lies before ``min_amp_before`` joints from the front tip
        # (a corner, tail catch-up) start their amplitude search at ``min_amp`` [m]
        self.min_amp = float(min_amp)
        self.min_amp_before = min_amp_before
        # per joint (absolute index): corner angles added to the curve (back_corner_turn, 5.8)
        self.kept = None

    def _make(self, amps_prefix):
        cfg, side, l, k = self.cfg, self.side, self.d.robot.seg_length, self.merge
        back = side.joints(k, side.n - 1)
        keep_tail = cfg.anchor.back_keep_tail

        def make(amp):
            amps = tuple(amps_prefix) + (amp,)
            curve = AnchorCurve(amps, cfg.anchor.back_period)
            ang, m, complete = side.chain(curve, k, False, l)
            p = self.cmd.copy()
            # the tail behind the curve: straight, or as Back-Extend left it (back_keep_tail)
            p[back] = self.tail[back] if keep_tail else 0.0
            side.apply_chain(p, k, ang, False)
            if self.kept is not None and len(ang) > 1:
                on = side.joints(k + 1, min(side.n - 1, k + len(ang) - 1))
                p[on] += self.kept[on]               # the corner stays in the curve (splice)
            p[side.joint(k)] += self.front_angle     # splice merge (5.8)
            self._used = m
            if keep_tail:
                # compliant beyond the joints the curve sets (5.9): the tail is dragged along
                trq = np.full(side.n, cfg.torque.high)
                beyond = side.joints(min(side.n - 1, k + len(ang)), side.n - 1) if k + len(ang) < side.n else []
                trq[beyond] = cfg.torque.compliant
                self.trq = trq
            return p, complete
        return make

    def _count_prefix(self) -> int:
        """Segments used by the periods already anchored."""
        if not self.amps:
            return 0
        curve = AnchorCurve(tuple(self.amps), self.cfg.anchor.back_period)
        heads, _ = fit_curve(curve, self.side.n - self.merge, self.d.robot.seg_length)
        return len(heads)

    def _keep_corner(self) -> None:
        """The corner as Back-Extend left it (``anchor.back_corner_turn``): spliced into the curve."""
        side, cfg = self.side, self.cfg
        corner = back_corner_joints(self.tail, side, self.merge, cfg.recovery.corner_window, cfg.anchor.back_corner_turn)
        self.kept = np.zeros(side.n)
        self.kept[corner] = self.tail[corner]
        self.flags["back_corner"] = sorted(int(t) for t in side.index_from_front[corner])

    def run(self):
        side, cfg, k = self.side, self.cfg, self.merge
        self.trq = np.full(side.n, cfg.torque.high)
        self.owned[side.joints(k, side.n - 1)] = True
        self.tail = np.asarray(self.phi if self.phi is not None else self.cmd, float).copy()
        if cfg.anchor.back_corner_turn is not None:
            self._keep_corner()
        start_amp = 0.0
        while True:
            make = self._make(self.amps)
            # does one more full period still fit with the remaining segments?
            _, complete = make(max(start_amp, 0.05))
            if not complete:
                break
            make(0.0)
            used_prev = self._count_prefix()

            def joints_of(a, used_prev=used_prev, make=make):
                make(a)
                lo = min(side.n - 1, k + max(0, used_prev - 1))
                return side.joints(lo, min(side.n - 1, k + self._used))

            slog = []
            start_amp = period_start_amp(k + max(0, used_prev - 1), self.min_amp, self.min_amp_before)
            result, amp = yield from self.amplitude_search(make, joints_of, start_amp=start_amp, log=slog)
            self.flags.setdefault("search_log", []).append(slog)
            jp = side.index_from_front[joints_of(amp)]
            self.flags.setdefault("period_joints", []).append([int(jp.min()), int(jp.max())])
            if result == "short" and amp <= 0.0:
                break
            self.amps.append(amp)
            if result != "ok":
                break
            start_amp = 0.0
            if len(self.amps) > side.n:
                break
        self.flags["amplitudes_back"] = [round(a, 4) for a in self.amps]
        return "ok" if self.amps else "anchor_failed"

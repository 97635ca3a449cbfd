"""Recoveries of an obstructed Front-Extend (section 5.11.1), tried in order until one gets the
front somewhere, and the endings of a step whose front could not extend.

5.11.1 ends a step at an obstructed tip; but in Bullet the obstruction is as often a bend's
outer wall or a junction's far wall as a dead end, so before the stall stands the step tries, in
``RECOVERIES`` order: the plain straight extension (a followed bend already behind the body),
curled retries (5.9: the compliant head turned towards one wall), a partial step (anchor what
was extended, 5.11.1 "abort the behavior at the current posture"), and a short extension (only
the front ahead of a corner). Each ``attempt(step)`` returns True when the front is to be
anchored. When all fail, ``ENDINGS`` decide how the stalled step ends: a tail catch-up round a
corner (the back half of a step), else a retract to the anchored posture. The walk-level
back-off before a dead end is ``control.backoff.StallBackoff``.
"""
from __future__ import annotations

import numpy as np

from ..config.gait import GaitConfig
from .shape import corner_centre, front_turn, rear_to_front
from .side import Side
from .stage import Retract, tip_from_rear


def retry_biases(cfg: GaitConfig, lead_err_sum: float) -> list:
    """Curl angles of the Front-Extend retries (rad per lead joint), in order: the sizes of
    ``recovery.curl_biases`` on the side the walls deflected the compliant lead joints to
    (sign of Σ(φ − α) over them at the stall; positive when 0), then on the other side."""
    s = -1.0 if lead_err_sum < 0 else 1.0
    sizes = [abs(float(b)) for b in cfg.recovery.curl_biases if b]
    return [s * b for b in sizes] + [-s * b for b in sizes]


def retry_accepted(r: dict, e_stop: float, cfg: GaitConfig) -> bool:
    """Whether a curled Front-Extend retry (its stage log ``r``) got past the obstruction: not
    obstructed itself, and either it gained ``curl_gain`` of distance from the rear over the
    stop, or its head took the curled shape (lead joint errors ≤ ``curl_shape_err``: free space
    on that side) while the tip moved ``curl_move`` (a turn into a bend or a side opening). A
    curled head pressed against an end wall fails both."""
    rc = cfg.recovery
    if r.get("status") != "ok" or r.get("obstructed"):
        return False
    if r["extension"][1] >= e_stop + rc.curl_gain:
        return True
    if rc.curl_move is None:
        return False
    return r.get("tip_moved", 0.0) >= rc.curl_move and r.get("lead_err_max", 1e9) <= rc.curl_shape_err


def partial_allowed(gain: float, turn: float, cfg: GaitConfig) -> bool:
    """Whether an obstructed Front-Extend anchors where it stopped (the partial step): the tip
    got ``partial_gain`` further from the rear than at Rest and, with ``partial_min_turn``, the
    walls turned the front at least that much (a bend's outer wall, not an end wall)."""
    rc = cfg.recovery
    if rc.partial_gain is None or gain < rc.partial_gain:
        return False
    return rc.partial_min_turn is None or turn >= rc.partial_min_turn


def short_accepted(r: dict, cfg: GaitConfig) -> bool:
    """Whether the short extension (its stage log ``r``) got anywhere: not obstructed and
    ``curl_gain`` more distance of the tip from the rear than where it started (the posture the
    failed retries left; a front pressed against an end wall gains nothing: Bullet dead end,
    obstructed, +0.000 m)."""
    if r.get("status") != "ok" or r.get("obstructed"):
        return False
    return r["extension"][1] >= r["extension"][0] + cfg.recovery.curl_gain


def catch_up_corner(phi, side: Side, cfg: GaitConfig) -> float | None:
    """Where (joints from the front tip) the Rest posture lies round a corner for a tail
    catch-up: shape.corner_centre with window ``corner_window`` and turn ``catch_up_turn``, a run
    starting beyond the front anchor's merge joint (or, with ``catch_up_overlap``, centred
    beyond it) and centred at least half a window before the rear end; None = no corner (a
    straight body, e.g. pushed against an end wall: the stall stands)."""
    if phi is None:
        return None
    rc = cfg.recovery
    w = int(rc.corner_window)
    lo = min(side.n - 1, int(cfg.anchor.front_merge) + 1)
    hi = max(lo, side.n - 1 - w // 2)
    return corner_centre(phi, side, w, rc.catch_up_turn, lo, hi, centred=rc.catch_up_overlap)


class StraightRetry:
    """A stalled shape-following extension (5.9) first retries the plain straight one: the
    followed bend may already be behind the body (a straight pipe after a junction); if that
    gets through, the followed shape is dropped."""
    name = "straight"

    def attempt(self, step) -> bool:
        if step.follow is None:
            return False
        st, _ = step.retry(self.name)
        if st == "ok":
            step.follow = None
        return st == "ok"


class CurlRetries:
    """Curled retries (5.11.1, compliant turning, 5.9): the extension again with the head curled
    by ``curl_biases``, first towards the side the walls already deflected the lead joints to,
    then the other; a retry counts when ``retry_accepted``."""
    name = "curl"

    def attempt(self, step) -> bool:
        cfg = step.cfg
        if not cfg.recovery.curl_biases:
            return False
        e_stop = step.first["extension"][1]
        for b in retry_biases(cfg, step.first.get("lead_err_sum", 0.0)):
            fol = step.follow if cfg.recovery.curl_on_follow else None
            st, r = step.retry(f"bias_{b:+.2f}", bias=b, follow=fol)
            if st == "ok" and not retry_accepted(r, e_stop, cfg):
                st = r["status"] = "stalled"
            if st == "ok":
                step.accepted_bias = b
                return True
            if step.out_of_time():
                break
        return False


class PartialStep:
    """Partial step (5.11.1: "abort the behavior at the current posture"): the obstructed front
    still got ``partial_gain`` further from the rear than at Rest, so it anchors with what has
    been extended, in the shape the walls gave it, instead of retracting; unless the head pushed
    straight into a wall (``partial_min_turn``: an end wall)."""
    name = "partial"

    def attempt(self, step) -> bool:
        cfg, d = step.cfg, step.d
        if cfg.recovery.partial_gain is None:
            return False
        e_now = float(np.linalg.norm(tip_from_rear(d.phi, step.side, d.robot.seg_length)))
        gain = e_now - step.first["extension"][0]
        turn = front_turn(d.phi, step.side, cfg.anchor.front_merge)
        step.log["partial_gain"] = round(gain, 4)
        step.log["partial_turn"] = round(turn, 4)
        step.partial = partial_allowed(gain, turn, cfg)
        return step.partial


class ShortExtension:
    """Short extension: a front lying in a bend (|Σ φ| over joints 0..slide_c_to at least
    ``short_min_turn``) straightens only the joints up to ``short_reach`` from the tip (the part
    in the new pipe) and leaves the corner as the walls shaped it (5.9); counts when
    ``short_accepted``."""
    name = "short"

    def attempt(self, step) -> bool:
        cfg, d = step.cfg, step.d
        if cfg.recovery.short_reach is None:
            return False
        turn = front_turn(d.phi, step.side, int(cfg.extend.slide_c_to))
        step.log["short_turn"] = round(turn, 4)
        if turn < cfg.recovery.short_min_turn:
            return False
        _, r = step.retry(self.name, reach=cfg.recovery.short_reach)
        step.short = short_accepted(r, cfg)
        r["status"] = "ok" if step.short else "stalled"
        return step.short


class CatchUp:
    """Tail catch-up: the front stalled while the Rest posture lies round a corner, so the step
    runs its back half instead ([Retract,] Front-Anchor where the head is, Back-Extend,
    Back-Anchor with the periods before the corner starting at ``catch_up_min_amp``, Rest): the
    back periods put slack between the front anchor and the corner and pull the tail round it.
    "ok" when the rear tip got ``catch_up_gain`` closer to the front anchor (kinematics)."""
    name = "catch_up"

    def end(self, step) -> str | None:
        """The step's status, or None when there is no corner (the ending does not apply)."""
        cfg = step.cfg
        if not cfg.recovery.catch_up:
            return None
        corner = catch_up_corner(step.rest_phi, step.side, cfg)
        if corner is None:
            return None
        status = self._run(step, corner)
        return "stalled" if step.out_of_time() and status == "ok" else status

    def _run(self, step, corner: float) -> str:
        cfg, d, side = step.cfg, step.d, step.side
        cu = {"corner": round(float(corner), 2)}
        step.log["catch_up"] = cu
        if cfg.recovery.catch_up_retract:
            step.run(Retract(d, side, cfg, step.rest_cmd))
        fa, st = step.front_anchor(keep_shape=False)
        d.front_shape = None
        if st != "ok":
            step.rest()
            return "anchor_failed" if st == "anchor_failed" else "stalled"
        l = d.robot.seg_length
        d0 = rear_to_front(d.phi, side, fa.merge, l)
        st = step.back_half(fa, cfg.recovery.catch_up_min_amp, corner)
        step.rest()
        d1 = rear_to_front(d.phi, side, fa.merge, l)
        cu["rear_to_front"] = [round(d0, 3), round(d1, 3)]
        if st != "ok":
            return "stalled"
        return "ok" if d0 - d1 >= cfg.recovery.catch_up_gain else "stalled"


class Retreat:
    """A stall ends the step (5.11.1): back to the anchored posture the step started from."""
    name = "retreat"

    def end(self, step) -> str:
        step.run(Retract(step.d, step.side, step.cfg, step.rest_cmd))
        step.rest()
        return "stalled"


RECOVERIES = (StraightRetry(), CurlRetries(), PartialStep(), ShortExtension())
ENDINGS = (CatchUp(), Retreat())

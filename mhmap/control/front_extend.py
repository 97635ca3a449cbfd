"""Front-Extend (section 5.11.1): the front slides from the anchored posture to a straight (or
followed, or curled) front while the rear anchor holds; an obstructed tip ends it early."""
from __future__ import annotations

import math

import numpy as np

from .behaviour import HoldSlideTransition, convergence_weights
from .shape import follow_target
from .side import Side
from .stage import Stage


class FrontExtend(Stage):
    """Front-Extend (5.11.1): HoldSlideTransition from the anchored posture to a straight front,
    c from 8 to 20 (joints counted from the tip).

    Compliance (5.9): the ``extend.lead`` joints nearest the tip run at the low
    ``extend.lead_torque`` so that a lateral impact bends the head along the wall ("the walls
    will guide the movement of the snake but not otherwise hinder the behavior"); the rest of the
    extending joints run at the moderate ``extend.torque``.

    Obstruction (5.11.1: "the tip's movement will stop"): the tip position in the frame of the
    rear segment (kinematics only, the rear being anchored) is tracked; an obstruction is
    declared when, while the slide is still commanding more extension, the tip's distance from
    the rear gained less than ``obst_eps`` over ``obst_window`` ticks and lags the commanded
    extension by more than ``obst_gap``. A tip that is turned aside by a bend keeps gaining
    distance and is not an obstruction; lagging the straight command at the end of the slide is
    not one either."""
    name = "front_extend"

    def __init__(self, driver, side, cfg, bias: float = 0.0, follow=None, reach: float | None = None):
        super().__init__(driver, side, cfg)
        self.bias = float(bias)
        # joints straightened: the slide's c runs up to ``reach`` (default extend.slide_c_to)
        self.reach = float(cfg.extend.slide_c_to if reach is None else reach)
        # shape-following extension (5.9, 5.11.1): per joint (absolute index) the wall-given
        # shape the front had when it was last anchored in a bend; None = extend straight
        self.follow = None if follow is None else np.asarray(follow, float).copy()

    def extension(self, phi) -> float:
        return float(np.linalg.norm(self.tip_from_rear(phi)))

    def target(self) -> np.ndarray:
        """The extended posture: straight (or the followed shape), with the lead joints nearest
        the tip curled by ``bias`` rad each (a recovery retry that steers the head towards one
        wall; on a followed shape the curl steers it further round the bend it is in)."""
        x = self.cfg.extend
        t = np.zeros(self.side.n)
        if self.follow is not None:
            t = follow_target(self.follow, self.side, x.follow_shift, x.follow_upto, x.follow_from)
        if self.bias:
            curl = self.side.index_from_front < self.curl_joints()
            t[curl] = (t[curl] if self.follow is not None else 0.0) + self.bias
        return t

    def curl_joints(self) -> int:
        """Lead joints curled by the bias: at most ``recovery.curl_turn`` rad of total turn, so
        larger curls bend fewer joints nearer the tip (with curl_turn 1.6: 0.2 → 8, 0.4 → 4,
        0.8 → 2 joints); a sharper curl on the whole lead hooked the head back against the inner
        wall of the branch in Bullet (L_left)."""
        if not self.bias:
            return 0
        n = int(math.floor(self.cfg.recovery.curl_turn / abs(self.bias) + 1e-9))
        return max(1, min(self.cfg.extend.lead, n))

    def _slide(self, hst, limit: int):
        """Run the slide tick by tick (at most ``limit`` ticks); returns (obstructed, e, e_cmd):
        the tip's distance from the rear and the commanded one when it ended."""
        x = self.cfg.extend
        tips = []
        e = e_cmd = self.extension(self.phi)
        for _ in range(limit):
            o = hst.step()
            tip = self.tip_from_rear(self.phi)
            e, e_cmd = float(np.linalg.norm(tip)), self.extension(o.alpha)
            tips.append(tip)
            if len(tips) > x.obst_window:
                # progress = gain in the tip's distance from the rear: a head turned by a bend
                # still gains it, a head buckling against an end wall does not
                gained = e - float(np.linalg.norm(tips[-1 - x.obst_window]))
                if gained < x.obst_eps and e_cmd - e > x.obst_gap:
                    return True, e, e_cmd
            yield self.out(o.alpha)
            if hst.done:
                break
        return False, e, e_cmd

    def run(self):
        cfg, side, x = self.cfg, self.side, self.cfg.extend
        ifr = side.index_from_front
        straight = self.target()
        c_to = self.reach
        c_from = min(float(x.slide_c_from), c_to)
        ext = convergence_weights(ifr, c_to) > 0.5
        torque = np.where(ext, x.torque, cfg.torque.high)
        torque[ifr < x.lead] = x.lead_torque
        self.trq = torque
        self.owned = ext.copy()
        hst = HoldSlideTransition(self.cmd, straight, ifr, c_from, c_to, x.slide_steps)
        tip0 = self.tip_from_rear(self.phi)
        e0 = self.extension(self.phi)
        limit = int((c_to - c_from + 2) * (x.slide_steps + 2) * 4)
        obstructed, e, e_cmd = yield from self._slide(hst, limit)
        if obstructed:
            # abort at the current posture (5.11.1)
            hold = self.cmd.copy()
            hold[ext] = self.phi[ext]
            yield self.out(hold)
        else:
            yield from self.settle(side.joints(0, side.n - 1), cfg.settle.settle_max)
            e, e_cmd = self.extension(self.phi), self.extension(self.cmd)
        self._log(obstructed, tip0, e0, e, e_cmd)
        yield from self.settle(side.joints(int(x.slide_c_to) + 2, side.n - 1))
        return "stalled" if obstructed else "ok"

    def _log(self, obstructed: bool, tip0, e0: float, e: float, e_cmd: float) -> None:
        lead = self.side.index_from_front < self.cfg.extend.lead
        err = self.phi[lead] - self.cmd[lead]
        tip = self.tip_from_rear(self.phi)
        self.flags["obstructed"] = bool(obstructed)
        self.flags["bias"] = self.bias
        # how the walls deflected the compliant lead joints (5.9): signed sum and worst error
        self.flags["lead_err_sum"] = round(float(np.sum(err)), 4)
        self.flags["lead_err_max"] = round(float(np.max(np.abs(err))), 4) if err.size else 0.0
        self.flags["extension"] = [round(e0, 3), round(e, 3), round(e_cmd, 3)]
        self.flags["tip_moved"] = round(float(np.linalg.norm(tip - tip0)), 3)


def followed_shape(driver, forward: bool, cfg) -> np.ndarray | None:
    """The front shape a shape-following Front-Extend goes to (``ExtendConfig.follow``, 5.9):
    the one the last front anchor kept from the walls, when it was in the same direction and
    still bends (more than ``follow_min`` within ``follow_upto`` joints of the tip); otherwise
    None (extend straight)."""
    x = cfg.extend
    if not x.follow:
        return None
    fs = getattr(driver, "front_shape", None)
    if fs is None or fs[0] != forward:
        return None
    side = Side(driver.n, forward)
    shape = np.asarray(fs[1], float)
    near = side.index_from_front <= x.follow_upto
    if not np.any(np.abs(shape[near]) > x.follow_min):
        return None
    return shape

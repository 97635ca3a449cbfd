"""The adaptive concertina step (section 5.11): Rest → Front-Extend → Front-Anchor → Back-Extend
→ Back-Anchor → Rest, with adaptive anchoring (Algorithm 5, sections 5.4, 5.11.2, 5.11.4).

All stages are reversible (section 5.6): ``Side`` maps "t-th joint from the front tip" to a
joint index, the front being the head when moving forwards and the tail when moving backwards.

Each stage is a time-driven ``GenBehaviour`` stepped by ``Driver`` every 10 ms. Control bits
(prescriptive stability) are 1 on joints the stage has moved since it started and on compliant
joints (a compliant joint is, by design, not immobilized).
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry.kinematics import joint_points, segment_poses
from .behaviour import GenBehaviour, HoldSlideTransition, HoldTransition, Output, convergence_weights
from .fitting import AnchorCurve, chain_angles, fit_curve
from .params import GaitConfig

STATUSES = ("ok", "stalled", "anchor_failed", "slipped")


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


def follow_target(shape, side: Side, shift: int, upto: int, skip: int = 0) -> np.ndarray:
    """Shape-following Front-Extend target (5.9: the walls guide the body): the bend the walls
    gave the front (``shape``, absolute joint indices) moved ``shift`` joints towards the rear,
    because the extension carries the body that far along a bend that stays put in the world;
    the ``shift`` joints nearest the tip extend straight (on into the new pipe) and joints
    more than ``upto`` from the tip are not used, nor the ``skip`` nearest the tip (the curl
    of an accepted retry is a command, not a shape the walls gave)."""
    shape = np.asarray(shape, float)
    ifr = side.index_from_front
    by_t = np.zeros(side.n)
    by_t[ifr] = shape
    out_t = np.zeros(side.n)
    hi = min(side.n, int(upto) + 1)
    src = np.arange(hi) - int(shift)
    ok = src >= int(skip)
    out_t[:hi][ok] = by_t[src[ok]]
    return out_t[ifr]


def bend_joints(phi, window: int, min_turn: float) -> np.ndarray:
    """Joints lying in a bend of the body (5.9: the shape the walls give it), from joint angles
    only: joint j is in a bend when the mean heading of the ``window`` segments ahead of it
    differs from that of the ``window`` segments behind it by at least ``min_turn`` rad. Anchor
    waves of about one period per window average out; a corner does not. Bool per joint."""
    phi = np.asarray(phi, float)
    n = phi.size
    w = int(window)
    if w < 1:
        raise ValueError(f"bend_joints: window must be >= 1 segment, got {window}")
    h = np.concatenate([[0.0], np.cumsum(phi)])          # segment headings, segment 0 = 0
    c = np.concatenate([[0.0], np.cumsum(h)])           # prefix sums of the headings
    out = np.zeros(n, bool)
    for j in range(n):                                    # joint j between segments j and j+1
        lo, hi = max(0, j + 1 - w), min(n + 1, j + 1 + w)
        behind = (c[j + 1] - c[lo]) / (j + 1 - lo)
        ahead = (c[hi] - c[j + 1]) / (hi - j - 1)
        out[j] = abs(ahead - behind) >= float(min_turn)
    return out


def _runs(b) -> list[tuple[int, int]]:
    """(first, last) indices of the runs of True in the bool sequence ``b``."""
    b = np.concatenate(([False], np.asarray(b, bool), [False])).astype(np.int8)
    d = np.diff(b)
    return list(zip(np.nonzero(d == 1)[0].tolist(), (np.nonzero(d == -1)[0] - 1).tolist()))


def corner_runs(flags, side: Side, min_len: int = 3) -> np.ndarray:
    """The ``bend_joints`` flags (absolute joint index) kept only in runs of at least ``min_len``
    neighbouring joints: a corner flags a run, an anchor wave's crest 1-2 joints."""
    f = np.asarray(flags, bool)
    order = side.joints(0, side.n - 1)
    out = np.zeros(f.size, bool)
    for t, e in _runs(f[order]):
        if e - t + 1 >= min_len:
            out[t:e + 1] = True
    res = np.zeros_like(f)
    res[order] = out
    return res


def corner_centre(phi, side: Side, window: int, min_turn: float, lo: int, hi: int,
                  centred: bool = False) -> float | None:
    """Where the body lies round a corner, from joint angles only (5.9): the centre (joints from
    the front tip, mean of the run's ends) of the first run (>= 3 joints) of ``bend_joints`` that starts at or
    beyond ``lo`` joints from the tip (``centred``: whose centre is at or beyond ``lo``, so a
    corner reaching into the front anchor counts), when that centre is at most ``hi``; otherwise None."""
    if lo < 0 or hi < lo:
        raise ValueError(f"corner_centre: need 0 <= lo <= hi, got lo={lo}, hi={hi}")
    # runs of >= 3 flagged joints (corner_runs), ordered from the tip; a run that began before
    # lo (the head's curl) is skipped unless ``centred`` and its centre lies at or beyond lo
    b = corner_runs(bend_joints(phi, window, min_turn), side)[side.joints(0, side.n - 1)]
    for t, e in _runs(b):
        c = 0.5 * (t + e)
        if (c if centred else t) >= lo:
            return c if c <= hi else None
    return None


def back_corner_joints(phi, side: Side, merge: int, window: int, min_turn: float) -> np.ndarray:
    """The back-half joints lying in a corner (``corner_runs`` of ``bend_joints``, 5.9: the
    shape the walls give the body), for the back anchor to keep (``GaitConfig.back_corner_turn``):
    from merge + 2 joints from the tip (not the merge's neighbours) to the last half window before
    the rear tip (too few segments behind to judge). Bool per joint (absolute index)."""
    if not 0 <= merge < side.n:
        raise ValueError(f"back_corner_joints: merge joint {merge} outside 0..{side.n - 1}")
    c = corner_runs(bend_joints(phi, window, min_turn), side)
    ifr = side.index_from_front
    return c & (ifr >= merge + 2) & (ifr <= side.n - 1 - window // 2)


def smoothed_front_target(phi, side: Side, seg_length: float, window: int, upto: int) -> np.ndarray:
    """Smoothed Front-Extend target (5.9, 5.11.1): instead of a straight front, the front joints
    0..``upto`` go onto the body's own centreline — the joint positions averaged over ``window``
    joints (about one anchor period, which cancels the anchor waves and keeps a bend the walls
    gave the body) — and on along its last tangent; joints further back keep their angles.
    A bend the body already lies in is kept, a straight pipe gives a straight front."""
    phi = np.asarray(phi, float)
    n_pts = side.n + 2                                   # N + 1 points, tail tip .. head tip
    pts = joint_points(phi, seg_length, root=0)
    if not side.forward:
        pts = pts[::-1]                                  # rear tip .. front tip in travel order
    h = max(1, int(window) // 2)
    q = np.array([pts[m - h:m + h + 1].mean(axis=0) for m in range(h, n_pts - h)])
    m0 = (n_pts - 2) - int(upto)                         # point of joint t = upto
    out = phi.copy()
    c = pts[m0].copy()
    d = c - pts[m0 - 1]
    h_prev = math.atan2(d[1], d[0])
    # path progress: start at the smoothed point nearest to the held joint
    k = int(np.argmin(np.linalg.norm(q - c, axis=1)))
    sgn = 1.0 if side.forward else -1.0
    for t in range(int(upto), -1, -1):
        nxt = None
        while k < len(q) - 1:
            a, b = q[k], q[k + 1]
            if np.linalg.norm(b - c) >= seg_length:
                # the crossing of the circle |x - c| = l on segment a-b (bisection)
                lo, hi = 0.0, 1.0
                if np.linalg.norm(a - c) >= seg_length:
                    lo = 0.0
                    nxt = a
                else:
                    for _ in range(30):
                        mid = 0.5 * (lo + hi)
                        if np.linalg.norm(a + mid * (b - a) - c) < seg_length:
                            lo = mid
                        else:
                            hi = mid
                    nxt = a + hi * (b - a)
                break
            k += 1
        if nxt is None:                                  # past the smoothed path: on along its tangent
            tan = q[-1] - q[-2]
            nxt = c + seg_length * tan / max(np.linalg.norm(tan), 1e-12)
        d = nxt - c
        hh = math.atan2(d[1], d[0])
        out[side.joint(t)] = sgn * math.atan2(math.sin(h_prev - hh), math.cos(h_prev - hh))
        c = c + seg_length * np.array([math.cos(hh), math.sin(hh)])
        h_prev = hh
    return out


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
        bits = self.touched | self.owned | (self.trq < self.cfg.torque_high - 1e-9)
        return Output(self.cmd.copy(), self.trq.copy(), bits)

    def steps_for(self, target, base: int | None = None) -> int:
        base = self.cfg.transition_steps if base is None else base
        delta = float(np.nanmax(np.abs(np.asarray(target) - self.cmd))) if np.size(target) else 0.0
        return max(base, int(math.ceil(delta / self.cfg.max_rate)))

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
        for k in range(self.cfg.settle_max if max_ticks is None else max_ticks):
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

    def amplitude_search(self, make, joints_of, start_amp: float = 0.0, relative: bool = False, log=None):
        """Algorithm 5. ``make(A)`` → (posture, complete); ``joints_of(A)`` → joints of the anchor
        curve. Returns (result, A) with result "ok", "short" (not enough segments for A) or
        "too_wide" (no contact below the amplitude limit). ``relative``: contact is flagged on
        the joint error in excess of the one each joint had when the search started. ``log`` (a
        list, diagnosis only): one entry per amplitude tried, [A, contact, worst joint from the
        tip, its error, joints from the tip over the threshold]."""
        a_cfg = self.d_anchor
        a_hat, a_min, a_max, da = start_amp, start_amp, math.inf, a_cfg.amp_step
        result = "ok"
        # errors the joints already had before any amplitude (anchor_rel_error)
        e0 = np.abs(self.phi - self.cmd) if (relative and self.phi is not None) else None
        while (a_max - a_min >= a_cfg.amp_tol) and (da >= a_cfg.amp_min_step):
            a_hat += da
            if a_hat > self.cfg.amp_limit:
                result = "too_wide"
                break
            posture, complete = make(a_hat)
            if not complete:
                result = "short"
                break
            js = joints_of(a_hat)
            yield from self.move(posture, steps=self.steps_for(posture, self.cfg.amp_transition_steps), settle_joints=js)
            flag = self.joint_error(js, e0) > a_cfg.contact_error
            if log is not None:
                # diagnosis: which joints (counted from the front tip) carry the error
                jj = np.asarray(js, int)
                err = np.abs(self.phi[jj] - self.cmd[jj]) - (0.0 if e0 is None else e0[jj])
                ifr = self.side.index_from_front[jj]
                over = [int(t) for t, x in zip(ifr, err) if x > a_cfg.contact_error]
                w = int(np.argmax(err)) if err.size else 0
                log.append([round(a_hat, 4), bool(flag), int(ifr[w]) if err.size else -1,
                            round(float(err[w]), 3) if err.size else 0.0, over])
            if not flag:
                a_min = a_hat
            else:
                a_max = a_hat
                da /= 2.0
                a_hat = a_min
                posture, _ = make(a_hat)
                yield from self.move(posture, steps=self.steps_for(posture, self.cfg.amp_transition_steps),
                                     settle_joints=js)
        if result != "ok" and a_min > start_amp:
            posture, _ = make(a_min)
            yield from self.move(posture, settle_joints=joints_of(a_min))
        self.flags.setdefault("amplitudes", []).append(round(a_min, 4))
        self.last_a_max = a_max          # the smallest amplitude seen over the threshold (or inf)
        return result, a_min

    @property
    def d_anchor(self):
        from ..config import AnchorConfig
        return getattr(self.d, "anchor_cfg", AnchorConfig())

    def tip_from_rear(self, phi) -> np.ndarray:
        """The front tip's position in the frame of the rear segment (kinematics only)."""
        pts = joint_points(phi, self.d.robot.seg_length, root=self.side.rear_segment)
        return pts[-1] if self.side.forward else pts[0]


class Rest(Stage):
    """Rest-State: hold the posture (bits 0) until the whole snake is stable, bounded."""
    name = "rest"

    def run(self):
        self.trq = np.full(self.side.n, self.cfg.torque_high)
        ok = yield from self.settle(None, self.cfg.rest_max)
        self.flags["stable"] = bool(ok)
        return "ok"


class FrontExtend(Stage):
    """Front-Extend (5.11.1): HoldSlideTransition from the anchored posture to a straight front,
    c from 8 to 20 (joints counted from the tip).

    Compliance (5.9): the ``extend_lead`` joints nearest the tip run at the low
    ``torque_extend_lead`` so that a lateral impact bends the head along the wall ("the walls
    will guide the movement of the snake but not otherwise hinder the behavior"); the rest of the
    extending joints run at the moderate ``torque_extend``.

    Obstruction (5.11.1: "the tip's movement will stop"): the tip position in the frame of the
    rear segment (kinematics only, the rear being anchored) is tracked; an obstruction is
    declared when, while the slide is still commanding more extension, the tip has moved less
    than ``obst_eps`` in any direction over ``obst_window`` ticks and lags the commanded
    extension by more than ``obst_gap``. A tip that is turned aside by a bend keeps moving and is
    not an obstruction; lagging the straight command at the end of the slide is not one either."""
    name = "front_extend"

    def __init__(self, driver, side, cfg, bias: float = 0.0, follow=None, reach: float | None = None):
        super().__init__(driver, side, cfg)
        self.bias = float(bias)
        # joints straightened: the slide's c runs up to ``reach`` (default cfg.slide_c_to)
        self.reach = float(cfg.slide_c_to if reach is None else reach)
        # shape-following extension (5.9, 5.11.1): per joint (absolute index) the wall-given
        # shape the front had when it was last anchored in a bend; None = extend straight
        self.follow = None if follow is None else np.asarray(follow, float).copy()

    def extension(self, phi) -> float:
        return float(np.linalg.norm(self.tip_from_rear(phi)))

    def target(self) -> np.ndarray:
        """The extended posture: straight, or with the ``extend_lead`` joints nearest the tip
        curled by ``bias`` rad each (a recovery retry that steers the head towards one wall)."""
        t = np.zeros(self.side.n)
        if self.cfg.extend_smooth and self.phi is not None:
            t = smoothed_front_target(self.phi, self.side, self.d.robot.seg_length,
                                      self.cfg.extend_smooth_window, int(self.cfg.slide_c_to))
        if self.follow is not None:
            t = follow_target(self.follow, self.side, self.cfg.extend_follow_shift, self.cfg.extend_follow_upto,
                              self.cfg.extend_follow_from)
        if self.bias:
            curl = self.side.index_from_front < self.curl_joints()
            # on a followed shape the curl steers the head further round the bend it is in
            t[curl] = (t[curl] if self.follow is not None else 0.0) + self.bias
        return t

    def curl_joints(self) -> int:
        """Lead joints curled by the bias: at most ``extend_retry_turn`` rad of total turn, so
        larger curls bend fewer joints nearer the tip (0.2 → 8, 0.4 → 4, 0.8 → 2 joints with the
        defaults); a sharper curl on the whole lead hooked the head back against the inner wall
        of the branch in Bullet (L_left)."""
        if not self.bias:
            return 0
        n = int(math.floor(self.cfg.extend_retry_turn / abs(self.bias) + 1e-9))
        return max(1, min(self.cfg.extend_lead, n))

    def run(self):
        cfg, side = self.cfg, self.side
        ifr = side.index_from_front
        straight = self.target()
        c_to = self.reach
        c_from = min(float(cfg.slide_c_from), c_to)
        ext = convergence_weights(ifr, c_to) > 0.5
        torque = np.where(ext, cfg.torque_extend, cfg.torque_high)
        torque[ifr < cfg.extend_lead] = cfg.torque_extend_lead
        if cfg.extend_bend_turn is not None and self.follow is None and self.phi is not None:
            # keep the bend the body lies in (a corner behind the head) instead of straightening it
            keep = bend_joints(self.phi, cfg.extend_bend_window, cfg.extend_bend_turn) & ext & (ifr >= cfg.extend_lead)
            straight = straight.copy()
            straight[keep] = self.phi[keep]
            torque[keep] = cfg.torque_extend_lead if cfg.extend_bend_torque is None else cfg.extend_bend_torque
            self.flags["bend_kept"] = int(np.sum(keep))
        self.trq = torque
        self.owned = ext.copy()
        hst = HoldSlideTransition(self.cmd, straight, ifr, c_from, c_to, cfg.slide_steps)
        tips = []
        limit = int((c_to - c_from + 2) * (cfg.slide_steps + 2) * 4)
        obstructed = False
        tip0 = self.tip_from_rear(self.phi)
        e0 = self.extension(self.phi)
        e_cmd0 = self.extension(self.cmd)
        e = e_cmd = e0
        for _ in range(limit):
            o = hst.step()
            tip = self.tip_from_rear(self.phi)
            e, e_cmd = float(np.linalg.norm(tip)), self.extension(o.alpha)
            tips.append(tip)
            if len(tips) > cfg.obst_window:
                # progress = gain in the tip's distance from the rear: a head turned by a bend
                # still gains it, a head buckling against an end wall does not
                past = tips[-1 - cfg.obst_window]
                if self.bias and cfg.retry_motion_progress:
                    # a curled retry is meant to move the tip sideways (into a bend or an
                    # opening): only a tip that stops moving altogether is obstructed there;
                    # whether the retry got anywhere is judged afterwards (step.retry_accepted)
                    gained = float(np.linalg.norm(tip - past))
                else:
                    gained = e - float(np.linalg.norm(past))
                # lag of the tip behind the command; relative: only the lag that grew during
                # this extension (in a bend the walls hold the body off its commanded shape
                # from the start, which is no obstruction)
                lag = e_cmd - e
                if cfg.obst_relative:
                    lag = min(lag, (e_cmd - e_cmd0) - (e - e0))
                if gained < cfg.obst_eps and lag > cfg.obst_gap:
                    obstructed = True
                    break
            yield self.out(o.alpha)
            if hst.done:
                break
        if obstructed:
            # abort at the current posture (5.11.1)
            hold = self.cmd.copy()
            hold[ext] = self.phi[ext]
            yield self.out(hold)
        else:
            yield from self.settle(side.joints(0, side.n - 1), cfg.settle_max)
            e, e_cmd = self.extension(self.phi), self.extension(self.cmd)
        tip = self.tip_from_rear(self.phi)
        lead = ifr < cfg.extend_lead
        err = self.phi[lead] - self.cmd[lead]
        self.flags["obstructed"] = bool(obstructed)
        self.flags["bias"] = self.bias
        # how the walls deflected the compliant lead joints (5.9): signed sum and worst error
        self.flags["lead_err_sum"] = round(float(np.sum(err)), 4)
        self.flags["lead_err_max"] = round(float(np.max(np.abs(err))), 4) if err.size else 0.0
        self.flags["extension"] = [round(e0, 3), round(e, 3), round(e_cmd, 3)]
        self.flags["tip_moved"] = round(float(np.linalg.norm(tip - tip0)), 3)
        yield from self.settle(side.joints(int(cfg.slide_c_to) + 2, side.n - 1))
        return "stalled" if obstructed else "ok"


class Retract(Stage):
    """Back to a given posture (the anchored posture the step started from) by a smooth move at
    high torque: after a stalled Front-Extend the front re-forms its previous anchor instead of
    anchoring against the obstacle (straightening against an end wall shoved the whole body back
    by 0.6-1.3 m in Bullet)."""
    name = "retract"

    def __init__(self, driver, side, cfg, posture):
        super().__init__(driver, side, cfg)
        self.posture = np.asarray(posture, float).copy()

    def run(self):
        self.owned[:] = np.abs(self.posture - self.cmd) > 1e-3
        yield from self.move(self.posture, torque=np.full(self.side.n, self.cfg.torque_high))
        return "ok"


class FrontAnchor(Stage):
    """Front-Anchor (5.11.2): a 3-point anchor on 1.25 periods of a sine rooted at the merge joint
    (7 from the tip: 8 segments), amplitude by Algorithm 5, then the jerk test; on too few
    segments or an insecure anchor, retry with the merge joint 2 joints further in."""
    name = "front_anchor"

    def __init__(self, driver, side, cfg, merge: int | None = None, jerk: bool = True, keep_shape: bool = False,
                 skip: int = 0):
        super().__init__(driver, side, cfg)
        self.jerk = jerk
        # skip: the joints nearest the tip that keep their measured (wall-given) shape at the
        # compliant lead torque; the anchor curve goes on the next front_merge + 1 joints (a head
        # turned into a bend stays there instead of being levered out by the sine, 5.9)
        self.skip = max(0, int(skip)) if keep_shape else 0
        self.merge0 = (cfg.front_merge if merge is None else merge) + self.skip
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
        cfg, side, l = self.cfg, self.side, self.d.robot.seg_length

        def make(amp):
            curve = AnchorCurve((amp, amp), cfg.front_period, extent=cfg.front_periods * cfg.front_period)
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
        self.owned[side.joints(0, int(cfg.slide_c_to) + 1)] = True
        if self.keep_shape:
            self.base = np.asarray(self.phi, float).copy()
        self.flags["keep_shape"] = self.keep_shape
        turn = abs(float(np.sum(self.base[side.joints(0, self.merge0)])))
        self.flags["front_turn"] = round(turn, 3)
        if self.keep_shape and cfg.anchor_bent_hook is not None and turn >= cfg.anchor_bent_hook:
            # hook anchor (5.9): a head the walls turned into a bend is held rigidly in that
            # shape; wedged round the corner it resists the pull of Back-Extend without a sine
            k = self.merge0
            js = side.joints(0, k)
            torque = np.full(side.n, cfg.torque_high)
            yield from self.move(self.base, torque=torque, settle_joints=js)
            amp = 0.0
            if cfg.anchor_hook_curl:
                # a bend of constant curvature slides round the corner like a train on its
                # track: curl it tighter than the walls allow (Algorithm 5 on the extra curl per
                # joint, contact = joint error) so that it wedges across the corner
                sign = 1.0 if np.sum(self.base[js]) >= 0 else -1.0

                def make(a):
                    p = self.cmd.copy()
                    p[js] = self.base[js] + sign * a
                    return p, True
                _, amp = yield from self.amplitude_search(make, lambda a: js)
            self.front_angle = float(self.cmd[side.joint(k)])
            self.flags.update(merge=k, amplitude=round(amp, 4), hook=True, attempts=1)
            return "ok"
        for attempt in range(cfg.front_retries + 1):
            k = self.merge0 + 2 * attempt
            if k + 5 >= side.n:
                break
            self.flags["skip"] = self.skip
            self.merge = k
            anchor = side.joints(self.skip, k)
            torque = np.full(side.n, cfg.torque_compliant)
            rear = side.joints(int(cfg.slide_c_to) + 2, side.n - 1)
            torque[rear] = cfg.torque_high
            torque[side.joints(0, k)] = cfg.torque_high
            if self.skip:
                torque[side.joints(0, self.skip - 1)] = cfg.torque_extend_lead
            # restart from a straight front
            start = self.cmd.copy()
            start[side.joints(0, k)] = self.base_for(k)
            yield from self.move(start, torque=torque, settle_joints=anchor)
            result, amp = yield from self.amplitude_search(self._make(k), lambda a: anchor,
                                                           relative=cfg.anchor_rel_error)
            self.flags["attempts"] = attempt + 1
            if result == "ok":
                found = amp
                if cfg.anchor_over_threshold and math.isfinite(self.last_a_max):
                    # 5.4: "a snug fit that is just over the error threshold": the smallest
                    # amplitude that flagged contact, not the largest that did not
                    amp = self.last_a_max
                if cfg.anchor_narrow_margin is not None and amp < cfg.anchor_narrow_margin[0]:
                    amp = amp + float(cfg.anchor_narrow_margin[1])
                if cfg.anchor_wide_scale is not None and amp > cfg.anchor_wide_scale[0]:
                    amp = amp * float(cfg.anchor_wide_scale[1])
                # past first contact by a margin (the last amplitude without contact is the
                # lightest anchor that touches; in Bullet it slid in 0.3/0.6 m pipes)
                amp = amp * cfg.anchor_amp_scale + cfg.anchor_amp_margin
                if amp != found:
                    yield from self.move(self._make(k)(amp)[0], settle_joints=anchor)
            if result != "ok":
                self.flags["last_failure"] = result
                continue
            secure = (yield from self.jerk_test(k)) if (self.jerk and self.cfg.jerk_test) else True
            if secure:
                self.front_angle = float(self.cmd[side.joint(k)])
                self.flags["merge"] = k
                self.flags["amplitude"] = amp
                return "ok"
            self.flags["last_failure"] = "jerk"
        return "anchor_failed"

    def jerk_test(self, k):
        """Sudden moves of joints k+1..k+4 through (0, −60°, 0, +60°); the anchor segments'
        kinematic positions (from the rear, assumed anchored) must stay within ``jerk_tol``."""
        cfg, side, l = self.cfg, self.side, self.d.robot.seg_length
        jj = side.joints(k + 1, k + 4)
        segs = [side.front_segment - (m if side.forward else -m) for m in range(k + 1)]
        segs = [s for s in segs if 0 <= s <= side.n]

        # measured from the first back-anchored segment (assumed immobile), not the far tail
        t_ref = min(side.n - 1, int(cfg.slide_c_to) + 2)
        ref_seg = side.joint(t_ref) if side.forward else side.joint(t_ref) + 1

        def anchor_xy(phi):
            return segment_poses(phi, l, root=ref_seg)[segs, :2]

        ref = anchor_xy(self.phi)
        saved = self.cmd.copy()
        trq = self.trq.copy()
        trq[jj] = cfg.jerk_torque
        self.trq = trq
        worst = 0.0
        for a in (0.0, -cfg.jerk_angle, 0.0, cfg.jerk_angle):
            p = self.cmd.copy()
            p[jj] = a
            self.cmd = p
            for _ in range(cfg.jerk_ticks):
                yield self.out()
                worst = max(worst, float(np.max(np.linalg.norm(anchor_xy(self.phi) - ref, axis=1))))
        yield from self.move(saved, settle_joints=side.joints(0, k))
        worst = max(worst, float(np.max(np.linalg.norm(anchor_xy(self.phi) - ref, axis=1))))
        self.flags.setdefault("jerk", []).append(round(worst, 4))
        return worst <= cfg.jerk_tol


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
        # corner-keeping back half (GaitConfig.back_bend_turn): joints lying in a bend keep their
        # measured angle (the walls' shape, 5.9) instead of being straightened against them
        self.kept = np.zeros(side.n)
        if cfg.back_bend_turn is not None and self.phi is not None:
            keep = back_corner_joints(self.phi, side, self.merge, cfg.extend_bend_window, cfg.back_bend_turn)
            self.kept[keep] = self.phi[keep]
            target[keep] = self.phi[keep]
            self.flags["back_kept"] = int(np.sum(keep))
        target[side.joint(self.merge)] = self.front_angle
        torque = np.full(side.n, cfg.torque_high)
        torque[back] = cfg.torque_compliant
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
    (eq. 5.5), rooted at the merge joint and spliced to the front anchor (α_k = α_front + α_back),
    added until the back segments run out. No jerk test."""
    name = "back_anchor"

    def __init__(self, driver, side, cfg, merge: int, front_angle: float, kept=None,
                 min_amp: float = 0.0, min_amp_before: float | None = None):
        super().__init__(driver, side, cfg)
        self.merge = merge
        self.front_angle = front_angle
        self.amps: list[float] = []
        # periods whose first joint lies before ``min_amp_before`` joints from the front tip
        # (a corner, tail catch-up) start their amplitude search at ``min_amp`` [m]
        self.min_amp = float(min_amp)
        self.min_amp_before = min_amp_before
        # per joint (absolute index): corner angles Back-Extend kept, added to the curve (5.8)
        self.kept = None if kept is None else np.asarray(kept, float).copy()

    def _make(self, amps_prefix):
        cfg, side, l, k = self.cfg, self.side, self.d.robot.seg_length, self.merge
        back = side.joints(k, side.n - 1)

        def make(amp):
            amps = tuple(amps_prefix) + (amp,)
            curve = AnchorCurve(amps, cfg.back_period)
            ang, m, complete = side.chain(curve, k, False, l)
            p = self.cmd.copy()
            # the tail behind the curve: straight, or as Back-Extend left it (back_keep_tail)
            p[back] = self.tail[back] if cfg.back_keep_tail else 0.0
            side.apply_chain(p, k, ang, False)
            if self.kept is not None and len(ang) > 1:
                on = side.joints(k + 1, min(side.n - 1, k + len(ang) - 1))
                p[on] += self.kept[on]               # the corner stays in the curve (splice)
            p[side.joint(k)] += self.front_angle     # splice merge (5.8)
            self._used = m
            if cfg.back_keep_tail:
                # compliant beyond the joints the curve sets (5.9): the tail is dragged along
                trq = np.full(side.n, cfg.torque_high)
                beyond = side.joints(min(side.n - 1, k + len(ang)), side.n - 1) if k + len(ang) < side.n else []
                trq[beyond] = cfg.torque_compliant if cfg.back_tail_torque is None else cfg.back_tail_torque
                self.trq = trq
            return p, complete
        return make

    def _count_prefix(self) -> int:
        """Segments used by the periods already anchored."""
        if not self.amps:
            return 0
        curve = AnchorCurve(tuple(self.amps), self.cfg.back_period)
        heads, _ = fit_curve(curve, self.side.n - self.merge, self.d.robot.seg_length)
        return len(heads)

    def run(self):
        side, cfg, k = self.side, self.cfg, self.merge
        self.trq = np.full(side.n, cfg.torque_high)
        self.owned[side.joints(k, side.n - 1)] = True
        self.tail = np.asarray(self.phi if self.phi is not None else self.cmd, float).copy()
        if cfg.back_corner_turn is not None:
            # the corner as Back-Extend left it (GaitConfig.back_corner_turn): spliced into the curve
            corner = back_corner_joints(self.tail, side, k, cfg.extend_bend_window, cfg.back_corner_turn)
            if self.kept is None:
                self.kept = np.zeros(side.n)
            self.kept[corner] = self.tail[corner]
            self.flags["back_corner"] = sorted(int(t) for t in side.index_from_front[corner])
        start_amp = 0.0
        while True:
            make = self._make(self.amps)
            # does one more full period still fit with the remaining segments?
            probe_amp = max(start_amp, 0.05)
            _, complete = make(probe_amp)
            if not complete:
                break
            make(0.0)
            used_prev = self._used_prev = self._count_prefix()

            def joints_of(a, used_prev=used_prev, make=make):
                make(a)
                lo = min(side.n - 1, k + max(0, used_prev - 1))
                return side.joints(lo, min(side.n - 1, k + self._used))

            slog = []
            start_amp = period_start_amp(k + max(0, used_prev - 1), self.min_amp, self.min_amp_before)
            result, amp = yield from self.amplitude_search(make, joints_of, start_amp=start_amp,
                                                           relative=cfg.back_rel_error, log=slog)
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

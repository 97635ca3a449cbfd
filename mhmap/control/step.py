"""One adaptive concertina step as a bounded sequence of stages (section 5.11, Figure 5.13).

``concertina_step`` runs Front-Extend → Front-Anchor → Back-Extend → Back-Anchor → Rest on a
``Driver`` and returns a ``StepResult`` whose status is one of "ok", "stalled" (tip obstruction
during Front-Extend, or a stage ran out of ticks), "anchor_failed" (the front anchor failed
after its retries) or "slipped" (a weak front anchor, section 4.2; optionally also when the
active references disagree, ``GaitConfig.slip_spread``). ``initial_anchor`` makes the first
Rest-State from the straight start posture.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry.kinematics import joint_points
from ..motion.reference import largest_contiguous_run, pose_from
from .gait import BackAnchor, BackExtend, FrontAnchor, FrontExtend, Rest, Retract, Side, corner_centre, follow_target
from .params import GaitConfig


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


def reference_spread(driver) -> float:
    """Largest distance between body-frame estimates of the active references of the largest
    contiguous run (a slip indicator computed from joint data only)."""
    run = largest_contiguous_run(driver.refs.active)
    if run.size < 2:
        return 0.0
    l = driver.robot.seg_length
    est = np.array([pose_from(driver.phi, int(k), driver.refs.poses[k], driver.refs.body, l)[:2] for k in run])
    return float(np.max(np.linalg.norm(est - est.mean(axis=0), axis=1)))


def weak_contact_ratio(front_flags: dict, back_amps) -> float | None:
    """The front anchor's amplitude over the largest Back-Anchor amplitude of the same step
    (``GaitConfig.slip_weak_anchor``, the weak contact of section 4.2), or None when it is not
    defined: a hook anchor (its amplitude is a curl in rad), no amplitude, or no back period
    with a positive amplitude."""
    amp = front_flags.get("amplitude")
    back = [float(a) for a in (back_amps or ())]
    if front_flags.get("hook") or amp is None or not back or max(back) <= 0.0:
        return None
    return float(amp) / max(back)


def followed_shape(driver, forward: bool, cfg: GaitConfig):
    """The front shape a shape-following Front-Extend goes to (``GaitConfig.extend_follow``):
    the one the last front anchor kept from the walls, when it was in the same direction and
    still bends; otherwise None (extend straight)."""
    if not cfg.extend_follow:
        return None
    fs = getattr(driver, "front_shape", None)
    if fs is None or fs[0] != forward:
        return None
    side = Side(driver.n, forward)
    shape = np.asarray(fs[1], float)
    near = side.index_from_front <= cfg.extend_follow_upto
    if not np.any(np.abs(shape[near]) > cfg.extend_follow_min):
        return None
    return shape


def corner_reach(phi, side: Side, cfg: GaitConfig) -> float | None:
    """Reach of the step's Front-Extend slides with ``GaitConfig.extend_corner_turn``: the
    joints up to ``extend_corner_margin`` before the centre of the corner the body lies round
    (gait.corner_centre, from the Rest angles), when that centre is ``extend_corner_min`` to
    slide_c_to + 4 joints from the tip; None = the default reach (slide_c_to)."""
    if cfg.extend_corner_turn is None or phi is None:
        return None
    c = corner_centre(phi, side, cfg.extend_bend_window, cfg.extend_corner_turn,
                      int(cfg.extend_corner_min), int(cfg.slide_c_to) + 4)
    if c is None:
        return None
    r = float(math.floor(c)) - float(cfg.extend_corner_margin)
    r = max(float(cfg.extend_corner_min), r)
    return r if r < float(cfg.slide_c_to) else None


def front_turn(phi, side: Side, upto: int) -> float:
    """|Σ φ| over the joints 0..``upto`` from the front tip: how far the front turns (rad)
    between joint ``upto`` and the tip, from joint angles only (5.9: the walls deflect the
    compliant head; a head pushed straight into an end wall stays straight and only buckles,
    the buckle's alternating angles cancelling in the sum)."""
    phi = np.asarray(phi, float)
    if phi.shape != (side.n,):
        raise ValueError(f"front_turn: {phi.shape[0] if phi.ndim else 0} joint angles for a {side.n}-joint side")
    k = max(0, min(side.n - 1, int(upto)))
    return float(abs(np.sum(phi[side.joints(0, k)])))


def partial_allowed(gain: float, turn: float, cfg: GaitConfig) -> bool:
    """Whether an obstructed Front-Extend anchors where it stopped (the partial step,
    ``GaitConfig.partial_gain``): the tip got ``partial_gain`` further from the rear than at
    Rest and, with ``partial_min_turn``, the walls turned the front at least that much (a bend's
    outer wall, not an end wall)."""
    if cfg.partial_gain is None or gain < cfg.partial_gain:
        return False
    return cfg.partial_min_turn is None or turn >= cfg.partial_min_turn


def short_accepted(r: dict, cfg: GaitConfig, e_rest: float | None = None) -> bool:
    """Whether the short extension (``GaitConfig.extend_short_reach``, its stage log ``r``) got
    anywhere. ``extend_short_accept`` "gain": not obstructed and ``extend_retry_gain`` more
    distance of the tip from the rear than where it started (the posture the failed retries
    left; a front pressed against an end wall gains nothing: Bullet dead end, obstructed,
    +0.000 m). "rest": the tip ended ``partial_gain`` (0.1 m if None) further from the rear than
    at Rest (``e_rest``), obstructed or not — a partial step of a front lying in a bend."""
    if cfg.extend_short_accept == "rest":
        if e_rest is None:
            raise ValueError("short_accepted: extend_short_accept 'rest' needs the Rest extension e_rest")
        need = cfg.partial_gain if cfg.partial_gain is not None else 0.1
        return r["extension"][1] >= e_rest + need
    if cfg.extend_short_accept != "gain":
        raise ValueError(f"GaitConfig.extend_short_accept must be 'gain' or 'rest', got {cfg.extend_short_accept!r}")
    if r.get("status") != "ok" or r.get("obstructed"):
        return False
    return r["extension"][1] >= r["extension"][0] + cfg.extend_retry_gain


def retry_biases(cfg: GaitConfig, lead_err_sum: float) -> list:
    """Curl angles of the Front-Extend retries (rad per lead joint), in order: the sizes of
    ``cfg.extend_retry_biases`` on the side the walls deflected the compliant lead joints to
    (sign of Σ(φ − α) over them at the stall; positive when 0), then on the other side."""
    s = -1.0 if lead_err_sum < 0 else 1.0
    sizes = [abs(float(b)) for b in cfg.extend_retry_biases if b]
    return [s * b for b in sizes] + [-s * b for b in sizes]


def retry_accepted(r: dict, e_stop: float, cfg: GaitConfig) -> bool:
    """Whether a curled Front-Extend retry (its stage log ``r``) got past the obstruction: not
    obstructed itself, and either it gained ``extend_retry_gain`` of distance from the rear over
    the stop, or its head took the curled shape (lead joint errors ≤ ``extend_retry_shape_err``:
    free space on that side) while the tip moved ``extend_retry_move`` (a turn into a bend or a
    side opening). A curled head pressed against an end wall fails both."""
    if r.get("status") != "ok" or r.get("obstructed"):
        return False
    if r["extension"][1] >= e_stop + cfg.extend_retry_gain:
        return True
    if cfg.extend_retry_move is None:
        return False
    return r.get("tip_moved", 0.0) >= cfg.extend_retry_move and r.get("lead_err_max", 1e9) <= cfg.extend_retry_shape_err


def catch_up_corner(phi, side: Side, cfg: GaitConfig) -> float | None:
    """Where (joints from the front tip) the Rest posture lies round a corner for a tail
    catch-up (``GaitConfig.catch_up``): gait.corner_centre with window extend_bend_window and
    turn ``catch_up_turn``, a run starting beyond the front anchor's merge joint and centred at
    least half a window before the rear end; None = no corner (a straight body, e.g. pushed
    against an end wall: the stall stands)."""
    if phi is None:
        return None
    w = int(cfg.extend_bend_window)
    lo = min(side.n - 1, int(cfg.front_merge) + 1)
    hi = max(lo, side.n - 1 - w // 2)
    return corner_centre(phi, side, w, cfg.catch_up_turn, lo, hi, centred=cfg.catch_up_overlap)


def rear_to_front(phi, side: Side, merge: int, seg_length: float) -> float:
    """Distance [m] from the rear tip to joint ``merge`` (from the front tip), from the joint
    angles alone: a tail catch-up that pulled the tail forward behind a fixed front anchor
    shortens it."""
    phi = np.asarray(phi, float)
    if phi.shape != (side.n,):
        raise ValueError(f"rear_to_front: {phi.shape[0] if phi.ndim else 0} joint angles for a {side.n}-joint side")
    if not 0 <= int(merge) < side.n:
        raise ValueError(f"rear_to_front: merge joint {merge} outside 0..{side.n - 1}")
    pts = joint_points(phi, seg_length, root=0)          # N + 1 points: tail tip, joints, head tip
    j = side.joint(int(merge))
    rear = pts[0] if side.forward else pts[-1]
    return float(np.linalg.norm(pts[j + 1] - rear))


def _back_half(driver, side: Side, cfg: GaitConfig, fa, log: dict, left, min_amp: float = 0.0,
               min_amp_before: float | None = None) -> str:
    """Back-Extend then Back-Anchor behind the front anchor ``fa`` (5.11.3-4; the corner
    Back-Extend kept with ``back_bend_turn``); returns the Back-Anchor's status."""
    be = BackExtend(driver, side, cfg, fa.merge, fa.front_angle)
    _run_stage(driver, be, left(), log)
    kept = be.kept if cfg.back_bend_turn is not None else None
    ba = BackAnchor(driver, side, cfg, fa.merge, fa.front_angle, kept=kept,
                    min_amp=min_amp, min_amp_before=min_amp_before)
    return _run_stage(driver, ba, left(), log)


def _catch_up(driver, side: Side, cfg: GaitConfig, rest_cmd, corner: float, log: dict, left):
    """The back half of a step after an obstructed Front-Extend in a bend (GaitConfig.catch_up):
    [Retract,] Front-Anchor, Back-Extend, Back-Anchor (the periods before the corner start at
    catch_up_min_amp), Rest. Returns the step status: "ok" when the rear tip got catch_up_gain
    closer to the front anchor (kinematics), "stalled" otherwise, or the anchor's failure."""
    cu = {"corner": round(float(corner), 2)}
    log["catch_up"] = cu
    if cfg.catch_up_retract:
        _run_stage(driver, Retract(driver, side, cfg, rest_cmd), left(), log)
    fa = FrontAnchor(driver, side, cfg)
    st = _run_stage(driver, fa, left(), log)
    driver.front_shape = None
    if st != "ok":
        _run_stage(driver, Rest(driver, side, cfg), cfg.rest_max + 10, log)
        return "anchor_failed" if st == "anchor_failed" else "stalled"
    l = driver.robot.seg_length
    d0 = rear_to_front(driver.phi, side, fa.merge, l)
    st = _back_half(driver, side, cfg, fa, log, left, cfg.catch_up_min_amp, corner)
    _run_stage(driver, Rest(driver, side, cfg), cfg.rest_max + 10, log)
    d1 = rear_to_front(driver.phi, side, fa.merge, l)
    cu["rear_to_front"] = [round(d0, 3), round(d1, 3)]
    if st != "ok":
        return "stalled"
    return "ok" if d0 - d1 >= cfg.catch_up_gain else "stalled"


def initial_anchor(driver, forward: bool = True, cfg: GaitConfig = GaitConfig()) -> StepResult:
    """From the straight start posture: Front-Anchor, Back-Anchor, Rest."""
    side = Side(driver.n, forward)
    log: dict = {}
    t0 = driver.ticks
    fa = FrontAnchor(driver, side, cfg, jerk=False)
    st = _run_stage(driver, fa, cfg.step_max_ticks // 2, log)
    if st != "ok":
        return StepResult("anchor_failed" if st == "anchor_failed" else "stalled", forward, driver.ticks - t0, log)
    ba = BackAnchor(driver, side, cfg, fa.merge, fa.front_angle)
    _run_stage(driver, ba, cfg.step_max_ticks // 2, log)
    _run_stage(driver, Rest(driver, side, cfg), cfg.rest_max + 10, log)
    return StepResult("ok", forward, driver.ticks - t0, log)


def concertina_step(driver, forward: bool = True, cfg: GaitConfig = GaitConfig(), steer_bias: float = 0.0) -> StepResult:
    """One adaptive concertina step (5.11). ``steer_bias`` [rad per lead joint] curls the head
    during the first Front-Extend (the explorer's steer, sign in the joint convention of eq. 4.12);
    the recoveries after an obstruction use their own curls."""
    side = Side(driver.n, forward)
    log: dict = {}
    t0 = driver.ticks
    budget = cfg.step_max_ticks
    status = "ok"

    def left():
        return max(1, budget - (driver.ticks - t0))

    st = _run_stage(driver, Rest(driver, side, cfg), cfg.rest_max + 10, log)
    rest_cmd = driver.alpha.copy()
    rest_phi = None if driver.phi is None else np.asarray(driver.phi, float).copy()
    follow = followed_shape(driver, forward, cfg)
    # the corner-finding turn of follow_drop_corner / corner_front_merge (0.7 rad if unset)
    corner_turn = cfg.extend_corner_turn if cfg.extend_corner_turn is not None else 0.7
    if follow is not None and cfg.follow_drop_corner is not None:
        c = corner_centre(driver.phi, side, cfg.extend_bend_window, corner_turn, int(cfg.follow_drop_corner),
                          side.n - 1 - cfg.extend_bend_window)
        if c is not None:
            log["follow_dropped"] = c
            follow = None
    follow0 = follow
    reach = corner_reach(driver.phi, side, cfg)
    corner_at = None
    if cfg.corner_front_merge is not None:
        corner_at = corner_centre(driver.phi, side, cfg.extend_bend_window, corner_turn,
                                  int(cfg.corner_front_merge) + 4, int(cfg.slide_c_to) + 6)
    if reach is not None:
        log["corner_reach"] = reach
    st = _run_stage(driver, FrontExtend(driver, side, cfg, bias=steer_bias, follow=follow, reach=reach), left(), log)
    log["front_extend"]["follow"] = follow is not None
    # recovery (5.11.1, compliant turning): an obstructed tip may be a bend or a junction's far
    # wall rather than a dead end; retry the extension with the head curled by progressively
    # larger angles, first towards the side the walls already deflected the compliant lead
    # joints to, then towards the other. Only when every attempt fails is the step a stall.
    fe = log["front_extend"]
    e_stop = fe["extension"][1]
    accepted_bias = 0.0
    if st == "stalled" and follow is not None:
        # the followed bend may be behind the body already (a straight pipe after the junction):
        # first retry = the plain straight extension; if it gets through, the follow is dropped
        retries = log.setdefault("front_extend_retries", {})
        st = _run_stage(driver, FrontExtend(driver, side, cfg, reach=reach), left(), retries)
        retries["straight"] = retries.pop("front_extend")
        if st == "ok":
            follow = None
    partial = False

    def partial_step():
        # partial step (5.11.1: "abort the behavior at the current posture"): the obstructed
        # front still got ``partial_gain`` further from the rear than at Rest, so it anchors
        # with what has been extended, in the shape the walls gave it, instead of retracting
        # ... unless the head pushed straight into a wall (partial_min_turn: an end wall)
        e_now = FrontExtend(driver, side, cfg).extension(driver.phi)
        gain = e_now - fe["extension"][0]
        turn = front_turn(driver.phi, side, cfg.front_merge)
        log["partial_gain"] = round(gain, 4)
        log["partial_turn"] = round(turn, 4)
        return partial_allowed(gain, turn, cfg)

    first = cfg.partial_first or (cfg.partial_first_on_follow and follow0 is not None)
    if st == "stalled" and cfg.partial_gain is not None and first and partial_step():
        partial, st = True, "ok"        # only a tip blocked from the start tries to turn
    if st == "stalled" and cfg.extend_retry_bias:
        retries = log.setdefault("front_extend_retries", {})
        biases = retry_biases(cfg, fe.get("lead_err_sum", 0.0))
        if follow is not None and cfg.extend_retry_on_follow and cfg.extend_retry_follow_side:
            # inside a remembered bend only curl further round it (the sign of its turn)
            side_sign = 1.0 if np.sum(follow) >= 0 else -1.0
            biases = [b for b in biases if b * side_sign > 0]
        for b in biases:
            fol = follow if cfg.extend_retry_on_follow else None
            st = _run_stage(driver, FrontExtend(driver, side, cfg, bias=b, follow=fol, reach=reach), left(), retries)
            r = retries[f"bias_{b:+.2f}"] = retries.pop("front_extend")
            if st == "ok" and not retry_accepted(r, e_stop, cfg):
                st = r["status"] = "stalled"
            if st == "ok":
                accepted_bias = b
                break
            if driver.ticks - t0 >= budget:
                break
    short = False

    def short_step():
        # a front lying in a bend: straighten only the part ahead of the corner
        nonlocal st
        turn20 = front_turn(driver.phi, side, int(cfg.slide_c_to))
        log["short_turn"] = round(turn20, 4)
        if turn20 < cfg.extend_short_min_turn:
            return False
        retries = log.setdefault("front_extend_retries", {})
        st = _run_stage(driver, FrontExtend(driver, side, cfg, reach=cfg.extend_short_reach), left(), retries)
        r = retries["short"] = retries.pop("front_extend")
        ok = short_accepted(r, cfg, fe["extension"][0])
        st = r["status"] = "ok" if ok else "stalled"
        return ok

    use_short = cfg.extend_short_reach is not None
    if st == "stalled" and use_short and cfg.extend_short_first:
        short = short_step()
    if st == "stalled" and cfg.partial_gain is not None and not first and partial_step():
        partial, st = True, "ok"        # after the turns failed too
    if st == "stalled" and use_short and not cfg.extend_short_first:
        short = short_step()            # after the partial step was refused
    log["short"] = short
    log["partial"] = partial
    if st == "stalled" and cfg.catch_up:
        corner = catch_up_corner(rest_phi, side, cfg)
        if corner is not None:
            # tail catch-up: the front half lies straight past a corner; move slack round it
            status = _catch_up(driver, side, cfg, rest_cmd, corner, log, left)
            if driver.ticks - t0 >= budget and status == "ok":
                status = "stalled"
            return StepResult(status, forward, driver.ticks - t0, log)
    if st == "stalled":
        # a stall ends the step (5.11.1): back to the anchored posture the step started from
        _run_stage(driver, Retract(driver, side, cfg, rest_cmd), left(), log)
        _run_stage(driver, Rest(driver, side, cfg), cfg.rest_max + 10, log)
        return StepResult("stalled", forward, driver.ticks - t0, log)
    log["turn_bias"] = accepted_bias
    bent = (bool(accepted_bias) or partial or short or (follow is not None and st == "ok" and "front_extend_retries" not in log)) \
        and cfg.anchor_keep_bent_front
    merge = None
    if corner_at is not None:
        merge = int(cfg.corner_front_merge)
        log["corner_front_merge"] = merge
    fa = FrontAnchor(driver, side, cfg, merge=merge, keep_shape=bent, skip=cfg.anchor_bent_skip)
    st = _run_stage(driver, fa, left(), log)
    # the wall-given front shape the next extension follows (GaitConfig.extend_follow)
    driver.front_shape = (forward, fa.base.copy()) if bent else None
    if not bent and cfg.extend_follow_keep and follow0 is not None:
        # bend memory: the bend stays put in the world while the body advances, so after a
        # step anchored without a wall-given shape it is remembered shifted towards the rear
        driver.front_shape = (forward, follow_target(follow0, side, cfg.extend_follow_shift, side.n - 1))
    if st != "ok":
        _run_stage(driver, Rest(driver, side, cfg), cfg.rest_max + 10, log)
        return StepResult("anchor_failed" if st == "anchor_failed" else "stalled", forward, driver.ticks - t0, log)
    # the anchor's own joints: the merge joint itself is re-commanded by the back stages (splice)
    anchor_j = side.joints(0, max(0, fa.merge - 1))
    anchor_phi = driver.phi[anchor_j].copy()
    st = _back_half(driver, side, cfg, fa, log, left)
    if st not in ("ok",) and status == "ok":
        status = "stalled" if st == "stalled" else status
    _run_stage(driver, Rest(driver, side, cfg), cfg.rest_max + 10, log)
    # buckling of the front anchor (section 4.3 failure modes): its joint angles at Rest against
    # those when it was placed; a rigid slide of an undeformed anchor is not observable
    change = driver.phi[anchor_j] - anchor_phi
    log["front_anchor_deform"] = round(float(np.max(np.abs(change))), 4)
    log["front_anchor_deform_joints"] = [round(float(c), 3) for c in change]     # from the tip
    if status == "ok" and cfg.slip_deform is not None and log["front_anchor_deform"] > cfg.slip_deform:
        status = "slipped"
    ratio = weak_contact_ratio(log.get("front_anchor", {}), log.get("back_anchor", {}).get("amplitudes_back"))
    log["front_anchor_weak_ratio"] = None if ratio is None else round(ratio, 4)
    if status == "ok" and ratio is not None and cfg.slip_weak_anchor is not None and ratio < cfg.slip_weak_anchor:
        status = "slipped"
    spread = reference_spread(driver)
    log["reference_spread"] = round(spread, 4)
    if status == "ok" and cfg.slip_spread is not None and spread > cfg.slip_spread:
        status = "slipped"
    if driver.ticks - t0 >= budget and status == "ok":
        status = "stalled"
    return StepResult(status, forward, driver.ticks - t0, log)

"""Gait parameters (chapter 5). Dissertation values where it gives them, otherwise decisions
tuned in Bullet (``sim.bullet_probe``) and written down here."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class GaitConfig:
    # torques (section 5.9): high for active motion, low for compliant motion
    torque_high: float = 75.0
    torque_compliant: float = 3.0
    # Front-Extend straightens the front against wall friction: 3 N·m left the tip lagging
    # (a false obstruction in a straight pipe); still far below torque_high so the tip yields
    # to an obstacle instead of shoving the back anchor.
    torque_extend: float = 12.0
    # ... but the joints nearest the tip are compliant during Front-Extend (5.9, 5.11.1) so that
    # the outer wall of a bend or the far wall of a junction turns the head instead of stopping it
    extend_lead: int = 8                 # joints from the tip
    torque_extend_lead: float = 3.0
    # recovery of an obstructed Front-Extend: retry with the lead joints curled by ±bias rad
    extend_retry_bias: float = 0.2       # 0 disables the retries
    extend_retry_gain: float = 0.15      # m of extra tip extension for a retry to count
    # progressively larger curls (rad per lead joint) tried first on the side the walls already
    # deflected the compliant lead joints to (their joint error φ − α), then on the other side
    # Default (0.2,): measured at 5e2daf3, 20 steps each: (0.2, 0.4, 0.8) with the 0.42 m turn
    # rule passed neither T_side (GPAC x 1.20, junction 2.19: the larger curls turned the head
    # into the side branch) nor L_left (−0.93 m before the bend); (0.2,) without the turn rule
    # passed T_side (GPAC x 3.50, not unrecovered) and failed L_left (−2.04 m)
    extend_retry_biases: tuple = (0.2,)
    # rad: total curl of a retry (fewer lead joints for a larger bias). Bullet, L_left: 1.6
    # (0.4 → 4 joints, 0.8 → 2) left the head at the end wall in steps 3-7 (all retries moved the
    # tip < 0.03 m); the whole lead (6.4) got the head 0.8 m into the branch by step 4 but then
    # hooked it against the branch's inner wall. Default: the whole lead.
    extend_retry_turn: float = 6.4
    # obstruction of a curled retry: False = the same distance-from-rear gain as the straight
    # extension; True = only a tip that stops moving in any direction (tried in Bullet, L_left:
    # no better, see experiments/results/gait_matrix.md)
    retry_motion_progress: bool = False
    # a curled retry that the walls let reach its curled shape and that moved the tip this far
    # (rear frame) turned the head into a bend or side opening (Bullet, L_left: the +0.2 rad
    # curl put the head 0.3 m into the branch while losing 0.2 m of distance from the rear)
    # dead_end in Bullet: curled retries against the end wall moved the tip 0.29-0.33 m with the
    # head fitting its curl (lead error 0.04 rad); the accepted L turns moved it 0.49-0.51 m
    # Default 0.42 since the 2026-12-13 late round (bend set A made the default, see below)
    extend_retry_move: float | None = 0.42   # m; None = no turn rule (only the gain counts)
    extend_retry_shape_err: float = 0.3  # rad: max lead joint error of a curled head that fits
    # lead joints at the front anchor: None = straighten them first (5.11.2); otherwise, after a
    # curled retry was accepted, the anchor keeps the wall-given shape of the front (measured
    # angles) and adds the anchor curve on top, so it does not lever the head out of the bend
    anchor_keep_bent_front: bool = True
    # ... and with a bent front, this many joints nearest the tip keep the wall-given shape
    # (compliant) while the anchor curve goes on the next front_merge + 1 joints; 0 = the curve
    # covers the tip (Bullet, L_left: the sine on top of the curled head levered it back out of
    # the branch onto the end wall)
    anchor_bent_skip: int = 0
    # ... or, with a bent front that turns at least this much [rad] between the merge joint and
    # the tip, no anchor curve at all: the wall-given shape is held rigidly (a hook round the
    # corner; see FrontAnchor); None = never
    anchor_bent_hook: float | None = 0.8
    # the hook is curled tighter by an amplitude search (extra rad per joint) until contact
    anchor_hook_curl: bool = True
    # shape-following extension: after a step whose front was anchored with a wall-given bent
    # shape, the next Front-Extend goes to that shape moved ``extend_follow_shift`` joints
    # towards the rear (the bend stays put in the world while the body advances) instead of
    # straightening the front against the walls; joints up to ``extend_follow_upto`` from the tip
    extend_follow: bool = True
    extend_follow_shift: int = 2
    extend_follow_upto: int = 20
    # joints nearest the tip whose kept shape is not followed (8 = the curled lead of a retry)
    extend_follow_from: int = 0
    # the followed shape is dropped when no joint of it bends more than this [rad]
    extend_follow_min: float = 0.05
    # curled retries of a stalled followed extension curl the followed shape (True) instead of
    # a straight front (False)
    extend_retry_on_follow: bool = True
    # keep following a remembered bend (shifted extend_follow_shift joints per step) after a
    # step that anchored without a bent front, until it passes extend_follow_upto
    extend_follow_keep: bool = False
    # curled retries on a followed shape only towards the side the followed bend turns to
    extend_retry_follow_side: bool = False
    # bend-keeping extension: joints of the extending front (behind the compliant lead) that lie
    # in a bend of the body — the mean segment heading over ``extend_bend_window`` segments ahead
    # of the joint differs from the one behind it by at least ``extend_bend_turn`` rad (8
    # segments = 1.2 m averages the anchor waves out: sines of 0.08-0.25 m amplitude flag no
    # joint at 0.7 rad away from the body's ends, a 60 or 90 deg corner does) — keep their measured angle at
    # ``extend_bend_torque`` (None = torque_extend_lead) instead of being straightened (Bullet,
    # L_left: straightening the corner joints pressed the front into the branch's outer wall);
    # None = off. Not applied to a shape-following extension.
    # corner-limited extension (opt-in): when the body lies round a corner (a run of
    # ``bend_joints`` with window ``extend_bend_window`` and this turn [rad]) whose centre is
    # ``extend_corner_min``..slide_c_to + 4 joints from the tip, every Front-Extend of the step
    # straightens only the joints up to ``extend_corner_margin`` before that centre (the corner
    # itself is left as the walls shaped it). Bullet, L_left steps 11-15: the corner was at
    # joints 16-23 from the tip, the slide (c to 20) straightened it and bowed the front against
    # the branch's outer wall. None = off.
    # bend memory dropped (opt-in): the followed shape (extend_follow) is not used when the Rest
    # posture lies round a corner (corner_centre, turn ``extend_corner_turn`` or 0.7) whose centre
    # is at least this many joints from the tip: the front then lies in the straight pipe past
    # the corner and the remembered shape is only the head's curl. None = always follow
    follow_drop_corner: int | None = None
    # longer front anchor past a corner (opt-in): when the Rest posture lies round a corner
    # (corner_centre, turn extend_corner_turn or 0.7) at least this merge + 4 joints from the
    # tip, the front anchor's merge joint is this one (more anchor segments in the straight pipe
    # past the corner, to hold against the pull of the body round the corner). None = front_merge
    corner_front_merge: int | None = None
    extend_corner_turn: float | None = None
    extend_corner_min: int = 10
    extend_corner_margin: int = 2
    # corner-keeping back half (opt-in): Back-Extend keeps the measured angle of the back joints
    # lying in a bend (``bend_joints``, window extend_bend_window, this turn [rad]) instead of
    # straightening them, and Back-Anchor adds those angles to its curve (splice, 5.8). Bullet,
    # L_left steps 11-12: straightening the corner in Back-Extend pushed the tail back 0.3-0.5 m,
    # Back-Anchor pulled it forward by as much. None = off.
    back_bend_turn: float | None = None
    extend_bend_turn: float | None = None
    extend_bend_window: int = 8
    extend_bend_torque: float | None = None
    # short extension (default on since the 2026-12-13 late round, after the partial step): when
    # the extension and its curled retries are obstructed with the front
    # lying in a bend (|sum of the angles of joints 0..slide_c_to| >= extend_short_min_turn), a last
    # retry straightens only the joints up to ``extend_short_reach`` from the tip (the part in
    # the new pipe) and leaves the corner as it is; accepted when it is not obstructed and the
    # tip gains ``extend_retry_gain`` of distance from the rear (step.short_accepted). None = off.
    # Bullet, seed 0, 20 steps (a single run each; the bends are chaotic: every variant tried
    # moved them by metres): L_left -0.45 -> +0.46 m and 60_left -0.23 -> +0.49 m past the bend
    # vertex (both still end stuck in the branch: "unrecovered"), T_side and dead end still pass
    extend_short_reach: float | None = 12.0
    extend_short_min_turn: float = 0.8
    # "gain" (its own unobstructed gain) or "rest" (the tip further than at Rest, obstructed or
    # not: a partial step of a front lying in a bend); see step.short_accepted
    extend_short_accept: str = "gain"
    # the short extension before the partial step (True) or only when the partial step was
    # refused (False). True: T_side failed (the attempt changed the posture its partial step
    # anchored, the run then stalled 1.2 m short of the dead end), 60_left passed, L_left -0.44 m
    extend_short_first: bool = False
    # smoothed extension: the front goes onto the body's own averaged centreline instead of
    # straight (gait.smoothed_front_target), window in joints (~ one anchor period)
    extend_smooth: bool = False
    extend_smooth_window: int = 5
    # partial step: when the extension and its retries are obstructed but the tip ended at least
    # this much [m] further from the rear than at Rest, anchor there (kept shape) instead of
    # retracting; None = a stall always retracts
    partial_gain: float | None = 0.1
    # ... and only when the front (joints 0..front_merge from the tip, measured angles) turns at
    # least this much [rad] (|sum of the joint angles|): the outer wall of a bend deflects the
    # compliant head round the corner, an end wall leaves it straight (it only buckles). None =
    # no such test. Bullet (harness, 2026-12-13 late round): every partial decision with enough
    # gain turned either <= 0.35 rad (dead end's wall 0.17; T_side's straight-on end wall
    # 0.14-0.35) or >= 0.80 rad (L_left 1.10, 60_left 0.80-0.94, T_side step 12 1.13); 0.55 sits
    # in the middle of the gap (0.4 measured identical). Default since that round, together with
    # bend set A (extend_retry_move, anchor_bent_hook, anchor_hook_curl, extend_follow,
    # extend_retry_on_follow, partial_gain): L_left -2.11 -> -0.45 m, 60_left -1.17 -> -0.23 m
    # before the bend vertex (both still fail), dead end still a stall within one step
    partial_min_turn: float | None = 0.55
    # partial step judged right after the first obstructed extension (True: a front that got
    # that far anchors without trying the curled retries) or after every retry failed (False)
    partial_first: bool = False
    # ... judged first only in a step that follows a remembered bend (progress along a known
    # bend is real; the curls are for an obstruction met in unexplored pipe)
    partial_first_on_follow: bool = False
    # tail catch-up (default on): when the Front-Extend and all its recoveries are obstructed while
    # the Rest posture lies round a corner (gait.corner_centre, window extend_bend_window, turn
    # ``catch_up_turn`` [rad], centred beyond the front anchor's merge joint and at least half a
    # window from the rear end), the step does not retract and end: it runs the back half of a
    # step instead (Retract to the anchored posture, Front-Anchor where the head is, Back-Extend,
    # Back-Anchor, Rest), so that the back periods put slack into the body between the front
    # anchor and the corner and pull the tail round it. The step log gets stages["catch_up"];
    # the step is "ok" when the rear tip got ``catch_up_gain`` [m] closer to the front anchor's
    # merge joint (kinematics), else "stalled". A straight body at an end wall has no corner:
    # a stall as before. False = off.
    # Bullet, 20 steps forward, seed 0, the start moved dx m along the pipe (gait_matrix
    # --start-shift), catch_up_min_amp 0.1, catch_up_overlap: 60_left passes (beyond the vertex,
    # no unrecovered failure) at dx 0 / 0.1 / 0.2 / 0.45, L_left at dx 0 and 0.45; at dx 0.1 and
    # 0.2 the head jams in the L's outer corner in step 2 (a straight body: no catch-up, a stall
    # like a dead end). Without the catch-up: L_left 0 of dx 0 / 0.2 / 0.45, 60_left 1 of 3
    # (experiments/results/gait_matrix.md, "bend4").
    catch_up: bool = True
    catch_up_turn: float = 0.7
    catch_up_gain: float = 0.05
    # ... the Back-Anchor periods of a catch-up whose first joint lies before the corner centre
    # start their amplitude search at this amplitude [m] (0 = as every back period)
    catch_up_min_amp: float = 0.1
    # ... the catch-up first retracts to the anchored posture the step started from (True) or
    # anchors the front in the posture the obstructed extension left (False)
    catch_up_retract: bool = True
    # ... a corner run that begins inside the front anchor (before its merge joint) counts when
    # its centre lies beyond the merge joint (a head only ~1.5 m into the branch); False = the
    # run must start beyond the merge joint
    catch_up_overlap: bool = True
    # back off before calling a dead end (control.backoff.StallBackoff): after this many
    # consecutive stalled steps in the planned direction (not catch-ups), one step the other way,
    # at most ``stall_backoff_max`` times until the estimated pose moved ``stall_backoff_reset``
    # m; None = off (the plan as given). Bullet, 20 steps, seed 0, start shifts dx 0/0.1/0.2/0.45
    # (gait_matrix --start-shift): L_left passes at 3 of 4 (dx 0.1 still jams: the head stalls at
    # once after each back-off), 60_left at 4 of 4 (but only +0.45 m past the vertex at dx 0,
    # +3.16 without), T_side unchanged at dx 0; without it L_left 2 of 4 (the L's outer corner
    # jam at dx 0.1 and 0.2 was final)
    stall_backoff: int | None = 2
    stall_backoff_max: int = 2
    stall_backoff_reset: float = 1.0
    # smooth motion (section 5.7)
    transition_steps: int = 100          # HoldTransition default
    amp_transition_steps: int = 30       # one amplitude change in the anchor search
    max_rate: float = 0.01               # rad/tick cap on interpolated motion (longer transitions)
    settle_max: int = 150                # ticks waiting for local stability after a move
    rest_max: int = 300                  # ticks waiting for whole-body stability at rest
    # front anchor (section 5.11.2): 3-point anchor, 1.25 periods, merge joint 7 from the tip
    front_period: float = 0.7
    front_periods: float = 1.25
    front_merge: int = 9                 # dissertation: 7. In Bullet (straight, 10 f + 10 b) the
    # 8-segment anchor either did not fit ("short", retried at 9) or fitted and slipped: both
    # steps that anchored at 7 moved ~0 m while the estimate said +0.44/+0.56 m; every anchor
    # at 9 held. So the first attempt starts at 9 (10 segments).
    front_retries: int = 3               # each retry moves the merge joint inwards by 2
    jerk_test: bool = False              # implemented; off by default: in Bullet it disturbed good anchors
    jerk_angle: float = math.radians(30.0)
    jerk_ticks: int = 40
    jerk_torque: float = 20.0
    jerk_tol: float = 0.10               # m, displacement of anchor segments deemed insecure
    # back anchors (section 5.11.4): 2-point anchors, one sine period each
    back_period: float = 0.7
    # joints behind the back-anchor periods formed so far: False = commanded straight (0) at
    # torque_high; True = they keep the posture Back-Extend left them in (the walls stopped the
    # compliant straightening) at torque_compliant, so forming a period drags the tail instead of
    # forcing it straight (Bullet, 0.6 m pipe: straightening the tail at 75 N·m at the start of
    # Back-Anchor pushed the front anchor back 0.3-0.4 m per step). Default True since the
    # 2026-12-13 evening round (with anchor_rel_error): T_side GPAC x 3.50 -> 5.74, straight
    # true 4.90 -> 6.13 m (est +5.9 % -> -4.8 %), 60_left -1.31 -> -0.96 m before the vertex;
    # 0.3 m pipe worse (est +55 % -> +70 %); see experiments/results/gait_matrix.md
    back_keep_tail: bool = True
    # ... the kept tail's torque [N·m]; None = torque_compliant (12: 0.3 m pipe front slide
    # 0.06-0.12 m but 0.6 m pipe 0.24-0.53 m per step)
    back_tail_torque: float | None = None
    amp_limit: float = 0.6               # give up the search beyond this amplitude [m]
    # front extend (section 5.11.1): HoldSlideTransition c from 8 to 20
    slide_c_from: float = 8.0
    slide_c_to: float = 20.0
    slide_steps: int = 40
    # obstruction at the tip (section 5.11.1): the tip position relative to the rear segment
    # (kinematics). Obstructed when the tip moved less than obst_eps (any direction) over
    # obst_window ticks while the slide still runs and the achieved extension lags the commanded
    # one by more than obst_gap.
    obst_window: int = 100               # ticks
    obst_eps: float = 0.01               # m
    obst_gap: float = 0.10               # m
    # the lag must also have grown during this extension (commanded gain − achieved gain), not
    # only be there (commanded − achieved distance; Bullet, L_left: a front lying in a bend was
    # held ~1 m off its commanded extension from the start, so extensions "stalled" at 100 ticks)
    obst_relative: bool = False
    # deliberately weaken anchors (1 = as found by Algorithm 5); only for slip experiments
    anchor_amp_scale: float = 1.0
    # front anchor amplitude added to the one Algorithm 5 found [m] (continue past contact)
    anchor_amp_margin: float = 0.0
    # (below, margin) [m]: a front anchor whose contact amplitude is below ``below`` (a narrow
    # pipe, where the shallow anchor wave is lightly loaded) gets ``margin`` more; None = never.
    # A threshold rule tuned in Bullet on the one 0.3 m pipe (contact amplitude 0.14 m there,
    # 0.18-0.22 m in the 0.4 m worlds, 0.29 m at 0.6 m): 0.3 m pipe est error +70 % -> +12.5 %
    # (front slide 0.15-0.18 -> 0.03-0.05 m per step); straight, T_side, L_left, dead_end, 0.4
    # and 0.6 m identical; 60_left (small amplitudes in the branch) -0.96 -> -1.17 m (fails both)
    anchor_narrow_margin: tuple | None = (0.16, 0.02)
    # (above, scale): a front anchor whose contact amplitude is above ``above`` (a wide pipe,
    # where the steep wave touches with a light load: 17-24 N against 177-187 N at 0.4 m) is
    # pressed ``scale`` times deeper; None = never. Contact amplitudes: 0.29 m at 0.6 m,
    # 0.18-0.22 m in the 0.4 m worlds (untouched by a 0.26 threshold). Default since the
    # 2026-12-13 session-4 round: 0.6 m pipe 3 ok / 2 slipped, true 1.77 m -> 5 ok, true 3.51 m
    # (est -6.3 %, front slides 0.02-0.10 m per step); 0.3 / 0.4 m identical
    anchor_wide_scale: tuple | None = (0.26, 1.2)
    # front anchor: Algorithm 5 contact flag on the joint error in excess of the one each joint
    # already had when the search started (True) instead of the raw error (False; the back
    # anchors always use the raw error). Bullet, 60_left with
    # back_keep_tail: a front that did not fit straight (a joint held off by the wall) flagged
    # "contact" at the first amplitude, gave 0.0-0.02 m "anchors" and the front slid 0.6-1.0 m
    anchor_rel_error: bool = True
    # back anchors (opt-in): the same relative contact flag for each Back-Anchor period. Bullet,
    # L_left steps 3-12 at the defaults: the first back periods behind the front anchor (in the
    # branch, next to the corner) flagged "contact" at 0.0-0.04 m, so the branch behind the front
    # anchor held no wave and the next Front-Extend had nothing to straighten (stall)
    back_rel_error: bool = False
    # corner in the back anchor (opt-in): the joints lying in a corner (corner_runs of
    # bend_joints, window extend_bend_window, this turn [rad]) of the posture Back-Extend left
    # (measured at the start of Back-Anchor) keep their measured angle added to the curve
    # (splice, 5.8) instead of being commanded onto the straight-axis curve. Bullet, L_left steps
    # 5-12 at the defaults: the back period holding the corner flagged contact at its first
    # amplitude (0.04 m) on a corner joint with a 0.3-1.3 rad error (the wall keeps the corner
    # bent against a near-straight command): amplitude 0.0-0.01. None = off.
    back_corner_turn: float | None = None
    # front anchor at the smallest amplitude of the search that flagged contact (5.4: "a snug
    # fit that is just over the error threshold") instead of the largest that did not
    anchor_over_threshold: bool = False
    # reference poses (Algorithm 3) need a stricter local stability than the behaviours' settling:
    # with S_v = 0.001 rad² over 20 ticks a joint still turning at 0.5 rad/s passes as stable, and
    # references created on such segments carry their motion into the estimate
    ref_var_threshold: float = 1e-4      # rad²
    # slip flag: spread of the body-frame estimates of the active references [m]; None = logged
    # only ("reference_spread"). Measured (straight, after the reference fixes): good steps
    # 0.02–0.40 m, the two real slips 0.02 and 0.06 m; over 1097 recorded Bullet steps
    # (experiments/slip_flags.py) a 0.5 m threshold flagged 7 steps of which 1 slid > 0.2 m, and
    # on the session-5 final runs its one flag was a 0.06 m slide: it does NOT discriminate slip,
    # so it no longer sets the status (the weak-contact flag below does).
    slip_spread: float | None = None
    # slip flag from buckling of the front anchor: max change [rad] of its joint angles between
    # its placement and the Rest-State; None = logged only (step log "front_anchor_deform")
    slip_deform: float | None = None
    # slip flag from a weak contact (section 4.2's failure modes: "a weak contact occurs when the
    # anchor the reference segment is on has an insecure anchor ... nothing we can do ... besides
    # detecting it"): the front anchor's amplitude (the snug fit Algorithm 5 found, a width
    # measure from joint errors) below this fraction of the largest Back-Anchor amplitude of the
    # same step (the same walls measured behind it) -> "slipped". Not for hook anchors (their
    # amplitude is a curl in rad). None = logged only ("front_anchor_weak_ratio").
    # Measured (experiments/slip_flags.py over 1097 recorded non-hook Bullet steps with ground
    # truth, runs of sessions 3-4: straight/widths/T_side/L/60/dead end): front-anchor slides
    # > 0.2 m caught 32 of 52, false flags 16 of 1045 (0.3: 13 and 1; 0.5: 33 and 48; the
    # reference spread > 0.5 catches 1 with 6 false). Rigid slides of a full-amplitude anchor
    # (most slides in the 0.6 m pipe) are not observable from the joints.
    slip_weak_anchor: float | None = 0.4
    # sweeps (section 5.13)
    curl_angles_deg: tuple = (0.0, 25.0, 30.0, 0.0, -25.0, -30.0, 0.0)
    curl_top_from: int = 6
    curl_top_to: int = 10
    curl_top_step: int = 2
    curl_steps: int = 40
    curl_contact_eps: float = 0.02       # m: tip moved less than this from 25° to 30° → contact
    step_max_ticks: int = 30000          # hard bound on one gait step (300 s simulated)

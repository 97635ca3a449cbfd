"""Gait parameters (chapter 5), one frozen dataclass per section.

Dissertation values where it gives them, otherwise decisions tuned in Bullet (``sim.bullet_probe``).
Each field carries one line on why it has its value; the measurements behind them are in
``experiments/results/gait_matrix.md`` and the git history. Options measured worse or not better
were deleted (they stay in git history and in the results file). Every field is a plain value
(float, int, bool, tuple or None), so the tree round-trips through a dict (and TOML).
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class TorqueConfig:
    """Maximum torques [N·m] (5.9): high for active motion, low for compliant motion."""
    high: float = 75.0                   # active motion and anchors: the actuators' limit (5.9)
    compliant: float = 3.0               # compliant joints yield to the walls instead of pushing (5.9)


@dataclass(frozen=True)
class SettleConfig:
    """Smooth motion (5.7), stability waits (5.10) and bounds in ticks of 10 ms."""
    transition_steps: int = 100          # HoldTransition default (5.7)
    amp_transition_steps: int = 30       # one amplitude change of Algorithm 5: shorter than a full move
    max_rate: float = 0.01               # rad/tick cap: large moves get longer transitions
    settle_max: int = 150                # bound on waiting for local stability after a move
    rest_max: int = 300                  # bound on waiting for whole-body stability at Rest
    step_max_ticks: int = 30000          # hard bound on one gait step (300 s simulated)
    ref_var_threshold: float = 1e-4      # rad²: references (Alg. 3) at S_v 1e-3 carried a 0.5 rad/s motion


@dataclass(frozen=True)
class ExtendConfig:
    """Front-Extend (5.11.1): the slide, its compliance, the obstruction test and the followed shape."""
    torque: float = 12.0                 # 3 N·m left the tip lagging in a straight pipe; far below high
    lead: int = 8                        # compliant joints from the tip: walls turn the head (5.9)
    lead_torque: float = 3.0             # the lead's torque: a bend's outer wall turns it, not stops it
    slide_c_from: float = 8.0            # HoldSlideTransition c from 8 ... (5.11.1)
    slide_c_to: float = 20.0             # ... to 20 joints from the tip (5.11.1)
    slide_steps: int = 40                # ticks per value of c
    obst_window: int = 100               # ticks over which a stopped tip means an obstruction
    obst_eps: float = 0.01               # m: less gain of tip-from-rear distance than this = stopped
    obst_gap: float = 0.10               # m: ... while lagging the command by more than this
    follow: bool = True                  # extend onto the shape the last bent anchor kept (bend set A)
    follow_shift: int = 2                # joints the followed bend moves rearwards per step (1 and 3 worse)
    follow_upto: int = 20                # joints from the tip the followed shape covers (the slide's reach)
    follow_from: int = 0                 # joints nearest the tip not followed (8 = skip a retry's curl)
    follow_min: float = 0.05             # rad: a followed shape bending less than this is dropped


@dataclass(frozen=True)
class RecoveryConfig:
    """Recoveries of an obstructed Front-Extend (5.11.1) and the walk's back-off, in their order."""
    curl_biases: tuple = (0.2,)          # rad per lead joint of the curled retries; (0.2, 0.4, 0.8) lost T_side
    curl_gain: float = 0.15              # m of extra tip-from-rear distance for a retry to count
    curl_turn: float = 6.4               # rad of total curl: the whole lead (1.6 left L_left at the end wall)
    curl_move: float | None = 0.42       # m a fitting curled head must move to count as a turn (dead end 0.29-0.33)
    curl_shape_err: float = 0.3          # rad: max lead joint error of a curled head that fits its curl
    curl_on_follow: bool = True          # a stalled followed extension curls the followed shape (bend set A)
    partial_gain: float | None = 0.1     # m: an obstructed front this much further than at Rest anchors there
    partial_min_turn: float | None = 0.55  # rad: ... only if the walls turned it (end walls 0.14-0.35, bends 0.8+)
    short_reach: float | None = 12.0     # joints a last retry straightens in a bend (L_left/60_left past the vertex)
    short_min_turn: float = 0.8          # rad of front turn (joints 0..slide_c_to) for the short extension
    catch_up: bool = True                # stalled round a corner: run the back half to pull the tail round
    catch_up_turn: float = 0.7           # rad: the corner test of the catch-up (gait.corner_centre)
    catch_up_gain: float = 0.05          # m the rear tip must get closer to the front anchor for "ok"
    catch_up_min_amp: float = 0.1        # m: start amplitude of the back periods before the corner
    catch_up_retract: bool = True        # retract to the anchored posture before the catch-up's anchor
    catch_up_overlap: bool = True        # a corner run starting inside the front anchor counts (L_left dx 0.45)
    corner_window: int = 8               # segments of heading averaged to find a corner (cancels anchor waves)
    backoff: int | None = 2              # stalls in a row before one step the other way (L_left 3 of 4 starts)
    backoff_max: int = 2                 # back-offs at one place
    backoff_reset: float = 1.0           # m the estimate must move for a new place


@dataclass(frozen=True)
class AnchoringConfig:
    """Front anchor (5.11.2), back anchors (5.11.4) and the amplitude search (Algorithm 5, 5.4)."""
    front_period: float = 0.7            # m: sine period of the 3-point front anchor (5.11.2)
    front_periods: float = 1.25          # periods of the front anchor (5.11.2)
    front_merge: int = 9                 # merge joint from the tip; 7 (the dissertation's) slipped in Bullet
    front_retries: int = 3               # each retry moves the merge joint inwards by 2 (5.11.2)
    back_period: float = 0.7             # m: one sine period per 2-point back anchor (5.11.4); 0.5 broke them
    back_keep_tail: bool = True          # the tail keeps Back-Extend's shape, compliant (0.6 m pipe slides)
    amp_limit: float = 0.6               # m: give the search up beyond this amplitude
    amp_scale: float = 1.0               # scale of the found front amplitude: only for slip experiments
    amp_margin: float = 0.0              # m added to the found front amplitude (+0.02/+0.03 lost T_side)
    narrow_margin: tuple | None = (0.16, 0.02)   # (below, add): 0.3 m pipe est +70 % -> +12.5 %
    wide_scale: tuple | None = (0.26, 1.2)       # (above, scale): 0.6 m pipe 3 ok/2 slipped -> 5 ok
    rel_error: bool = True               # front contact on the error beyond the search's start (60_left slides)
    back_corner_turn: float | None = None  # rad: splice a back corner into the back curve; only 0.7 passed both bends
    keep_bent_front: bool = True         # after a recovery the anchor keeps the wall-given front shape
    bent_skip: int = 0                   # tip joints kept as measured, curve behind them; superseded by the hook
    bent_hook: float | None = 0.8        # rad: a front turned this much is held as a rigid hook (bend set A)
    hook_curl: bool = True               # curl the hook tighter until contact: slides <= 0.62 -> 0.02-0.08 m
    # the amplitude search (Algorithm 5, 5.4)
    contact_error: float = 0.3           # rad: a joint error beyond this flags contact
    amp_step: float = 0.04               # m: the first amplitude increment δA
    amp_min_step: float = 0.01           # m: the search stops below this increment ...
    amp_tol: float = 0.001               # m: ... or once the contact bracket is this narrow


@dataclass(frozen=True)
class SweepConfig:
    """PokeWalls / Curl (5.13)."""
    curl_angles_deg: tuple = (0.0, 25.0, 30.0, 0.0, -25.0, -30.0, 0.0)   # the Curl sequence (5.13)
    top_from: int = 6                    # top joints j_t 6, 8, 10, 8, 6 (5.13)
    top_to: int = 10                     # ... up to 10 joints from the tip (5.13)
    top_step: int = 2                    # ... in steps of 2 (5.13)
    steps: int = 40                      # ticks per curl move
    contact_eps: float = 0.02            # m: tip moved less than this from 25° to 30° -> contact


@dataclass(frozen=True)
class SlipConfig:
    """Slip flags (4.2 failure modes)."""
    weak_anchor: float | None = 0.4      # front/back amplitude ratio: caught 32 of 52 slides, 16 of 1045 false


@dataclass(frozen=True)
class GaitConfig:
    """The whole gait configuration (chapter 5), by section."""
    torque: TorqueConfig = field(default_factory=TorqueConfig)
    settle: SettleConfig = field(default_factory=SettleConfig)
    extend: ExtendConfig = field(default_factory=ExtendConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    anchor: AnchoringConfig = field(default_factory=AnchoringConfig)
    sweep: SweepConfig = field(default_factory=SweepConfig)
    slip: SlipConfig = field(default_factory=SlipConfig)

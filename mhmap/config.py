"""Typed, frozen configuration. Every default is the dissertation's value (see DESIGN.md).

Sections cited are those of ``shared/reference/dissertation.txt`` (Everist).
Units: metres, radians, seconds; torque in the study's units (see ``sim/README`` notes
in the project README: Bullet N·m with the masses chosen there).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Mapping, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class RobotConfig:
    """The snake (section 1.4, Figure 1.2)."""
    n_segments: int = 40            # N
    seg_length: float = 0.15        # l [m]
    seg_width: float = 0.05         # w [m]
    max_torque: float = 75.0        # m, default maximum joint torque
    joint_limit: float = math.radians(160.0)  # ±160°
    tick: float = 0.01              # control period, 10 ms

    @property
    def n_joints(self) -> int:
        return self.n_segments - 1

    @property
    def body_index(self) -> int:
        """Index of the body-frame segment (the midpoint, joint N/2 - 1; eq. 2.10)."""
        return self.n_segments // 2


@dataclass(frozen=True)
class PIDConfig:
    """Joint PID of Algorithm 1 (section 1.4): outputs a clamped velocity command."""
    p: float = 10.0
    i: float = 0.0
    d: float = 0.0
    tol: float = 0.0005             # dead band on |error| [rad]
    v_max: float = 2.0              # velocity clamp [rad/s]


@dataclass(frozen=True)
class PostureImageConfig:
    """Posture image, section 2.3.1 (eqs. 2.4–2.9)."""
    cell: float = 0.05              # s_p = l/3
    pad: float = 4.0                # s_M = l*N + pad (eq. 2.4)
    alpha_radius: float = 0.2       # alpha-hull radius (2.4.2)


@dataclass(frozen=True)
class GPACConfig:
    """Gross posture approximation curve, section 4.4."""
    smoothing: float = 0.5          # splprep s
    samples: int = 100              # arc-length samples


@dataclass(frozen=True)
class MotionConfig:
    """Motion estimation (chapter 4) choices the dissertation leaves open; measured in Bullet
    (T_side, 6 steps with sweeps, same physics: coverage 0.07 -> 0.14 with start_on_axis -> 0.31
    with both, ATE 0.67 -> 0.49 -> 0.41 m)."""
    # the first rest frame keeps the known start's heading and lateral position (DESIGN.md: the
    # body starts straight along the pipe), only its displacement along the axis is estimated
    # (MotionTracker.assume_start_axis)
    start_on_axis: bool = True
    # rad: a still-half joint that turned more than this during a sweep splits the rigid set its
    # pose is aligned on (estimate.rigid_still_segments); None = the whole still half
    still_joint_tol: float | None = 0.05
    # each step's end pose from the anchors the gait holds (control.odometry.AnchorOdometry)
    # instead of the per-tick references (Algorithm 3)
    anchor_odometry: bool = True
    # The motion σ (x, y, θ) per gait step that the 8.6 gates, biases and ICP priors
    # (LocalizeParams.motion_*/prior_*, FilterConfig.motion_sigma_*/icp_prior_*) were tuned for:
    # the synthetic source's DEFAULT_MOTION_NOISE. A node whose record carries its own σ
    # (NodeRecord.extra["motion_sigma"]) gets those constants scaled by σ / nominal_sigma
    # (mhmap.mapping.motion_noise); a record without one (Bullet, older files) is taken to be at
    # the nominal σ, i.e. unchanged. follow_sigma False keeps the constants for every node.
    nominal_sigma: tuple = (0.03, 0.01, 0.02)
    follow_sigma: bool = True
    # the per-axis scale factors are clamped below at this: the constants also absorb sensing
    # and host-curve error that does not shrink with the odometry's σ, and narrower-than-nominal
    # gates were never measured (a noise-free source, σ = 0, would otherwise refuse every fit)
    min_sigma_scale: float = 1.0
    # which 8.6 terms follow the σ: "heading" (only the heading terms, by σθ ratio) or "all"
    # (also the position terms by the max(σx, σy) ratio and the across-pipe bend terms by σy).
    # "heading" measured better (pf, 7 built-in worlds × seeds 0–2, experiments/results/noise.md):
    # motion noise ×2 pass 2 -> 9/21 (all: 6/21), joint 0.01 + motion ×2 pass 0 -> 3/21 (all:
    # 2/21, with topology 16 -> 12/21): a wider position gate lets ICP slide along the pipe.
    follow_axes: str = "heading"


@dataclass(frozen=True)
class StabilityConfig:
    """Stability assurance, section 5.10."""
    window: int = 20                # K samples
    var_threshold: float = 0.001    # S_v
    hold_time: float = 0.05         # S_t [s]


@dataclass(frozen=True)
class AnchorConfig:
    """Adaptive anchoring, Algorithm 5 (section 5.4)."""
    contact_error: float = 0.3      # joint error that flags contact [rad]
    amp_step: float = 0.04          # δA initial
    amp_min_step: float = 0.01
    amp_tol: float = 0.001


@dataclass(frozen=True)
class ICPConfig:
    """Curve ICP, chapter 6 (eqs. 6.4–6.5)."""
    match_dist: float = 0.2                 # D
    angle_gate: float = math.pi / 4         # tangent-angle gate
    cov_along: float = 0.05                 # point covariance along the tangent
    cov_across: float = 0.001               # and across it
    max_iter: int = 50
    cost_tol: float = 1e-4
    directed_tangents: bool = False         # compare tangents modulo 2π (True) or π (False; see mapping/icp.py)


@dataclass(frozen=True)
class DivergenceConfig:
    """Overlap classification, section 7.1 / 7.2.3 / 8.12."""
    div_dist: float = 0.3                   # DIV_DIST
    div_ang: float = math.pi / 6            # DIV_ANG
    merge_dist: float = 0.2                 # skeleton merge distance
    contig_gate: float = 0.2                # contiguity gate


@dataclass(frozen=True)
class LocalizationConfig:
    """Filter of section 8.10.5."""
    min_contig_frac: float = 0.5            # reject contigFrac <= 0.5
    max_pos_dist: float = 3.0               # reject posDist >= 3.0
    max_ang_diff: float = 0.7               # reject angDiff > 0.7


@dataclass(frozen=True)
class FilterConfig:
    """Particle filter, sections 8.14–8.16."""
    n_particles: int = 40
    n_branch_bins: int = 11
    ess_fraction: float = 0.5               # resample when ESS < fraction * N
    n_jobs: int = 1
    backend: str = "loky"
    # mhmap/filter decisions not fixed by the text (see mhmap/filter/particles.py, branches.py)
    move_sigma_arc: float = 0.05            # move step: arc-displacement noise [m] (8.14.1 step 1)
    move_sigma_theta: float = 0.02          # move step: heading noise [rad]
    local_splice_dist: float = 1.0          # a splice is local to a particle within this distance [m]
    motion_sigma_pos: float = 0.15          # Gaussian bias on the motion estimate (8.6) [m]
    motion_sigma_ang: float = 0.15          # ... and on heading [rad]
    fit_sigma: float = 0.05                 # overlap mean distance scale of the fit likelihood [m]
    fit_sigma_ang: float = 0.05             # angDiff scale of the fit likelihood [rad]
    icp_arc_quantum: float = 0.02           # ICP starts closer than this (and icp_theta_quantum) run once
    icp_theta_quantum: float = 0.02
    icp_max_iter: int = 10                  # ICP iterations per particle fit (a local refinement)
    branch_bin_width: float = 0.1           # branch-location bin along the parent [m] (8.15)
    improbable_weight: float = 1e-3         # a map hypothesis below this share for improbable_nodes ...
    improbable_nodes: int = 3               # ... consecutive nodes is dropped (8.16)
    no_branch_hypotheses: bool = True       # 8.16: also keep the no-branch alternative of a divergence
    node_pose: str = "mean"                  # pose a hypothesis adds the node at: 'best' particle or weighted 'mean'
    icp_prior_sigma_arc: float = 0.05       # MAP motion prior (8.6) inside each particle's ICP: σ_u [m] (0 = off)
    icp_prior_sigma_theta: float = 0.04     # ... and σ_θ [rad]
    refine_motion: bool = True              # each hypothesis places its node by the junction mapper's motion fit (Alg. 11) about its previous pose ⊕ motion
    icp_full_pose: bool = False             # particle ICP in (x, y, θ), prior σ_u on x and y (see LocalizeParams.full_pose)
    relocalize: bool = True                 # 8.10 relocalization (spaced starts) of a contained node per hypothesis
    align_start: bool = True                # first node's heading from its sensed curve's axis (junction.start_heading_offset)
    branch_prior_sigma: float = 0.15        # Gaussian prior [m] on a branch's bin about the particle's own branch point (0 = off)


RASTERIZERS = ("numba", "numpy", "opencv")


@dataclass(frozen=True)
class SensingConfig:
    """Sensing pipeline (chapter 2, section 3.6): the robot and posture-image settings plus the
    medial-axis and feature parameters the dissertation leaves implicit. Inside ``MhmapConfig``
    its ``robot``/``posture`` are overridden by the project-wide ones."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    posture: PostureImageConfig = field(default_factory=PostureImageConfig)
    raster: str = "numba"               # posture-image rasterizer: numba | numpy | opencv
    stabilize: bool = False             # reference stabilization of the origin (2.5.2)
    # medial axis (2.4.3)
    min_branch: float = 0.15            # a leaf branch is real if it protrudes this far past the
                                        # inscribed disc at its branch point [m]
    smooth_sigma: float = 0.025         # B-spline smoothing: expected rms pixel jitter [m] in swept space
    thin_sigma: float = 0.12            # ... where the hull is only the body (anchored, unswept) [m]
    spacing: float = 0.05               # resampling step of spatial curves [m]
    tip_window: float = 0.3             # arc length over which tip tangents are averaged [m]
    max_extrapolation: float = 3.0      # cap on tip extrapolation [m]
    # features (3.6)
    bloom_ratio: float = 1.4            # swelling ratio (width / nominal width) that fires a bloom
    arch_ratio: float = 1.4             # same, for an internal swelling (arch)
    tip_zone: float = 1.5               # arc length from a curve end counted as "the tip" [m]
    bend_window: float = 0.5            # half window of the turning-angle test [m]
    bend_angle: float = math.radians(35.0)
    feature_merge: float = 0.3          # features of one kind closer than this are merged [m]

    def __post_init__(self):
        if self.raster not in RASTERIZERS:
            raise ValueError(f"SensingConfig.raster must be one of {RASTERIZERS}, got {self.raster!r}")
        for name in ("min_branch", "smooth_sigma", "spacing", "tip_window", "bend_window"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SensingConfig.{name} must be positive, got {getattr(self, name)!r}")

    @classmethod
    def from_any(cls, cfg=None) -> "SensingConfig":
        """Accept ``None``, a ``SensingConfig`` or the project-wide ``MhmapConfig``."""
        if cfg is None:
            return cls()
        if isinstance(cfg, SensingConfig):
            return cfg
        if isinstance(cfg, MhmapConfig):
            # the project-wide robot and posture-image settings always win
            return dataclasses.replace(cfg.sensing, robot=cfg.robot, posture=cfg.posture)
        raise TypeError(f"expected SensingConfig or MhmapConfig, got {type(cfg).__name__}")


# Localization (8.6, 8.10, Algorithm 11) — fields documented where they were measured; used by
# mhmap.mapping.localize (re-exported there), the junction mapper and the particle filter.
@dataclass(frozen=True)
class LocalizeParams:
    init_spacing: float = 0.25        # S_d [m]
    init_radius: float = 0.55         # D_n [m]
    crop_radius: float = 3.5          # neighbourhood of the pose [m]
    dedupe_dist: float = 0.1          # crops closer than this (mean) are one splice [m]
    min_splice_len: float = 0.5
    motion_sigma: float = 0.05        # σ of the Gaussian motion bias of 8.6 [m]
    motion_gate: float = 0.12         # motion fits farther than this from the prediction are refused [m]
    motion_sigma_theta: float = 0.03  # σ of the heading bias [rad]
    motion_gate_theta: float = 0.06   # heading changes beyond this are refused [rad]
    # MAP motion prior inside ICP (8.6; see icp_utheta): σ of the arc and heading offset about
    # the prediction. The synthetic odometry has σ (0.03, 0.01, 0.02) per gait step; the arc σ
    # covers the along-pipe error plus the host's arc-length distortion, the heading σ the
    # heading error plus host-tangent noise. Used only when localize(..., motion_prior=True).
    prior_sigma_arc: float = 0.05     # [m]
    prior_sigma_theta: float = 0.04   # [rad]
    # Decision (issue 5, 60° bend): the gate/bias above is for a featureless pipe, where ICP
    # slides along the pipe and the odometry is the better estimate. In a bend the odometry errs
    # more (the GPAC frame of a bent body moves unevenly; measured on 60_left s3: 0.13 rad heading
    # and 0.2 m across the pipe within one bend), while the bent host pins the fit across the pipe
    # and in heading. So where the host turns by more than ``bend_turn`` [rad] within
    # ``bend_radius`` of the prediction, the fit's offset is split along / across the host tangent:
    # the along part keeps ``motion_gate``/``motion_sigma``, the across part gets
    # ``bend_gate_across``/``bend_sigma_across``, and the heading gate is ``bend_gate_theta``.
    # Bends are found by the node's own curve (curve_turn) or the host near the prediction.
    # OFF by default (bend_turn None = the single Euclidean gate everywhere): measured with
    # bend_turn 0.3 it lifts 60_left (mean coverage 0.728 -> 0.80) but drops L_left (0.982 ->
    # 0.92, seeds 0 and 4), so it is not yet a fix; see experiments/results/mapper_table.md.
    bend_turn: float | None = None     # [rad]
    bend_radius: float = 1.0           # [m]
    bend_gate_across: float = 0.15     # [m]
    bend_sigma_across: float = 0.05    # [m]
    bend_gate_theta: float = 0.12      # [rad]
    # Decision (issue 5): ICP in the full (x, y, θ) instead of the (u, θ) form of 6.2.1, with the
    # same MAP motion prior (σ_arc on x and y, σ_θ on θ). The (u, θ) form pins the curve's
    # reference point onto the host; a node's medial axis lies 1–4 cm beside the skeleton of the
    # union of hulls, unevenly along it. Measured with the map built from true poses, fits started
    # AT the truth (T_side s0, all nodes): mean |heading error| 0.012 -> 0.008 rad and mean
    # |cross-track error| 0.022 -> 0.016 m with the full form (on straight s3 the frontier heading
    # error, +0.015 rad, is unchanged). On the 35 nominal synthetic runs the junction mapper goes
    # from coverage 0.834 to 0.925 and 15 -> 24 runs meeting all targets
    # (experiments/results/mapper_table.md, round 3).
    full_pose: bool = True


@dataclass(frozen=True)
class ExploreConfig:
    """Frontier exploration and navigation on the map (sections 1.3, 9; ``mhmap.explore``).
    Not in the dissertation as numbers: its exploration follows every tunnel to a dead end."""
    min_weight: float = 0.1        # frontiers of hypotheses with less summed weight share are ignored
    explained: float = 0.8         # [m] a terminal this close to a felt dead end / blocked place is closed
    at_dead_end: float = 0.4       # [m] navigation: a tip this close to a felt dead end does not lead a move
    same: float = 0.6              # [m] terminals of different hypotheses this close are one frontier
    memory_weight: float = 0.5     # weight of a remembered frontier no hypothesis shows any more ...
    memory_checked: float = 0.4    # [m] ... until a joint of the body has come this close to it
    dispute_bonus: float = 1.0     # [m] route-length credit of a frontier only some hypotheses have
    switch_margin: float = 1.0     # [m] keep the current target unless another is this much nearer
    same_target: float = 2.0       # [m] the frontier nearest the last target, this close, is its successor
    give_up_moves: int = 6         # this many moves for one target turning back >= give_up_moves - 2 times
    target_moves: int = 40         # a target not reached in this many moves is given up
    reclears: int = 1              # oscillating: this many times it clears reclear_moves further, then gives up
    reclear_moves: int = 2
    follow_tol: float = 0.35       # [m] a route within this of the body still runs along it
    steer_angle: float = 0.35      # [rad] route turn at the leading tip that asks for left / right
    turn_clearance: float = -0.3   # [m] a turn must start this far beyond the tip to be steered into
                                   # (the smoothed route rounds a junction's corner ~W/2 before it)
    tip_exit: float = 0.4          # [m] a route leaving the body this close to a tip leaves at that tip
    tip_chord: int = 6             # segments over which the leading tip's direction is taken
    align_tol: float = 1.2         # [rad] the tip must point along the route within this to lead
    tip_zone: float = 0.6          # [m] a target on the body this close to a tip is that tip's frontier
    look_back: float = 0.3         # [m] route before the tip giving the incoming direction
    look_from: float = 0.5         # [m] route beyond the tip giving the outgoing direction ...
    look_to: float = 1.5           # [m] ... up to here
    arrive_tol: float = 0.3        # [m] navigation: the leading tip this close (along the route) has arrived
    backoff_after: int = 2         # consecutive stalls before one step back (5.11.1, control.backoff)
    backoff_max: int = 2           # back-offs per place before a stall is a dead end


@dataclass(frozen=True)
class MhmapConfig:
    robot: RobotConfig = field(default_factory=RobotConfig)
    pid: PIDConfig = field(default_factory=PIDConfig)
    posture: PostureImageConfig = field(default_factory=PostureImageConfig)
    gpac: GPACConfig = field(default_factory=GPACConfig)
    stability: StabilityConfig = field(default_factory=StabilityConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    anchor: AnchorConfig = field(default_factory=AnchorConfig)
    icp: ICPConfig = field(default_factory=ICPConfig)
    divergence: DivergenceConfig = field(default_factory=DivergenceConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)
    filter: FilterConfig = field(default_factory=FilterConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    localize: LocalizeParams = field(default_factory=LocalizeParams)
    explore: ExploreConfig = field(default_factory=ExploreConfig)


def to_dict(cfg: Any) -> dict:
    """Plain-JSON dictionary of a (nested) config dataclass."""
    return dataclasses.asdict(cfg)


def from_dict(cls: type[T], data: Mapping[str, Any] | None) -> T:
    """Build config ``cls`` from a (partial) dictionary; unknown keys are refused."""
    data = dict(data or {})
    kwargs = {}
    names = {f.name: f for f in fields(cls)}
    for key, value in data.items():
        if key not in names:
            raise ValueError(f"{cls.__name__}: unknown configuration key {key!r}")
        f = names[key]
        default = getattr(cls(), key) if f.default_factory is not dataclasses.MISSING or f.default is not dataclasses.MISSING else None
        if is_dataclass(default) and isinstance(value, Mapping):
            kwargs[key] = from_dict(type(default), value)
        else:
            kwargs[key] = value
    return cls(**kwargs)

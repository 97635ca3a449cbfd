"""The configuration tree: typed, frozen dataclasses under one root, :class:`MhmapConfig`.

Defaults are the dissertation's values where it gives them (sections cited are those of
``shared/reference/dissertation.txt``, Everist); the rest are the project's decisions, each with
the measurement that chose it in a comment or in ``experiments/results/``. The whole tree goes
into every ``run.json`` and loads from a TOML file (:mod:`mhmap.config_io`).
Units: metres, radians, seconds; torque in the study's units (see ``sim/README`` notes
in the project README: Bullet N·m with the masses chosen there).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Mapping, TypeVar

from .gait import GaitConfig
from .mapping import (DivergenceConfig, ICPConfig, LocalizeConfig, MappingConfig, SkeletonConfig,  # noqa: F401
                      SkeletonMapConfig)
from ..errors import MhmapError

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
class StepSigmaConfig:
    """The odometer's own σ (x [m], y [m], θ [rad]) of one gait step's GPAC motion, by what the
    gait knows of the step (mhmap.motion.step_sigma). Measured in Bullet with sweeps, estimate
    against the true step motion, 84 steps on 7 worlds: robust σ = 1.4826 × median |error|
    (experiments/results/odometry_sigma.md)."""
    ok: tuple = (0.03, 0.035, 0.035)           # Front-Extend free, no recovery (64 steps)
    recovered: tuple = (0.27, 0.09, 0.12)      # the front obstructed, a recovery or retry anchored it (5)
    after_recovery: tuple = (0.07, 0.06, 0.12)  # a free step right after a recovered or slipped one (6)
    slipped: tuple = (0.64, 0.27, 0.17)        # weak front anchor, section 4.2 (4)
    stalled: tuple = (0.15, 0.06, 0.05)        # no step; the sweeps' drift remains (5)
    anchor_failed: tuple = (0.64, 0.27, 0.17)  # not seen in the measurement: taken as slipped
    # the first step after the initial anchor (formed from the straight start body), free:
    # 9 first steps on 7 worlds, biased (mean error +0.10 m along, +0.04 rad), robust σ
    # (0.20, 0.016, 0.077); y kept at the ok value (session 17, odometry_sigma.md)
    first: tuple = (0.20, 0.035, 0.08)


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
    # (LocalizeConfig, FilterConfig) were tuned for: the synthetic source's DEFAULT_MOTION_NOISE.
    # A node whose record carries its own σ (NodeRecord.extra["motion_sigma"]) gets the heading
    # terms scaled by σθ / σθ₀ (mhmap.mapping.motion_noise); a record without one (Bullet, older
    # files) is taken to be at the nominal σ, i.e. unchanged.
    nominal_sigma: tuple = (0.03, 0.01, 0.02)
    # the scale factors are clamped below at this: the constants also absorb sensing and
    # host-curve error that does not shrink with the odometry's σ
    min_sigma_scale: float = 1.0
    # a node whose σx exceeds this many nominal σx (a flagged Bullet step) has the position
    # terms of the gates and priors scaled too (mhmap.mapping.motion_noise)
    position_follow_above: float = 3.0
    # the σ a physical odometer reports with each step (Bullet; the synthetic source and the
    # kinematic body report their own noise model's σ)
    step_sigma: StepSigmaConfig = field(default_factory=StepSigmaConfig)


@dataclass(frozen=True)
class StabilityConfig:
    """Stability assurance, section 5.10."""
    window: int = 20                # K samples
    var_threshold: float = 0.001    # S_v
    hold_time: float = 0.05         # S_t [s]


@dataclass(frozen=True)
class FilterConfig:
    """Particle filter, sections 8.14–8.16."""
    n_particles: int = 40
    n_branch_bins: int = 11
    ess_fraction: float = 0.5               # resample when ESS < fraction * N
    n_jobs: int = 1                         # threads sharing the particles' fits (mhmap/filter/parallel.py)
    # mhmap/filter decisions not fixed by the text (see mhmap/filter/particles.py, branches.py)
    move_sigma_arc: float = 0.05            # move step: arc-displacement noise [m] (8.14.1 step 1)
    move_sigma_theta: float = 0.02          # move step: heading noise [rad]
    local_splice_dist: float = 1.0          # a splice is local to a particle within this distance [m]
    splice_window: float = 4.0              # a hypothesis' splices: its map's within this of its last node, + spread [m]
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
    icp_prior_sigma_arc: float = 0.05       # MAP motion prior (8.6) inside each particle's ICP: σ_u [m] (0 = off)
    icp_prior_sigma_theta: float = 0.04     # ... and σ_θ [rad]
    branch_prior_sigma: float = 0.15        # Gaussian prior [m] on a branch's bin about the particle's own branch point (0 = off)


RASTERIZERS = ("numba", "numpy", "opencv")


@dataclass(frozen=True)
class SensingConfig:
    """Sensing pipeline (chapter 2, section 3.6): the medial-axis and feature parameters the
    dissertation leaves implicit (the robot and posture image are the tree's ``robot`` and
    ``posture`` sections)."""
    raster: str = "numba"               # posture-image rasterizer: numba | numpy | opencv
    stabilize: bool = True              # reference stabilization of the origin (2.5.2)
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
    def sections(cls, cfg=None) -> tuple["SensingConfig", RobotConfig, PostureImageConfig]:
        """(sensing, robot, posture image) of ``None``, a ``SensingConfig`` or an ``MhmapConfig``."""
        if cfg is None:
            return cls(), RobotConfig(), PostureImageConfig()
        if isinstance(cfg, SensingConfig):
            return cfg, RobotConfig(), PostureImageConfig()
        if isinstance(cfg, MhmapConfig):
            return cfg.sensing, cfg.robot, cfg.posture
        raise TypeError(f"expected SensingConfig or MhmapConfig, got {type(cfg).__name__}")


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
    target_moves: int = 40         # a target not reached in this many moves is given up ...
    target_progress: float = 0.3   # [m] ... counted from where it last stood this far away (a terminal
                                   # receding as the map grows ahead of the head is progress)
    reclears: int = 1              # oscillating: this many times it clears reclear_moves further, then gives up
    reclear_moves: int = 2
    keep_turns: int = 1            # a steered move is repeated this often before a clearing back is believed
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
    junction_near: float = 0.4     # [m] a junction this far behind the leading tip is still one it turns at
    junction_clear: float = 0.6    # [m] the hub of a junction: its arms start this far from it (room behind a turn)
    backoff_after: int = 2         # consecutive stalls before one step back (5.11.1, control.backoff)
    backoff_max: int = 2           # back-offs per place before a stall is a dead end
    # probes: arms suspected from a sweep's swelling (3.6, 9.2; mhmap.explore.probes)
    probe_confidence: float = 0.7  # swellings at least this confident (an L corner's diagonal: ~0.5)
    probe_clear: float = 0.8       # [m] no map junction this close, the skeleton this far about it straight ...
    probe_straight: float = 0.08   # [m] ... within this of its principal line
    probe_offset: float = 0.05     # [m] the swelling at least this far to one side of the skeleton
    probe_reach: float = 1.0       # [m] the probe's place beyond the skeleton on that side
    probe_explained: float = 0.5   # [m] skeleton this close to the probe's place: the arm is mapped
    probe_weight: float = 0.5      # the probe frontier's weight
    probe_moves: int = 4           # steered moves that get the leading tip no nearer a probe before it is given up
    probe_clearance: float = 0.1   # [m] a probe's turn must start this far beyond the tip (turn_clearance)


@dataclass(frozen=True)
class MhmapConfig:
    """The root of the configuration tree: the robot, its body control, sensing, mapping, the
    particle filter and exploration."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    pid: PIDConfig = field(default_factory=PIDConfig)
    posture: PostureImageConfig = field(default_factory=PostureImageConfig)
    gpac: GPACConfig = field(default_factory=GPACConfig)
    stability: StabilityConfig = field(default_factory=StabilityConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    mapping: MappingConfig = field(default_factory=MappingConfig)
    filter: FilterConfig = field(default_factory=FilterConfig)
    explore: ExploreConfig = field(default_factory=ExploreConfig)


def to_dict(cfg: Any) -> dict:
    """Plain-JSON dictionary of a (nested) config dataclass."""
    return dataclasses.asdict(cfg)


class ConfigError(MhmapError, ValueError):
    """A configuration value or key that the tree does not have or cannot take."""


def _allows_none(f: dataclasses.Field) -> bool:
    return "None" in str(f.type)


def _value(f: dataclasses.Field, default: Any, value: Any, where: str) -> Any:
    """``value`` checked against the field's default (its type) and converted (lists → tuples)."""
    if value is None:
        if _allows_none(f) or default is None:
            return None
        raise ConfigError(f"{where}: may not be none")
    if default is None:                      # an optional field whose default is unset
        return tuple(value) if isinstance(value, list) else value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if isinstance(default, int) and not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return float(value) if isinstance(default, float) else value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        return tuple(value)
    return value


def from_dict(cls: type[T], data: Mapping[str, Any] | None, where: str = "") -> T:
    """Build config ``cls`` from a (partial) dictionary, e.g. a TOML file or a run.json's config:
    missing keys keep their defaults; an unknown key or a value of the wrong type is refused
    with its dotted path (:class:`ConfigError`)."""
    if data is not None and not isinstance(data, Mapping):
        raise ConfigError(f"{where or cls.__name__}: expected a table of keys, got {data!r}")
    base = cls()
    kwargs = {}
    names = {f.name: f for f in fields(cls)}
    for key, value in dict(data or {}).items():
        path = f"{where}.{key}" if where else key
        if key not in names:
            raise ConfigError(f"{path}: unknown configuration key (known here: {', '.join(names)})")
        default = getattr(base, key)
        if is_dataclass(default):
            kwargs[key] = from_dict(type(default), value, path)
        else:
            kwargs[key] = _value(names[key], default, value, path)
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where or cls.__name__}: {exc}") from None

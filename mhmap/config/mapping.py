"""The mapping section of the configuration tree (chapters 6–8): curve ICP, divergence,
localization on the map and the skeleton map (see :mod:`mhmap.config`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field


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
class LocalizeConfig:
    """Localization on the map (8.6, 8.10, Algorithm 11), used by :mod:`mhmap.mapping.localize`,
    the junction mapper and the particle filter."""
    # the filter of 8.10.5, as listed there
    min_contig_frac: float = 0.5      # reject contigFrac <= 0.5
    max_pos_dist: float = 3.0         # reject posDist >= 3.0
    max_ang_diff: float = 0.7         # reject angDiff > 0.7
    init_spacing: float = 0.25        # S_d [m]
    init_radius: float = 0.55         # D_n [m]
    crop_radius: float = 3.5          # neighbourhood of the pose [m]
    dedupe_dist: float = 0.1          # crops closer than this (mean) are one splice [m]
    min_splice_len: float = 0.5
    motion_sigma: float = 0.05        # σ of the Gaussian motion bias of 8.6 [m]
    motion_gate: float = 0.12         # motion fits farther than this from the prediction are refused [m]
    motion_sigma_theta: float = 0.03  # σ of the heading bias [rad]
    motion_gate_theta: float = 0.06   # heading changes beyond this are refused [rad]
    # Decision (not in the text; experiments/results/map_accuracy.md, session 12): the motion fit
    # is a measurement with its own error — the skeleton it is fitted to is shaped, at the
    # frontier, by the last front hull alone, so a fit follows the previous node's error (with
    # exact odometry the fitted maps were worse than dead reckoning). A node whose fit extends
    # the map takes pred + K (fit − pred), K = σθ² / (σθ² + fit_sigma_theta²) of the node's own
    # motion σθ (4/5 at the nominal σ; 0 with exact odometry); a fit contained in the map (mapped
    # pipe behind the frontier: backtracking, navigation) is taken whole. A node relocalized in
    # the map (8.10) takes x + K (fit − x) about its particles' pose x (session 13: generated
    # report set 26/60 -> 33/60 maps pass, built-in 70 + 70 runs 92 -> 91). 0 here: every fit
    # whole (K = 1). Used by the particle filter's node placement. Session 28: 0.02 -> 0.01
    # (K = 0.8 at the nominal σ). With the kinematic body's wave pressing the walls in wide pipes
    # the extending fits at the true poses have a heading sd of 4-16 mrad and a mean within
    # ±5.5 mrad (generated curved and bend worlds), against the odometry's 20 mrad; explored
    # built-in maps pass 24 -> 30 of 35 (seeds 0-4) with both changes
    # (experiments/results/explore_table.md, session 28).
    fit_sigma_theta: float = 0.01     # [rad]
    # MAP motion prior inside ICP (8.6; see icp_utheta): σ of the arc and heading offset about
    # the prediction. The synthetic odometry has σ (0.03, 0.01, 0.02) per gait step; the arc σ
    # covers the along-pipe error plus the host's arc-length distortion, the heading σ the
    # heading error plus host-tangent noise. Used only when localize(..., motion_prior=True).
    prior_sigma_arc: float = 0.05     # [m]
    prior_sigma_theta: float = 0.04   # [rad]
    # (a bend-aware gate — the offset split along / across the host tangent where the host bends —
    # was measured: 60_left coverage 0.728 -> 0.80 but L_left 0.982 -> 0.92; deleted, see
    # experiments/results/mapper_table.md)
    # Decision (issue 5; the (u, θ) option was deleted): ICP in the full (x, y, θ) instead of the (u, θ) form of 6.2.1, with the
    # same MAP motion prior (σ_arc on x and y, σ_θ on θ). The (u, θ) form pins the curve's
    # reference point onto the host; a node's medial axis lies 1–4 cm beside the skeleton of the
    # union of hulls, unevenly along it. Measured with the map built from true poses, fits started
    # AT the truth (T_side s0, all nodes): mean |heading error| 0.012 -> 0.008 rad and mean
    # |cross-track error| 0.022 -> 0.016 m with the full form (on straight s3 the frontier heading
    # error, +0.015 rad, is unchanged). On the 35 nominal synthetic runs the junction mapper goes
    # from coverage 0.834 to 0.925 and 15 -> 24 runs meeting all targets
    # (experiments/results/mapper_table.md, round 3).


@dataclass(frozen=True)
class SkeletonConfig:
    """Skeleton of a union of hulls (8.2, 8.3): raster thinning and polyline shaping."""
    cell: float = 0.05            # raster cell = posture-image cell s_p
    closing: float = 0.1          # alpha-shape closing radius [m]
    min_branch: float = 0.6       # leaf spurs shorter than this are pruned [m]
    spacing: float = 0.05         # polyline resampling step [m]
    smooth: float = 4.0           # Gaussian smoothing of polylines [samples] (1.5 left 5 cm raster steps that ICP locks onto)
    max_extrapolation: float = 0.6  # cap on tip extrapolation to the boundary [m]
    tip_window: float = 0.3       # arc length over which the tip tangent is taken [m]
    tip_trim: float = 0.25        # leaf tips are cut back this far before extrapolating (the
                                  # thinning of a rounded or square end bends towards a corner) [m]
    align_reach: float = 0.12     # member curve points this close to a skeleton point pull it onto
                                  # their mean (skeleton.align_to_curves, session 21) [m]
    align_taper: float = 0.3      # the pull fades to 0 over this towards a branch node [m]


@dataclass(frozen=True)
class SkeletonMapConfig:
    """The skeleton map (8.4–8.13): what the text leaves implicit (decisions, documented)."""
    skeleton: SkeletonConfig = field(default_factory=SkeletonConfig)
    member_dist: float = 0.2          # a skeleton is overlapped if one of its points is this close to the curve
    terminal_contained: float = 0.3   # a terminal within this of another skeleton is not a global terminal
    terminal_merge: float = 0.4       # terminals closer than this are one terminal
    min_diverge_len: float = 0.15     # the far (> DIV_DIST) run at a diverging tip must be this long [m]
    contained_frac: float = 0.9       # 8.12: a child with this fraction of its points near its parent merges
    sibling_frac: float = 0.6         # 8.12: siblings whose off-parent parts overlap this much merge
    junction_cluster: float = 0.4     # branch points closer than this are reported as one junction
    min_arm: float = 1.0              # a branch node inside one skeleton is a junction if 3 arms reach this far


@dataclass(frozen=True)
class MappingConfig:
    """Mapping on skeleton maps (chapters 6–8): curve ICP, divergence, the skeleton map,
    localization, and the steps of the junction mapper (Algorithms 10–12) that the particle
    filter shares."""
    icp: ICPConfig = field(default_factory=ICPConfig)
    divergence: DivergenceConfig = field(default_factory=DivergenceConfig)
    skeleton_map: SkeletonMapConfig = field(default_factory=SkeletonMapConfig)
    localize: LocalizeConfig = field(default_factory=LocalizeConfig)
    relocalize: bool = True         # 8.10 relocalization (spaced starts) of a node contained in the map
    merge: bool = True              # 8.12 merging of skeletons (junction mapper, step 5)
    motion_prior: bool = True       # MAP motion prior (8.6) inside the ICP of steps 2 and 4 (junction mapper)
    align_start: bool = True        # first node's heading from its sensed curve's axis (junction.start_heading_offset)

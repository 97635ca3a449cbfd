"""Motion gates and priors that follow each node's own motion uncertainty (section 8.6).

Section 8.6 biases the motion fit "with [a] Gaussian curve representing motion estimated from
last best pose". Its width — and the gate beyond which a fit is refused, and the MAP prior
inside ICP — are constants in :class:`~mhmap.config.LocalizeConfig` and
:class:`~mhmap.config.FilterConfig`, tuned on experiences whose odometry has the nominal σ
``MotionConfig.nominal_sigma`` = (0.03 m, 0.01 m, 0.02 rad) per gait step. An experience that
knows its own σ per step (``NodeRecord.extra["motion_sigma"]``: the synthetic source, the
kinematic body) gets them scaled per node by the ratio of its σ to the nominal one.

Decisions:

* **Only the heading terms follow** (bias σ_θ, gate, ICP prior σ_θ, by r_θ = σθ / σθ₀). With
  the position terms widened as well, ICP along a featureless pipe slides to the edge of the
  wider position gate step after step (straight s2, motion ×2 and joint σ 0.01: 2.35 m position
  error at node 40 against 1.26 m with the constants) — the odometry stays the better along-pipe
  estimate even at twice its nominal σ. Measured (pf, 7 worlds × 3 seeds,
  experiments/results/noise.md): motion ×2, pass 2/21 (constants) -> 6/21 (every term) -> 9/21
  (heading terms only); the other two variants were deleted.
* **Position terms follow only a flagged step.** Where the node's own σx exceeds
  ``MotionConfig.position_follow_above`` (3) × the nominal σx — a Bullet step the gait knows
  went wrong: recovered from an obstruction, slipped, stalled with sweep drift
  (:mod:`mhmap.motion.step_sigma`) — the position bias σ, gate and ICP arc prior scale by
  σx / σx₀ as well: such an estimate has been measured 0.5–0.9 m off, far outside the fixed
  0.12 m gate. Replayed on the 7 session-16 Bullet explorations (held out from the σ
  calibration): mean coverage 0.318 → 0.350, centreline 0.933 → 0.848 m, ATE 1.576 → 1.434 m
  against the heading terms alone (experiments/results/bullet_explore_table.md). Synthetic
  noise up to ×3 is below the threshold, so the measurement above stands for it.
* **Clamped below** at ``MotionConfig.min_sigma_scale`` (1.0): the constants also absorb
  sensing and host-curve error that does not shrink with the odometry's σ (a noise-free source
  would otherwise get zero-width gates), and narrower-than-nominal gates were never measured.
* **Identity at the nominal σ**: a factor of exactly 1 returns the very same object, so maps of
  nominal experiences are unchanged byte for byte.
* The move step's proposal noise (``FilterConfig.move_sigma_*``, 8.14.1) is not an 8.6 term
  and is left as configured.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..config import FilterConfig, LocalizeConfig, MotionConfig
from ..errors import MhmapError

# the 8.6 heading terms that follow the node's heading σ
GATE_TERMS = ("motion_sigma_theta", "motion_gate_theta", "prior_sigma_theta")
FILTER_TERMS = ("motion_sigma_ang", "icp_prior_sigma_theta")
# the 8.6 position terms that follow a flagged step's position σ
GATE_POS_TERMS = ("motion_sigma", "motion_gate", "prior_sigma_arc")
FILTER_POS_TERMS = ("motion_sigma_pos", "icp_prior_sigma_arc")


class MotionNoiseError(MhmapError, ValueError):
    """A motion σ that cannot scale the gates (wrong shape, negative, not finite)."""


def _sigma3(sigma, what: str) -> np.ndarray:
    try:
        s = np.asarray(sigma, float).reshape(-1)
    except (TypeError, ValueError):
        raise MotionNoiseError(f"{what}: expected 3 numbers (σx [m], σy [m], σθ [rad]), got {sigma!r}") from None
    if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s < 0):
        raise MotionNoiseError(f"{what}: expected 3 finite non-negative numbers (σx [m], σy [m], σθ [rad]), "
                               f"got {sigma!r}")
    return s


def heading_scale(sigma, nominal=MotionConfig.nominal_sigma, min_scale: float = 1.0) -> float:
    """σθ / σθ₀ of a motion σ (x, y, θ) against ``nominal``, at least ``min_scale``."""
    s = _sigma3(sigma, "motion sigma")
    n = _sigma3(nominal, "nominal motion sigma")
    if np.any(n <= 0):
        raise MotionNoiseError(f"nominal motion sigma must be positive on every axis, got {nominal!r}")
    if not (math.isfinite(min_scale) and min_scale >= 0):
        raise MotionNoiseError(f"min_sigma_scale must be finite and >= 0, got {min_scale!r}")
    return max(float(s[2] / n[2]), float(min_scale))


def _times(obj, terms, k: float):
    """``obj`` with ``terms`` multiplied by ``k``; ``obj`` itself at k = 1."""
    return obj if k == 1.0 else dataclasses.replace(obj, **{name: getattr(obj, name) * k for name in terms})


def _scaled(obj, terms, sigma, nominal, min_scale):
    return _times(obj, terms, heading_scale(sigma, nominal, min_scale))


def scaled_gate(params: LocalizeConfig, sigma, nominal=MotionConfig.nominal_sigma,
                min_scale: float = 1.0) -> LocalizeConfig:
    """``params`` with its 8.6 heading bias σ, gate and ICP prior σ scaled by the node's heading
    σ relative to ``nominal`` (the σ they were tuned for); ``params`` itself at the nominal σ."""
    if not isinstance(params, LocalizeConfig):
        raise TypeError(f"scaled_gate: expected LocalizeConfig, got {type(params).__name__}")
    return _scaled(params, GATE_TERMS, sigma, nominal, min_scale)


def scaled_filter(fcfg: FilterConfig, sigma, nominal=MotionConfig.nominal_sigma,
                  min_scale: float = 1.0) -> FilterConfig:
    """The particle filter's 8.6 heading terms (the particles' heading bias σ and the ICP prior
    σ_θ) scaled as :func:`scaled_gate`; ``fcfg`` itself at the nominal σ."""
    if not isinstance(fcfg, FilterConfig):
        raise TypeError(f"scaled_filter: expected FilterConfig, got {type(fcfg).__name__}")
    return _scaled(fcfg, FILTER_TERMS, sigma, nominal, min_scale)


def node_sigma(record, motion: MotionConfig = MotionConfig()) -> np.ndarray:
    """The motion σ (x, y, θ) a node record carries in ``extra['motion_sigma']``, else the
    configured nominal σ (Bullet experiences and older files record none)."""
    extra = getattr(record, "extra", None) or {}
    s = extra.get("motion_sigma") if isinstance(extra, dict) else None
    if s is None:
        return _sigma3(motion.nominal_sigma, "MotionConfig.nominal_sigma")
    return _sigma3(s, f"node {getattr(record, 'node', '?')}: extra['motion_sigma']")


def position_scale(sigma, motion: MotionConfig = MotionConfig()) -> float:
    """σx / σx₀ of a motion σ where it exceeds ``motion.position_follow_above``, else 1."""
    s = _sigma3(sigma, "motion sigma")
    n = _sigma3(motion.nominal_sigma, "nominal motion sigma")
    k = float(s[0] / n[0]) if n[0] > 0 else 1.0
    return k if k > motion.position_follow_above else 1.0


def node_params(record, cfg, params: LocalizeConfig) -> LocalizeConfig:
    """:func:`scaled_gate` of ``params`` for ``record``'s σ under ``cfg.motion``, and the
    position terms of a flagged step (:func:`position_scale`)."""
    m = cfg.motion
    s = node_sigma(record, m)
    return _times(scaled_gate(params, s, m.nominal_sigma, m.min_sigma_scale), GATE_POS_TERMS,
                          position_scale(s, m))


def fit_gain(record, cfg) -> float:
    """The weight K of a node's motion fit against its motion prediction (a one-step Kalman
    gain on the heading): K = σθ² / (σθ² + σ_fit²), σθ the node's own motion heading σ
    (:func:`node_sigma`, not clamped: an exact odometry gets K = 0) and σ_fit =
    ``cfg.mapping.localize.fit_sigma_theta`` (0: K = 1, the fit alone)."""
    f = float(cfg.mapping.localize.fit_sigma_theta)
    if not (math.isfinite(f) and f >= 0):
        raise MotionNoiseError(f"mapping.localize.fit_sigma_theta must be finite and >= 0, got {f!r}")
    if f == 0:
        return 1.0
    s = float(node_sigma(record, cfg.motion)[2])
    return s * s / (s * s + f * f)


def node_filter(record, cfg) -> FilterConfig:
    """:func:`scaled_filter` of ``cfg.filter`` for ``record``'s σ."""
    m = cfg.motion
    s = node_sigma(record, m)
    return _times(scaled_filter(cfg.filter, s, m.nominal_sigma, m.min_sigma_scale), FILTER_POS_TERMS,
                          position_scale(s, m))

"""Slip signs of a finished step, from joint data only (section 4.2's failure modes).

A weak contact (the front anchor much shallower than the back anchors the same walls gave)
flags the step "slipped" (``SlipConfig.weak_anchor``). The front anchor's deformation and the
spread of the reference estimates are logged only: measured over 1097 Bullet steps neither
discriminates slip (experiments/results/gait_matrix.md, experiments/slip_flags.py).
"""
from __future__ import annotations

import numpy as np

from ..geometry.runs import longest_run_indices
from ..motion.reference import pose_from
from ..config.gait import GaitConfig


def reference_spread(driver) -> float:
    """Largest distance between body-frame estimates of the active references of the largest
    contiguous run (a slip indicator computed from joint data only; logged)."""
    run = longest_run_indices(driver.refs.active)
    if run.size < 2:
        return 0.0
    l = driver.robot.seg_length
    est = np.array([pose_from(driver.phi, int(k), driver.refs.poses[k], driver.refs.body, l)[:2] for k in run])
    return float(np.max(np.linalg.norm(est - est.mean(axis=0), axis=1)))


def weak_contact_ratio(front_flags: dict, back_amps) -> float | None:
    """The front anchor's amplitude over the largest Back-Anchor amplitude of the same step
    (``SlipConfig.weak_anchor``, the weak contact of section 4.2), or None when it is not
    defined: a hook anchor (its amplitude is a curl in rad), no amplitude, or no back period
    with a positive amplitude."""
    amp = front_flags.get("amplitude")
    back = [float(a) for a in (back_amps or ())]
    if front_flags.get("hook") or amp is None or not back or max(back) <= 0.0:
        return None
    return float(amp) / max(back)


def judge_slip(driver, log: dict, status: str, change, cfg: GaitConfig) -> str:
    """Log the slip signs of a step (``change``: the front anchor's joint angles at Rest less
    those when it was placed, from the tip) and return its status, "slipped" on a weak contact."""
    # buckling of the front anchor (4.3 failure modes); a rigid slide is not observable
    log["front_anchor_deform"] = round(float(np.max(np.abs(change))), 4)
    log["front_anchor_deform_joints"] = [round(float(c), 3) for c in change]
    ratio = weak_contact_ratio(log.get("front_anchor", {}), log.get("back_anchor", {}).get("amplitudes_back"))
    log["front_anchor_weak_ratio"] = None if ratio is None else round(ratio, 4)
    weak = cfg.slip.weak_anchor
    if status == "ok" and ratio is not None and weak is not None and ratio < weak:
        status = "slipped"
    log["reference_spread"] = round(reference_spread(driver), 4)
    return status

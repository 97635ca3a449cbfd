"""Bullet experience source: K adaptive concertina steps with front and back sweeps in Bullet.

The physics counterpart of :mod:`sim.synthetic` (issue 4): the robot of :mod:`sim.bullet_probe`
is driven by the brain's control stack (:mod:`mhmap.control`: ``initial_anchor``,
``concertina_step``, the PokeWalls/Curl sweep of section 5.13, run by
:class:`sim.bullet_body.BulletBody`) and every sweep becomes one
``NodeRecord`` (:func:`mhmap.motion.estimate.node_record`): joint-angle snapshots, the brain's
snapshot poses (reference-pose body estimates, section 2.5.1, expressed in the node frame) and the
GPAC motion estimate (section 4.4.3). ``mhmap walk --sweep`` uses the same sweeps
(:func:`sim.bullet_body.sweep_pair`); both are written against the control API only.

Ground truth (harness only, for evaluation) is taken at the **rest posture at the start of each
sweep** — the node frame — not after the sweep:

* ``truth_body_pose`` / ``truth_gpac_pose``: true body-frame / GPAC-frame pose in the world;
* ``extra["true_snapshot_poses"]``: the true body-frame pose at each snapshot in the true node
  frame, so the brain's snapshot poses can be checked (``snapshot_pose_error``);
* ``extra["true_snapshot_segments"]`` is not stored (too large); the true wall clipping is
  visible through the posture image itself.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from mhmap.config import MhmapConfig
from mhmap.errors import UserError
from mhmap.control.backoff import StallBackoff
from mhmap.io.experience import Experience

log = logging.getLogger(__name__)


class BulletSourceError(UserError):
    """A bad request to the Bullet source (a plan that is not a string of 'f' and 'b')."""


class BulletSource:
    """``BulletSource(world, seed).run(steps)`` → Experience of 2·(steps + 1) sweep nodes.

    ``plan`` may be given instead of ``steps``: a string of 'f'/'b' gait actions. The first pair
    of sweeps is taken from the initial anchored rest posture (action '0'). The loop is the
    brain's :func:`mhmap.explore.plan.follow_plan` over :class:`sim.bullet_body.BulletBody`."""

    def __init__(self, world, seed: int = 0, cfg: MhmapConfig | None = None):
        self.world = world
        self.seed = int(seed)
        self.cfg = MhmapConfig() if cfg is None else cfg
        self.gait = self.cfg.gait

    def run(self, steps: int = 3, plan: str | None = None, progress=None) -> Experience:
        from mhmap.explore.plan import follow_plan
        from sim.bullet_body import BulletBody

        plan = "f" * int(steps) if plan is None else plan
        if any(c not in "fb" for c in plan):
            raise BulletSourceError(f"plan must be a string of 'f' and 'b', got {plan!r}")
        t_start = time.time()
        body = BulletBody(self.world, self.seed, self.cfg, first_forward=plan[:1] != "b")
        nodes, step_log = [], []
        try:
            first = body.start()
            if first.info["initial_anchor"] != "ok":
                log.warning("initial anchor: %s", first.info["initial_anchor"])
            nodes.extend(first.nodes)
            if progress:
                progress(len(nodes), time.time() - t_start)

            def on_step(i, planned, move, felt):
                nodes.extend(felt.nodes)
                step_log.append({"index": i, "action": move.direction, "planned": planned, "status": felt.status,
                                 "ticks": felt.info["ticks"], "wall_s": felt.info["wall_s"],
                                 "motion_est": np.round(felt.motion, 4).tolist()})
                log.info("step %d %s: %s (%.1f s)", i, move.direction, felt.status, felt.info["wall_s"])
                if progress:
                    progress(len(nodes), time.time() - t_start)

            follow_plan(body, plan, StallBackoff.from_gait(self.gait), pose_of=body.odom.world_pose, on_step=on_step)
        finally:
            body.close()
        meta = dict(body.meta(), plan=plan, initial_anchor=first.info["initial_anchor"], steps=step_log,
                    bullet_seconds=round(time.time() - t_start, 1))
        return Experience(nodes, meta=meta)


def true_snapshot_poses(rec) -> np.ndarray | None:
    """The true snapshot poses of a Bullet record (node frame), or None if not recorded."""
    v = rec.extra.get("true_snapshot_poses") if rec.extra else None
    if v is None:
        return None
    return np.asarray(v, float).reshape(-1, 3)


def snapshot_pose_error(rec) -> dict | None:
    """Brain's snapshot poses against the true ones: max position [m] and heading [rad] error."""
    tru = true_snapshot_poses(rec)
    if tru is None or len(tru) != len(rec.snapshot_poses):
        return None
    est = np.asarray(rec.snapshot_poses, float)
    dp = np.linalg.norm(est[:, :2] - tru[:, :2], axis=1)
    dth = np.abs((est[:, 2] - tru[:, 2] + np.pi) % (2 * np.pi) - np.pi)
    return {"pos_max": float(dp.max()), "pos_mean": float(dp.mean()), "theta_max": float(dth.max()),
            "true_motion_max": float(np.linalg.norm(tru[:, :2], axis=1).max())}

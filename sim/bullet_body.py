"""The Bullet body: the pybullet snake (:mod:`sim.bullet_probe`) driven by the brain's gait,
behind :class:`mhmap.body.Body`.

``start()`` runs the initial anchor and the first sweep pair; ``move(Move)`` one adaptive
concertina step (``mhmap.control.odometry.WalkOdometer``: the gait of chapter 5 and the anchor
odometry of chapter 4) followed by the front and back PokeWalls sweeps of section 5.13
(:func:`sweep_pair`, shared with :class:`sim.bullet_source.BulletSource`). The move's steer becomes a curl bias of the head's lead
joints during the first Front-Extend (``steer_bias`` rad per joint; left is negative forward and
positive backward in the joint convention of eq. 4.12, θ_{j+1} = θ_j − φ_j). Whether the
compliant head really takes the arm is measured, not assumed.

Bullet's state cannot be pickled: ``state()`` is the list of moves made, and ``restore()`` makes
them again in a fresh simulation (deterministic for the same seed and build), so a resumed
exploration continues from the same physical state.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from mhmap.body import STATUSES, Felt, Move
from mhmap.config import MhmapConfig
from mhmap.control.driver import Driver
from mhmap.control.odometry import WalkOdometer
from mhmap.config.gait import GaitConfig
from mhmap.control.side import Side
from mhmap.control.stability import segment_prescriptive_stable
from mhmap.control.sweep import PokeWalls
from mhmap.geometry.gpac import gpac_frame
from mhmap.geometry.poses import relative
from mhmap.motion.estimate import node_record, reseed_after_sweep, still_half_pose

log = logging.getLogger(__name__)


class BulletBody:
    """The physical body in Bullet (see the module docstring)."""

    def __init__(self, world, seed: int = 0, cfg: MhmapConfig | None = None,
                 steer_bias: float = 0.2, first_forward: bool = True, sweeps: bool = True):
        from sim.bullet_probe import BulletProbe
        self.world, self.seed = world, int(seed)
        self.cfg = MhmapConfig() if cfg is None else cfg
        self.gait = self.cfg.gait
        self.steer_bias = float(steer_bias)
        self.first_forward = bool(first_forward)      # the initial anchor's direction
        self.sweeps = bool(sweeps)                    # False: steps only (``mhmap walk`` without --sweep)
        self.probe = BulletProbe(world, self.cfg.robot, self.cfg.pid, seed=self.seed)
        self.driver = Driver(self.probe, self.cfg.robot, self.gait, self.cfg.stability)
        self.odom = WalkOdometer(self.driver, self.cfg, self.gait, origin=world.start)
        self.moves: list[Move] = []
        self.next_node = 0
        self.start_gpac = None
        self.physics_seconds = 0.0

    def close(self) -> None:
        self.probe.close()

    # ------------------------------------------------------------------ Body protocol
    def meta(self) -> dict:
        if self.start_gpac is None:
            raise RuntimeError("Bullet body: meta before start")
        # the known start pose is the straight body's midpoint (DESIGN.md); node 0's GPAC frame
        # after the initial anchor is the brain's own estimate of it, from joint angles alone
        return {"world": self.world.name, "start": np.asarray(self.start_gpac).tolist(),
                "placed_at": np.asarray(self.world.start).tolist(), "seed": self.seed, "source": "bullet"}

    def start(self) -> Felt:
        t0 = time.time()
        init = self.odom.start(self.first_forward)
        self.start_gpac = self.odom.world_pose()
        nodes = self._sweeps("0", np.zeros(3), self.first_forward, init.status)
        self.physics_seconds += time.time() - t0
        status = "ok" if init.status == "ok" else "anchor_failed"
        return Felt(status, nodes, np.zeros(3), None, info={"initial_anchor": init.status})

    def bias(self, move: Move) -> float:
        """The head-curl bias of a steer (see the module docstring)."""
        if move.steer not in ("left", "right"):
            return 0.0
        sign = -1.0 if move.steer == "left" else 1.0
        return sign * self.steer_bias * (1.0 if move.direction == "f" else -1.0)

    def move(self, move: Move) -> Felt:
        t0 = time.time()
        forward = move.direction == "f"
        res, motion = self.odom.step(forward, self.bias(move))
        step_s = time.time() - t0
        self.moves.append(move)
        status = res.status if res.status in STATUSES else "stalled"
        sigma = self.odom.sigma
        nodes = self._sweeps(move.direction, motion, forward, res.status,
                             {"motion_sigma": np.round(sigma, 4).tolist(), "step_class": self.odom.step_class})
        self.physics_seconds += time.time() - t0
        return Felt(status, nodes, motion, sigma, info={"stages": res.stages, "ticks": res.ticks, "raw_status": res.status,
                                                         "step_wall_s": round(step_s, 2), "wall_s": round(time.time() - t0, 2)})

    def _sweeps(self, action, motion, forward, status, step_extra: dict | None = None) -> list:
        if not self.sweeps:
            return []
        nodes: list = []
        sweep_pair(self.driver, self.probe, self.cfg, self.gait, nodes, action, motion, forward, status, step_extra)
        for rec in nodes:
            rec.node = self.next_node
            self.next_node += 1
        return nodes

    # ------------------------------------------------------------------ harness (truth)
    def true_points(self) -> np.ndarray:
        """True joint points (N+1, 2), tail first — harness only."""
        segs = self.probe.true_segment_poses()
        l = self.cfg.robot.seg_length
        head = segs[-1, :2] + l * np.array([np.cos(segs[-1, 2]), np.sin(segs[-1, 2])])
        return np.vstack([segs[:, :2], head])

    def true_tips(self) -> tuple[np.ndarray, np.ndarray]:
        """True (tail, head) tip positions — harness only."""
        segs = self.probe.true_segment_poses()
        l = self.cfg.robot.seg_length
        head = segs[-1, :2] + l * np.array([np.cos(segs[-1, 2]), np.sin(segs[-1, 2])])
        return segs[0, :2].copy(), head

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> dict:
        return {"moves": [(m.direction, m.steer) for m in self.moves]}

    def restore(self, s: dict) -> None:
        """Make the recorded moves again (their sweeps are discarded: the mapper has them)."""
        self.start()
        for d, steer in s["moves"]:
            self.move(Move(d, steer))
        log.info("Bullet body: replayed %d moves", len(s["moves"]))


def sweep_halves(forward: bool) -> tuple:
    """(record name, :class:`~mhmap.control.side.Side` direction) of the two sweeps after a move:
    the half leading the move first. A record is named by the half it swept — ``front`` the head
    half, ``back`` the tail half (the halves :func:`mhmap.sensing.posture_image.anchored_segments`
    and the kinematic body name) — so after a backward move the first record is ``back``."""
    lead = "front" if forward else "back"
    return ((lead, forward), ("back" if forward else "front", not forward))


def sweep_pair(driver, probe, cfg: MhmapConfig, gait: GaitConfig, nodes: list, action: str, motion,
               forward: bool, step_status: str, step_extra: dict | None = None) -> list[float]:
    """The two PokeWalls sweeps (5.13) from the current rest posture, the leading half first
    (:func:`sweep_halves`); appends two
    NodeRecords to ``nodes`` and returns the wall time of each sweep. ``step_extra`` (the step's
    own motion σ and class) goes into both records' ``extra``. Used by
    :class:`BulletBody` (so by :class:`sim.bullet_source.BulletSource` and ``mhmap walk --sweep``).

    The brain's snapshot poses align the still half with its rest shape (joint angles only);
    after each sweep the reference poses are re-seeded from the held half
    (``reseed_after_sweep``). Ground truth (harness only) is read at the rest posture before
    the sweep, which is the node frame."""
    times = []
    for i, (name, half) in enumerate(sweep_halves(forward)):
        rest_phi, rest_body = driver.phi.copy(), driver.body_estimate()
        true_rest = probe.true_body_pose()
        true_gpac = gpac_frame(rest_phi, cfg.robot, cfg.gpac, root_pose=true_rest)
        bodies, true_snaps = [], []
        side = Side(driver.n, half)
        swept = np.zeros(driver.n, bool)
        swept[side.joints(0, side.n // 2)] = True
        still = np.nonzero(segment_prescriptive_stable(swept))[0]

        def on_snapshot(s):
            bodies.append(still_half_pose(rest_phi, rest_body, s, still, cfg.robot, cfg.motion.still_joint_tol))
            true_snaps.append(relative(true_rest, probe.true_body_pose()))

        t0 = time.time()
        pw = PokeWalls(driver, side, gait, on_snapshot=on_snapshot)
        status = driver.run(pw, gait.settle.step_max_ticks)
        reseed_after_sweep(driver.refs, rest_phi, rest_body, driver.phi, still, cfg.robot, cfg.motion.still_joint_tol)
        times.append(time.time() - t0)
        end_drift = relative(true_rest, probe.true_body_pose())
        extra = {**(step_extra or {}), "sweep_status": status, "step_status": step_status,
                 "tip_contacts": pw.flags.get("tip_contacts", 0), "sweep_s": round(times[-1], 2),
                 "true_snapshot_poses": np.round(np.asarray(true_snaps), 5).tolist(),
                 "true_end_drift": np.round(end_drift, 5).tolist()}
        nodes.append(node_record(len(nodes), name, action if i == 0 else "0", rest_phi, rest_body,
                                 pw.snapshots, bodies, motion if i == 0 else np.zeros(3),
                                 truth_body=true_rest, truth_gpac=true_gpac, robot=cfg.robot, extra=extra))
    return times

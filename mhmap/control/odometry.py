"""Step odometry from the anchors the gait declares immobile (sections 4.3.2, 5.10, 5.11).

A concertina step holds the rear anchor while the front extends and anchors (Front-Extend,
Front-Anchor) and the front anchor while the back is drawn up (Back-Extend, Back-Anchor). The
behaviour knows this: it is prescriptive stability at the granularity of the stages. So the
body pose at the end of the step follows from the joint angles at three instants: the rear
anchor's segments are aligned from the step's start onto the posture at the end of Front-Anchor
(both anchors hold: the hand-over of 4.3.2), and the front anchor's segments from there onto the
final Rest posture. The per-tick references (Algorithm 3) lose every reference in most steps in
Bullet (the front anchor's joints tremble under the drawn-up back), and each recovery from the
last best reference adds its error; the hand-over at the stage boundary does not depend on that.

Measured in Bullet (straight, 10 forward + 10 backward steps, seed 0, the same physics; GPAC
step transform against the true one): references xy error rms 0.227 m (max 0.776), heading rms
0.088 rad (max 0.207); anchor odometry xy rms 0.086 m (max 0.239), heading rms 0.023 rad
(max 0.061).
"""
from __future__ import annotations

import numpy as np

from ..config import MhmapConfig, RobotConfig
from ..geometry.gpac import step_transform
from ..motion.estimate import MotionTracker, still_half_pose
from ..motion.step_sigma import class_sigma, step_class
from .side import Side
from ..config.gait import GaitConfig
from .step import StepResult, concertina_step, initial_anchor


def anchor_segments(n_joints: int, forward: bool, merge: int, c_to: int) -> tuple[np.ndarray, np.ndarray]:
    """(front, rear) segment indices: the front anchor is the segments in front of joint
    ``merge + 1`` (counted from the front tip), the rear anchor the segments behind joint
    ``c_to + 2``, the joints Front-Extend leaves untouched (5.11.1). Joint j joins segments j and
    j + 1."""
    side = Side(n_joints, forward)
    if not 0 <= merge < n_joints or not 0 <= c_to + 2 < n_joints:
        raise ValueError(f"anchor_segments: merge {merge} / c_to {c_to} outside 0..{n_joints - 1}")
    jf = side.joints(0, merge)
    jr = side.joints(c_to + 2, n_joints - 1)
    front = np.unique(jf + 1) if forward else np.unique(jf)
    rear = np.unique(jr) if forward else np.unique(jr + 1)
    return front, rear


class AnchorOdometry:
    """Body pose at the end of each concertina step from the anchors (see the module doc).

    ``begin()`` before ``concertina_step``, ``finish(result)`` after it: returns the body pose
    in the frame of the driver's body estimate at ``begin`` and re-seeds the driver's references
    from it, so the per-tick references (used by the sweeps) continue from the same pose. A step
    that never anchored its front (a stall retracts to its start) is aligned on the rear anchor
    alone."""

    def __init__(self, driver, gait: GaitConfig = GaitConfig(), robot: RobotConfig = RobotConfig()):
        self.d, self.gait, self.robot = driver, gait, robot
        self._start = None
        self._handover = None
        driver.stage_listeners.append(self._on_stage)

    def _on_stage(self, name: str, status: str) -> None:
        if name == "front_anchor" and status == "ok":
            self._handover = np.asarray(self.d.phi, float).copy()

    def begin(self) -> None:
        body = self.d.body_estimate()
        if body is None:
            raise ValueError("AnchorOdometry.begin: the driver has no body estimate")
        self._start = (np.asarray(self.d.phi, float).copy(), np.asarray(body, float))
        self._handover = None

    def finish(self, result) -> np.ndarray:
        if self._start is None:
            raise ValueError("AnchorOdometry.finish called without begin")
        phi0, body0 = self._start
        phi1 = np.asarray(self.d.phi, float).copy()
        fa = result.stages.get("front_anchor", {})
        c_to = int(self.gait.extend.slide_c_to)
        if self._handover is not None and "merge" in fa:
            front, rear = anchor_segments(self.d.n, result.forward, int(fa["merge"]), c_to)
            body_h = still_half_pose(phi0, body0, self._handover, rear, self.robot)
            body1 = still_half_pose(self._handover, body_h, phi1, front, self.robot)
        else:
            _, rear = anchor_segments(self.d.n, result.forward, 0, c_to)
            body1 = still_half_pose(phi0, body0, phi1, rear, self.robot)
        self.d.refs.initialize(phi1, body_pose=body1)
        self._start = None
        return body1


class WalkOdometer:
    """The robot's own motion estimate over a walk, one object per walk (chapter 4): the initial
    anchor's rest frame (kept on the known start axis with ``MhmapConfig.motion.start_on_axis``),
    then each concertina step's GPAC motion (4.4.3) from :class:`AnchorOdometry`, or from the
    per-tick references without ``motion.anchor_odometry``. Used by the Bullet experience source
    and ``mhmap walk``."""

    def __init__(self, driver, cfg: MhmapConfig, gait: GaitConfig, origin):
        self.d, self.cfg, self.gait = driver, cfg, gait
        self.tracker = MotionTracker(cfg.robot, cfg.gpac, origin=origin)
        self.anchors = AnchorOdometry(driver, gait, cfg.robot) if cfg.motion.anchor_odometry else None
        self._refs = None
        self.step_class, self._last_forward = None, None

    def start(self, forward: bool) -> StepResult:
        """The initial anchor (``initial_anchor``) and node 0's rest frame."""
        init = initial_anchor(self.d, forward, self.gait)
        self.tracker.rest(self.d.body_estimate(), self.d.phi)
        if self.cfg.motion.start_on_axis:
            self.tracker.assume_start_axis()
        return init

    def step(self, forward: bool, steer_bias: float = 0.0) -> tuple[StepResult, np.ndarray]:
        """One concertina step (``steer_bias``: see ``concertina_step``); returns its result and
        its estimated GPAC motion, and keeps the estimate's own σ (``sigma``, x y θ) and the
        step's class (``step_class``, :mod:`mhmap.motion.step_sigma`)."""
        prev = (np.asarray(self.d.phi, float).copy(), self.d.body_estimate())
        if self.anchors:
            self.anchors.begin()
        res = concertina_step(self.d, forward, self.gait, steer_bias)
        refs_body = self.d.body_estimate()
        self._refs = (prev, refs_body, np.asarray(self.d.phi, float).copy())
        body = self.anchors.finish(res) if self.anchors else refs_body
        previous = self.step_class if self._last_forward == forward else None
        self.step_class = step_class(res.status, res.stages, previous, first=self.step_class is None)
        self._last_forward = forward
        return res, self.tracker.rest(body, self.d.phi)

    @property
    def sigma(self) -> np.ndarray | None:
        """The last step's motion σ (x, y, θ), from its class (None before the first step)."""
        return None if self.step_class is None else class_sigma(self.step_class, self.cfg.motion.step_sigma)

    def refs_motion(self) -> np.ndarray:
        """The last step's GPAC motion as the per-tick references saw it (for comparison)."""
        if self._refs is None:
            raise ValueError("WalkOdometer.refs_motion: no step yet")
        (phi0, body0), body1, phi1 = self._refs
        return step_transform(body0, phi0, body1, phi1, self.cfg.robot, self.cfg.gpac)

    def world_pose(self) -> np.ndarray:
        """The last rest posture's GPAC frame in the world (the known start composed in)."""
        return self.tracker.world_pose()

"""Motion estimate of one gait step (section 4.4.3) and node records for sweeps.

The step's motion is the GPAC-frame transform between the rest postures before and after the
step, each rest posture placed by its reference-pose body estimate (section 4.3.2).
"""
from __future__ import annotations

import numpy as np

from ..config import GPACConfig, RobotConfig
from ..geometry.gpac import gpac_frame, step_transform
from ..geometry.poses import compose, relative, rigid_fit
from ..geometry.kinematics import segment_poses
from ..io.experience import NodeRecord


class MotionTracker:
    """Accumulates the GPAC-frame pose of successive rest postures from step transforms."""

    def __init__(self, robot: RobotConfig = RobotConfig(), cfg: GPACConfig = GPACConfig(), origin=(0.0, 0.0, 0.0)):
        self.robot, self.cfg = robot, cfg
        self.pose = None            # GPAC frame of the last rest posture in the estimate frame
        self.origin = np.asarray(origin, float)
        self._last = None

    def rest(self, body_estimate, phi) -> np.ndarray:
        """Register a rest posture; returns the motion since the previous one (zeros first)."""
        phi = np.asarray(phi, float)
        body = np.asarray(body_estimate, float)
        if self._last is None:
            self.pose = gpac_frame(phi, self.robot, self.cfg, root_pose=body)
            motion = np.zeros(3)
        else:
            motion = step_transform(self._last[0], self._last[1], body, phi, self.robot, self.cfg)
            self.pose = compose(self.pose, motion)
        self._last = (body, phi)
        return motion

    def assume_start_axis(self) -> np.ndarray:
        """Use the known start (DESIGN.md: the body lies straight along the pipe, its midpoint at
        ``origin``): a first anchor formed in that pipe leaves the GPAC frame (4.4) on the pipe's
        axis, so the last rest posture's frame keeps the start's heading and lateral position and
        only its displacement along the axis comes from the estimate. Forming the first anchors
        from a straight body moves the unanchored half, which the references take for immobile
        (Bullet, T_side s0: estimated heading −0.125 rad against the true 0.004). Call after the
        first ``rest``; returns the corrected frame in the estimate frame."""
        if self.pose is None:
            raise ValueError("assume_start_axis: no rest posture registered yet")
        self.pose = np.array([float(self.pose[0]), 0.0, 0.0])
        return self.pose.copy()

    def world_pose(self) -> np.ndarray:
        """Current GPAC frame composed with the known start pose (``origin``)."""
        return compose(self.origin, self.pose)


def node_record(node: int, sweep: str, action: str, rest_phi, rest_body, snapshots, snapshot_bodies, motion,
                truth_body=None, truth_gpac=None, robot: RobotConfig = RobotConfig(), extra=None) -> NodeRecord:
    """A NodeRecord: snapshot poses are the body-frame estimates expressed in the node frame (the
    body frame of the rest posture at the start of the sweep)."""
    poses = [relative(rest_body, b) for b in snapshot_bodies]
    return NodeRecord(node=node, sweep=sweep, action=action, rest_phi=np.asarray(rest_phi, float),
                      snapshots=np.asarray(snapshots, float).reshape(-1, len(rest_phi)),
                      snapshot_poses=np.asarray(poses, float).reshape(-1, 3), motion=np.asarray(motion, float),
                      truth_body_pose=None if truth_body is None else np.asarray(truth_body, float),
                      truth_gpac_pose=None if truth_gpac is None else np.asarray(truth_gpac, float),
                      extra=dict(extra or {}))


def rigid_still_segments(rest_phi, phi, segments, tol: float) -> np.ndarray:
    """The longest run of consecutive ``segments`` whose joints between them turned at most
    ``tol`` rad since the rest posture: the part of the still half that kept its shape (the
    largest contiguous set of 2.5.1, applied to the held half). A loaded anchor joint that
    relaxes while the other half sweeps would otherwise bend the alignment. Falls back to all
    ``segments`` when no run has two segments."""
    seg = np.unique(np.asarray(segments, int))
    turned = np.abs(np.asarray(phi, float) - np.asarray(rest_phi, float))
    best, run = seg[:1], seg[:1]
    for a, b in zip(seg[:-1], seg[1:]):
        # segments a and b are joined rigidly when adjacent and joint a (between them) held
        if b == a + 1 and turned[a] <= tol:
            run = np.append(run, b)
        else:
            run = np.array([b])
        if run.size > best.size:
            best = run
    return best if best.size >= 2 else seg


def still_half_pose(rest_phi, rest_body, phi, segments, robot: RobotConfig = RobotConfig(),
                    tol: float | None = None) -> np.ndarray:
    """Body-frame pose during a sweep from the joint angles alone: the segments of the still
    (anchored) half, placed kinematically from the body frame, are aligned rigidly (2-D least
    squares, Kabsch) with the same segments in the rest posture placed at ``rest_body``. The
    still half is immobile by assumption (section 5.13, PokeWalls holds it), so the alignment
    gives the body pose without the stale or re-activated references of the swept half
    (section 2.5.1 concerns). With ``tol`` only the still segments that kept their shape
    (:func:`rigid_still_segments`) are aligned."""
    seg = np.asarray(segments, int)
    if seg.size < 2:
        raise ValueError(f"still_half_pose needs at least 2 still segments, got {seg.size}")
    if tol is not None:
        seg = rigid_still_segments(rest_phi, phi, seg, tol)
    l, b = robot.seg_length, robot.body_index
    a = segment_poses(np.asarray(rest_phi, float), l, root=b, root_pose=np.asarray(rest_body, float))[seg, :2]
    q = segment_poses(np.asarray(phi, float), l, root=b, root_pose=(0.0, 0.0, 0.0))[seg, :2]
    return rigid_fit(q, a)


def reseed_after_sweep(refs, rest_phi, rest_body, phi, still, robot: RobotConfig = RobotConfig(),
                       tol: float | None = None) -> np.ndarray:
    """After a PokeWalls sweep (5.13): the swept half's reference poses were deactivated and
    re-created while it moved, and the references carried out of the sweep have drifted with
    them. The held half did not move, so the body pose is that half aligned with its rest shape
    (:func:`still_half_pose`), and only that half gets active references again (the first case of
    4.3.2 with the body frame at that pose). Measured in Bullet, straight pipe, seed 0: the next
    step's motion estimate went from (0.13, −0.73 m, 0.53 rad) to (0.58, −0.12 m, 0.13 rad)
    against the true (0.59, 0.00 m, 0.02 rad). Returns the body pose."""
    body = still_half_pose(rest_phi, rest_body, phi, still, robot, tol)
    refs.initialize(phi, body_pose=body, segments=still)
    return body


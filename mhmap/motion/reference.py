"""Reference poses (section 4.3.2, Algorithms 3 and 4; averaging of section 2.5.1).

A reference pose is the pose of a body segment believed immobile in the global frame. Each
tick, a segment that is both prescriptively stable (the behaviour's control bits of its joints
are 0) and locally stable (its joints' variances are low) becomes active, its pose computed
kinematically (eqs. 4.12/4.13) from the nearest active reference; a segment violating either
condition is deactivated. With no active reference, a new one is derived from the last best
reference: the inactive one that had been contiguously active the longest (section 4.3.2).

The pose of any segment (the body frame, segment N/2, by default) is estimated as the circular
average of its kinematic pose from every reference in the largest contiguous run of active
references (section 2.5.1, Figure 2.12).
"""
from __future__ import annotations

import numpy as np

from ..geometry.kinematics import segment_poses
from ..geometry.runs import longest_run_indices


def pose_from(phi, k: int, pose_k, i: int, seg_length: float) -> np.ndarray:
    """Algorithm 4: the pose of segment ``i`` from the pose of segment ``k`` and the joint angles."""
    return segment_poses(phi, seg_length, root=k, root_pose=pose_k)[i]


def circular_mean_pose(poses) -> np.ndarray:
    poses = np.asarray(poses, float).reshape(-1, 3)
    return np.array([poses[:, 0].mean(), poses[:, 1].mean(),
                     np.arctan2(np.sin(poses[:, 2]).mean(), np.cos(poses[:, 2]).mean())])


def reject_outliers(ests, tol: float | None) -> np.ndarray:
    """Keep the estimates whose position lies within ``tol`` m of the component-wise median of
    all of them (a stale reference, e.g. a head segment whose pose was derived while it still
    moved, otherwise drags the average of section 2.5.1); the one nearest the median is always
    kept. ``tol`` None keeps everything."""
    ests = np.asarray(ests, float).reshape(-1, 3)
    if tol is None or len(ests) < 3:
        return ests
    d = np.linalg.norm(ests[:, :2] - np.median(ests[:, :2], axis=0), axis=1)
    keep = d <= tol
    keep[np.argmin(d)] = True
    return ests[keep]


class ReferencePoses:
    """Algorithm 3 state: active mask and reference poses of the N segments."""

    def __init__(self, n_segments: int = 40, seg_length: float = 0.15, body_index: int | None = None,
                 outlier_tol: float | None = 0.02):
        self.n = n_segments
        self.outlier_tol = outlier_tol
        self.l = seg_length
        self.body = n_segments // 2 if body_index is None else body_index
        self.active = np.zeros(n_segments, bool)
        self.poses = np.full((n_segments, 3), np.nan)
        self.age = np.zeros(n_segments, int)            # ticks contiguously active
        self.last_pose = np.full((n_segments, 3), np.nan)
        self.last_age = np.zeros(n_segments, int)       # duration of the last active period
        self.last_phi = [None] * n_segments              # joint angles when it was deactivated
        self.recoveries = 0
        self._last_phi = None

    def initialize(self, phi, body_pose=(0.0, 0.0, 0.0), segments=None) -> None:
        """First case of section 4.3.2: the body frame is set to ``body_pose`` (the origin of the
        global frame); ``segments`` (default: all) get active references derived from it."""
        phi = np.asarray(phi, float)
        all_poses = segment_poses(phi, self.l, root=self.body, root_pose=body_pose)
        idx = np.arange(self.n) if segments is None else np.asarray(segments, int)
        self.active[:] = False
        self.active[idx] = True
        self.poses[:] = np.nan
        self.poses[idx] = all_poses[idx]
        self.age[:] = 0
        self._last_phi = phi.copy()

    def _parent(self, i: int, phi=None):
        """(j, pose_j, phi_j): the nearest active reference with the current angles, or, with none
        active, the last best reference (longest last active period) with the angles of the tick
        it was deactivated on: the new reference is then placed assuming it has not moved since
        (true of a segment that has just been found anchored), not assuming that the old one,
        which was deactivated because it started to move, is still where it was."""
        act = np.nonzero(self.active)[0]
        if act.size:
            j = int(act[np.argmin(np.abs(act - i))])
            return j, self.poses[j], phi
        known = np.nonzero(np.isfinite(self.last_pose[:, 0]))[0]
        if known.size == 0:
            return None
        j = int(known[np.argmax(self.last_age[known])])
        self.recoveries += 1
        lp = self.last_phi[j]
        return j, self.last_pose[j], (phi if lp is None else lp)

    def update(self, phi, prescriptive, local) -> None:
        """One tick of Algorithm 3. ``prescriptive`` and ``local`` are per-segment boolean masks.

        New references are derived from the references active at the start of the tick (before
        this tick's deactivations), so a hand-over between anchors on the same tick is exact."""
        phi = np.asarray(phi, float)
        stable = np.asarray(prescriptive, bool) & np.asarray(local, bool)
        new = np.nonzero(stable & ~self.active)[0]
        if new.size:
            parent = None
            created = {}
            for i in new:
                p = self._parent(int(i), phi) if parent is None or self.active.any() else parent
                if p is None:
                    break
                parent = p
                created[int(i)] = pose_from(p[2], p[0], p[1], int(i), self.l)
            for i, pose in created.items():
                self.poses[i] = pose
                self.active[i] = True
                self.age[i] = 0
        drop = np.nonzero(~stable & self.active)[0]
        for i in drop:
            self.last_pose[i] = self.poses[i]
            self.last_age[i] = self.age[i]
            self.last_phi[i] = self._last_phi if self._last_phi is not None else phi.copy()
            self.active[i] = False
            self.poses[i] = np.nan
            self.age[i] = 0
        self.age[self.active] += 1
        self._last_phi = phi.copy()

    def estimate(self, phi, target: int | None = None) -> np.ndarray | None:
        """Pose of segment ``target`` (default the body frame) averaged over the largest contiguous
        set of active references (section 2.5.1); falls back on the last best reference."""
        phi = np.asarray(phi, float)
        target = self.body if target is None else target
        run = longest_run_indices(self.active)
        if run.size == 0:
            p = self._parent(target, phi)
            if p is None:
                return None
            self.recoveries -= 1            # an estimate is not a recovery of a reference
            return pose_from(phi, p[0], p[1], target, self.l)
        ests = np.array([pose_from(phi, int(k), self.poses[k], target, self.l) for k in run])
        return circular_mean_pose(reject_outliers(ests, self.outlier_tol))

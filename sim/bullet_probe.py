"""The Bullet body: the 40-segment planar snake in a pipe world, behind the probe interface.

Implements ``mhmap.probe.Probe`` (DESIGN.md): per control tick of 10 ms the brain reads the 39
joint angles φ, sets target angles α and maximum torques m, and advances the tick. Each joint is
driven by the PID of Algorithm 1 (section 1.4), whose clamped output is a *velocity* command
given to Bullet's joint motor, which tries to satisfy it under the maximum torque m.

Physical model (decisions, see also ``mhmap bench sim``):

* **Planar by construction, no floor contact.** The snake is one pybullet multibody with a fixed
  (massless) base and a virtual root chain prismatic-x → prismatic-y → revolute-z that carries
  segment 0 (the tail); segments 1..39 hang from it by the 39 revolute joints about z. The whole
  body therefore stays exactly in the plane with gravity off and no floor contacts at all (DESIGN
  notes ~17× real time without a floor vs ~9× with one). The root joints are unactuated (their
  default motors are disabled) and frictionless.
* **Near-frictionless floor** is modelled as a small viscous drag on every link: Bullet's
  multibody linear/angular damping acts per link on that link's own velocity
  (force ≈ −c·m·v), so ``floor_damping`` [1/s] behaves like a light, distributed, slip-only
  floor without any contact points.
* **Units.** SI: metres, kilograms, seconds; torque in N·m. Each box segment is
  l × w × h = 0.15 × 0.05 × 0.05 m with mass ``SEGMENT_MASS`` = 1 kg (≈ 2.7 t/m³, aluminium-like),
  40 kg in all. The study's maximum torque 75 is read as 75 N·m: ample to hold a posture pressed
  against both walls of a 0.4 m pipe (the wall reaction stops the joint, leaving the joint error
  anchoring relies on, section 5.4), while a compliant joint (m of order 1 N·m) yields to the
  walls and to the pull of the rest of the body (section 5.9).
* **Walls** are static boxes, one per wall segment of ``world.wall_segments``, ``WALL_THICKNESS``
  thick, placed on the *outside* of the free space (the side away from ``world.free_space``) so
  the free width is exactly the nominal one. Walls and segments have lateral friction 1.0 with
  Bullet's friction anchors on (they stop the slow contact drift of a sustained push), so
  anchors hold.
* **Self-collision** between segments is off (as in the study's joint range ±160° the body
  cannot fold onto itself with adjacent links; non-adjacent contacts are rare and costly).
* **Joint convention.** The brain's φ_j follows ``mhmap.geometry.kinematics``:
  θ_{j+1} = θ_j − φ_j. Bullet's revolute joint about +z gives θ_{j+1} = θ_j + q_j, so φ_j = −q_j.
* **Solver.** Bullet's default sequential-impulse solver with 10 iterations does not converge on
  a 39-motor chain: in free space a joint commanded to hold 0 bent by 0.05–0.2 rad while its
  neighbours moved, and a sinusoid was still 0.2 rad off after 1.5 s. The MLCP Dantzig solver
  (``solver="dantzig"``, the default) solves motors and contacts exactly: free-space tracking
  reaches the PID dead band (0.0005 rad) within ~1 s. It costs speed with many contacts (box
  segments pressing both walls: ~40 contact points); ``shape="capsule"`` (same length and width,
  rounded ends) halves the contact points and is ~1.5–2× faster there. ``solver="si"`` remains
  for speed experiments. Figures: ``mhmap bench sim``.
* **Time.** One tick = one ``stepSimulation`` of 10 ms (fixed time step); nothing depends on the wall clock, so the same set-up and the same
  commands give bit-identical joint trajectories. ``seed`` feeds the probe's Generator (kept for
  optional perturbations; none are drawn by default).

Ground truth (``true_segment_poses``, ``true_body_pose``) is for the harness only and is not part
of the probe interface.
"""
from __future__ import annotations

import contextlib
import os
import sys

import numpy as np
import pybullet as pb

from mhmap.config import PIDConfig, RobotConfig
from mhmap.geometry.kinematics import segment_poses
from mhmap.errors import MhmapError

SEGMENT_MASS = 1.0        # kg per box segment
SEGMENT_HEIGHT = 0.05     # m
WALL_THICKNESS = 0.05     # m
WALL_HEIGHT = 0.2         # m
WALL_FRICTION = 1.0
SEGMENT_FRICTION = 1.0
FLOOR_DAMPING = 0.5       # 1/s, per-link viscous drag standing in for the near-frictionless floor
SOLVER_ITERATIONS = 10
SOLVERS = {"dantzig": 3, "si": 1}   # pybullet constraintSolverType: MLCP+Dantzig, sequential impulse
SHAPES = ("box", "capsule")
Z = SEGMENT_HEIGHT / 2.0  # height of the snake's mid-plane
N_ROOT = 3                # virtual root joints (x, y, θ) before the snake's own joints
# collision shapes per static wall body: with 64 the walls of a generated curved pipe (92 boxes)
# did not act at all (the snake passed through them; ray tests missed them), with 8 or 12 they do;
# the built-in worlds have at most 12 boxes, so each is still one body
_MAX_SHAPES = 12


class BulletProbeError(MhmapError, ValueError):
    pass


@contextlib.contextmanager
def _quiet_stdout():
    """Silence Bullet's C-level banner lines (e.g. on switching solvers) on file descriptor 1."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def wall_boxes(world, thickness: float = WALL_THICKNESS) -> np.ndarray:
    """Boxes (m, 5) = (cx, cy, angle, length, thickness) for each wall segment, each placed on
    the side of its segment that lies outside ``world.free_space``."""
    from shapely.geometry import Point
    from shapely.prepared import prep

    segs = np.asarray(world.wall_segments, float).reshape(-1, 2, 2)
    free = prep(world.free_space)
    out = []
    probe = min(1e-3, thickness / 4.0)
    for k, (a, b) in enumerate(segs):
        d = b - a
        length = float(np.hypot(*d))
        if length < 1e-9:
            continue
        u = d / length
        n = np.array([-u[1], u[0]])
        mid = (a + b) / 2.0
        left_free = free.contains(Point(*(mid + probe * n)))
        right_free = free.contains(Point(*(mid - probe * n)))
        if left_free == right_free:
            # a wall with free space on both sides (or neither): centre it on the line
            side = 0.0
        else:
            side = -1.0 if left_free else 1.0
        c = mid + side * n * thickness / 2.0
        out.append((c[0], c[1], np.arctan2(u[1], u[0]), length, thickness))
    return np.array(out, float).reshape(-1, 5)


class BulletProbe:
    """The snake in a pybullet world; see the module docstring for the physical model."""

    def __init__(self, world, robot: RobotConfig = RobotConfig(), pid: PIDConfig = PIDConfig(), seed: int = 0,
                 gui: bool = False, floor_damping: float = FLOOR_DAMPING, walls: bool = True,
                 solver: str = "dantzig", shape: str = "box", solver_iterations: int = SOLVER_ITERATIONS):
        if solver not in SOLVERS:
            raise BulletProbeError(f"solver must be one of {sorted(SOLVERS)}, got {solver!r}")
        if shape not in SHAPES:
            raise BulletProbeError(f"shape must be one of {SHAPES}, got {shape!r}")
        self.solver, self.shape, self.solver_iterations = solver, shape, int(solver_iterations)
        if robot.n_segments < 2:
            raise BulletProbeError(f"robot needs at least 2 segments, got {robot.n_segments}")
        self.world = world
        self.robot = robot
        self.pid = pid
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.dt = float(robot.tick)
        self.ticks = 0
        self._nj = robot.n_joints
        self._cid = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self._cid < 0:
            raise BulletProbeError("could not connect to pybullet")
        self._closed = False
        try:
            self._build(floor_damping, walls)
        except Exception:
            self.close()
            raise
        self._read_at = -1           # the tick whose joint angles _phi holds (read_angles)
        self._phi = np.zeros(self._nj)
        # PID state of Algorithm 1
        self._alpha = np.zeros(self._nj)
        self._max_torque = np.full(self._nj, float(robot.max_torque))
        self._e_sum = np.zeros(self._nj)
        self._e_last = np.zeros(self._nj)
        self._v = np.zeros(self._nj)

    # ------------------------------------------------------------------ set-up
    def _build(self, floor_damping: float, walls: bool) -> None:
        c = self._cid
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0, 0, 0, physicsClientId=c)
        with _quiet_stdout():
            pb.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0, numSolverIterations=self.solver_iterations,
                                         deterministicOverlappingPairs=1,
                                         constraintSolverType=SOLVERS[self.solver], physicsClientId=c)
        self.wall_ids: list[int] = []
        if walls:
            self._build_walls()
        self._build_snake(floor_damping)

    def _build_walls(self) -> None:
        c = self._cid
        boxes = wall_boxes(self.world)
        for start in range(0, len(boxes), _MAX_SHAPES):
            chunk = boxes[start:start + _MAX_SHAPES]
            k = len(chunk)
            shape = pb.createCollisionShapeArray(
                [pb.GEOM_BOX] * k,
                halfExtents=[[b[3] / 2.0, b[4] / 2.0, WALL_HEIGHT / 2.0] for b in chunk],
                collisionFramePositions=[[b[0], b[1], WALL_HEIGHT / 2.0] for b in chunk],
                collisionFrameOrientations=[pb.getQuaternionFromEuler([0, 0, b[2]]) for b in chunk],
                physicsClientId=c)
            visual = -1
            if pb.getConnectionInfo(c).get("connectionMethod") == pb.GUI:
                visual = pb.createVisualShapeArray(
                    [pb.GEOM_BOX] * k,
                    halfExtents=[[b[3] / 2.0, b[4] / 2.0, WALL_HEIGHT / 2.0] for b in chunk],
                    visualFramePositions=[[b[0], b[1], WALL_HEIGHT / 2.0] for b in chunk],
                    visualFrameOrientations=[pb.getQuaternionFromEuler([0, 0, b[2]]) for b in chunk],
                    physicsClientId=c)
            wid = pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, baseVisualShapeIndex=visual,
                                     physicsClientId=c)
            pb.changeDynamics(wid, -1, lateralFriction=WALL_FRICTION, restitution=0.0, frictionAnchor=1,
                              physicsClientId=c)
            self.wall_ids.append(wid)

    def _segment_shapes(self) -> tuple[int, int]:
        """The collision shape of one segment (box or capsule) and its visual (−1 without a GUI)."""
        c = self._cid
        r = self.robot
        l = r.seg_length
        half = [l / 2.0, r.seg_width / 2.0, SEGMENT_HEIGHT / 2.0]
        if self.shape == "box":
            box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, collisionFramePosition=[l / 2.0, 0, 0],
                                          physicsClientId=c)
        else:  # a capsule along x with the segment's length and width: fewer contact points
            rad = r.seg_width / 2.0
            box = pb.createCollisionShape(pb.GEOM_CAPSULE, radius=rad, height=max(l - 2 * rad, 1e-6),
                                          collisionFramePosition=[l / 2.0, 0, 0],
                                          collisionFrameOrientation=pb.getQuaternionFromEuler([0, np.pi / 2, 0]),
                                          physicsClientId=c)
        vis = -1
        if pb.getConnectionInfo(c).get("connectionMethod") == pb.GUI:
            vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, visualFramePosition=[l / 2.0, 0, 0],
                                       rgbaColor=[0.2, 0.4, 0.9, 1], physicsClientId=c)
        return box, vis

    def _build_snake(self, floor_damping: float) -> None:
        c = self._cid
        n = self.robot.n_segments
        l = self.robot.seg_length
        box, vis = self._segment_shapes()
        eps_mass = 1e-3
        masses, shapes, visuals, pos, orn, ipos, iorn, parents, jtypes, axes = ([] for _ in range(10))
        # virtual root chain: x slider, y slider, heading hinge carrying segment 0
        for jt, ax in ((pb.JOINT_PRISMATIC, [1, 0, 0]), (pb.JOINT_PRISMATIC, [0, 1, 0])):
            masses.append(eps_mass); shapes.append(-1); visuals.append(-1)
            pos.append([0, 0, 0]); orn.append([0, 0, 0, 1]); ipos.append([0, 0, 0]); iorn.append([0, 0, 0, 1])
            parents.append(len(masses) - 1); jtypes.append(jt); axes.append(ax)
        for i in range(n):
            masses.append(SEGMENT_MASS); shapes.append(box); visuals.append(vis)
            pos.append([0, 0, 0] if i == 0 else [l, 0, 0]); orn.append([0, 0, 0, 1])
            ipos.append([l / 2.0, 0, 0]); iorn.append([0, 0, 0, 1])
            parents.append(len(masses) - 1); jtypes.append(pb.JOINT_REVOLUTE); axes.append([0, 0, 1])
        self.body = pb.createMultiBody(
            baseMass=0.0, basePosition=[0, 0, Z], baseOrientation=[0, 0, 0, 1],
            linkMasses=masses, linkCollisionShapeIndices=shapes, linkVisualShapeIndices=visuals,
            linkPositions=pos, linkOrientations=orn,
            linkInertialFramePositions=ipos, linkInertialFrameOrientations=iorn,
            linkParentIndices=parents, linkJointTypes=jtypes, linkJointAxis=axes,
            useMaximalCoordinates=False, physicsClientId=c)
        if self.body < 0:
            raise BulletProbeError("pybullet refused the snake multibody")
        nb = pb.getNumJoints(self.body, physicsClientId=c)
        if nb != N_ROOT + self._nj:
            raise BulletProbeError(f"snake has {nb} joints, expected {N_ROOT + self._nj}")
        self._set_up_joints(floor_damping)

    def _set_up_joints(self, floor_damping: float) -> None:
        """Friction, damping and limits of the snake's links; the free root joints' motors off;
        the straight body placed with its midpoint (segment N/2's rear end) at world.start."""
        c = self._cid
        self._root_joints = list(range(N_ROOT))
        self._joints = list(range(N_ROOT, N_ROOT + self._nj))
        self._all_joints = self._root_joints + self._joints
        pb.changeDynamics(self.body, -1, linearDamping=floor_damping, angularDamping=floor_damping, physicsClientId=c)
        lim = float(self.robot.joint_limit)
        for j in self._all_joints:
            kw = dict(lateralFriction=SEGMENT_FRICTION, restitution=0.0, jointDamping=0.0, frictionAnchor=1)
            if j >= N_ROOT:
                kw.update(jointLowerLimit=-lim, jointUpperLimit=lim)
            pb.changeDynamics(self.body, j, physicsClientId=c, **kw)
        # the root joints are free: disable their default motors
        pb.setJointMotorControlArray(self.body, self._root_joints, pb.VELOCITY_CONTROL,
                                     targetVelocities=[0.0] * N_ROOT, forces=[0.0] * N_ROOT, physicsClientId=c)
        start = np.asarray(self.world.start, float).reshape(3)
        tail = segment_poses(np.zeros(self._nj), self.robot.seg_length, root=self.robot.body_index, root_pose=start)[0]
        for j, v in zip(self._root_joints, tail):
            pb.resetJointState(self.body, j, float(v), 0.0, physicsClientId=c)
        for j in self._joints:
            pb.resetJointState(self.body, j, 0.0, 0.0, physicsClientId=c)

    # ------------------------------------------------------------------ probe interface
    @property
    def n_joints(self) -> int:
        return self._nj

    def read_angles(self) -> np.ndarray:
        """Actual joint angles φ (n_joints,) in the project's convention (φ = −q). Read once per
        tick: the state changes only in :meth:`step` (the brain's read and the PID's read of one
        tick are the same values)."""
        if self._read_at != self.ticks:
            states = pb.getJointStates(self.body, self._joints, physicsClientId=self._cid)
            self._phi = -np.fromiter((s[0] for s in states), float, self._nj)
            self._read_at = self.ticks
        return self._phi.copy()

    def set_targets(self, alpha, max_torque=None) -> None:
        """Target angles α (n_joints,), clipped to the joint range; maximum torques m (scalar or
        per joint, N·m; ``None`` keeps the current ones)."""
        a = np.asarray(alpha, float).reshape(-1)
        if a.size != self._nj:
            raise BulletProbeError(f"set_targets: expected {self._nj} target angles, got {a.size}")
        if not np.all(np.isfinite(a)):
            raise BulletProbeError("set_targets: target angles must be finite")
        lim = float(self.robot.joint_limit)
        self._alpha = np.clip(a, -lim, lim)
        if max_torque is not None:
            m = np.broadcast_to(np.asarray(max_torque, float), (self._nj,)).copy() if np.ndim(max_torque) == 0 \
                else np.asarray(max_torque, float).reshape(-1)
            if m.size != self._nj:
                raise BulletProbeError(f"set_targets: expected {self._nj} maximum torques, got {m.size}")
            if not np.all(np.isfinite(m)) or np.any(m < 0):
                raise BulletProbeError("set_targets: maximum torques must be finite and >= 0")
            self._max_torque = m

    @property
    def targets(self) -> np.ndarray:
        return self._alpha.copy()

    @property
    def max_torques(self) -> np.ndarray:
        return self._max_torque.copy()

    def pid_velocity(self, phi: np.ndarray) -> np.ndarray:
        """One iteration of Algorithm 1 (section 1.4) for every joint; returns v̂ in the brain's
        sign convention. Inside the dead band (|ε| ≤ tol) the controller does not run and the
        motor is told to hold (v̂ = 0)."""
        p = self.pid
        e = self._alpha - phi
        act = np.abs(e) > p.tol
        self._e_sum = np.where(act, self._e_sum + self.dt * e, self._e_sum)
        de = np.where(act, e - self._e_last, 0.0)
        self._e_last = np.where(act, e, self._e_last)
        v = p.p * e + p.i * self._e_sum + p.d * de / self.dt
        v = np.clip(v, -p.v_max, p.v_max)
        self._v = np.where(act, v, 0.0)
        return self._v

    def step(self, n: int = 1) -> None:
        """Advance ``n`` ticks of 10 ms: PID → velocity motors (under the maximum torques) → physics."""
        c = self._cid
        for _ in range(int(n)):
            v = self.pid_velocity(self.read_angles())
            pb.setJointMotorControlArray(self.body, self._joints, pb.VELOCITY_CONTROL,
                                         targetVelocities=(-v).tolist(), forces=self._max_torque.tolist(),
                                         physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
            self.ticks += 1

    @property
    def sim_time(self) -> float:
        return self.ticks * self.dt

    # ------------------------------------------------------------------ ground truth (harness only)
    def true_segment_poses(self) -> np.ndarray:
        """(N, 3) true pose of every segment in the world frame: rear end of the segment and its
        heading (the project's convention). Harness only, never given to the brain."""
        states = pb.getJointStates(self.body, self._all_joints, physicsClientId=self._cid)
        q = np.fromiter((s[0] for s in states), float, len(self._all_joints))
        return segment_poses(-q[N_ROOT:], self.robot.seg_length, root=0, root_pose=q[:N_ROOT])

    def true_body_pose(self) -> np.ndarray:
        """True body-frame pose (segment N/2, the body midpoint) in the world frame."""
        return self.true_segment_poses()[self.robot.body_index]

    def link_frame_poses(self) -> np.ndarray:
        """(N, 3) segment poses read from Bullet's link frames (a cross-check of the truth)."""
        ids = list(range(N_ROOT - 1, N_ROOT - 1 + self.robot.n_segments))
        states = pb.getLinkStates(self.body, ids, computeForwardKinematics=1, physicsClientId=self._cid)
        out = np.empty((len(ids), 3))
        for k, s in enumerate(states):
            out[k, :2] = s[4][:2]
            out[k, 2] = pb.getEulerFromQuaternion(s[5])[2]
        return out

    def contact_count(self) -> int:
        """Number of snake–wall contact points after the last step (diagnostics)."""
        return len(pb.getContactPoints(bodyA=self.body, physicsClientId=self._cid))

    def segment_contacts(self) -> list:
        """Snake–wall contacts after the last step (harness diagnostics, never given to the
        brain): one (segment index, world x, world y, normal force [N], lateral friction
        force [N]) per contact point."""
        out = []
        for cp in pb.getContactPoints(bodyA=self.body, physicsClientId=self._cid):
            link = cp[3]
            if link < N_ROOT - 1:
                continue
            fr = float(np.hypot(cp[10], cp[12]))
            out.append((int(link - (N_ROOT - 1)), float(cp[5][0]), float(cp[5][1]), float(cp[9]), fr))
        return out

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                pb.disconnect(physicsClientId=self._cid)
            except pb.error:
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

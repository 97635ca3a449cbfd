"""Synthetic experience source: anchored rest postures along a route, sweeps clipped by walls.

Not a physics simulation: a fast, seeded stand-in for the Bullet harness that produces the same
records (``mhmap.io.experience``). From a world and its ground truth (``sim.truth``):

* **rest postures** — the body lies along its track (``sim.route``) in a concertina-like wave
  (lateral offset A·sin(2π(s − m)/λ + ψ) about the smoothed centreline, amplitude the local
  clearance so the anchors press the walls but stay inside, as the amplitude search of
  Algorithm 5 (5.4) presses them in any width; ``amplitude`` only caps it in the open space of a
  junction), cut into 40 rigid
  segments of length l by chord marching, from which the joint angles φ and the true body-frame
  pose (segment N/2) follow;
* **sweeps** — from each rest posture a front sweep and a back sweep (two nodes, action '0'
  between them), after the PokeWalls/Curl behaviour of section 5.13: the last j_t joints of the
  free half (j_t = 6, 8, 10, 8, 6) are driven through the angles 0, 25, 30, 0, −25, −30, 0°;
  each transition is clipped by the walls (the largest fraction of the move, found by
  bisection, that keeps every segment inside the free space — a distance field of the world);
  the posture at the end of each transition is a snapshot. The anchored half does not move,
  so the snapshot poses in the node frame are the identity;
* **motion estimate** — the true GPAC-frame motion between consecutive nodes plus Gaussian
  noise (σx, σy, σθ) per gait step; **joint noise** σ [rad] on every recorded angle.

Ground truth rides along in ``truth_body_pose`` / ``truth_gpac_pose``.
"""
from __future__ import annotations

import logging
import time

import networkx as nx
import numpy as np
from scipy.ndimage import uniform_filter1d

from mhmap.config import GPACConfig, RobotConfig
from mhmap.geometry.gpac import gpac_frame
from mhmap.geometry.kinematics import joint_points
from mhmap.geometry.poses import compose, relative, wrap_angle
from mhmap.io.experience import Experience, NodeRecord

from .free_field import FreeField, _fits_kernel, _march, phi_from_points
from .route import Leg, Track, most_room, start_track, straightest, toward
from .truth import truth_of
from .worlds import World, load_world
from mhmap.errors import MhmapError

log = logging.getLogger(__name__)

DEFAULT_MOTION_NOISE = (0.03, 0.01, 0.02)     # σ (x, y, θ) per gait step, a plausible GPAC-estimate error
SWEEP_JOINTS = (6, 8, 10, 8, 6)               # PokeWalls j_t sequence (section 5.13)
CURL_DEG = (0.0, 25.0, 30.0, 0.0, -25.0, -30.0, 0.0)


class SyntheticError(MhmapError, RuntimeError):
    pass


class SyntheticSource:
    """Seeded synthetic experience along a route of a world (see the module docstring)."""

    def __init__(self, world, seed: int = 0, joint_noise: float = 0.0, motion_noise=(0.0, 0.0, 0.0),
                 step: float = 0.45, robot: RobotConfig = RobotConfig(), amplitude: float = 0.25,
                 wavelength: float = 1.5, sweep_joints=SWEEP_JOINTS, curl_deg=CURL_DEG, slither: int = 12, reach: float = 0.6,
                 rng: np.random.Generator | None = None):
        self.world = world if isinstance(world, World) else load_world(world)
        self.truth = truth_of(self.world)
        self.seed = seed
        self.rng = rng if rng is not None else np.random.default_rng(seed)
        self.joint_noise = float(joint_noise)
        self.motion_noise = np.asarray(motion_noise, float).reshape(3)
        if step <= 0:
            raise SyntheticError(f"synthetic source: step must be positive, got {step}")
        self.step, self.robot, self.amplitude, self.wavelength = float(step), robot, float(amplitude), float(wavelength)
        self.sweep_joints, self.curl = tuple(sweep_joints), np.radians(np.asarray(curl_deg, float))
        self.reach = reach
        self.slither = int(slither)
        self.field = FreeField(self.world)
        self.margin = robot.seg_width / 2.0 + 2.5 * self.field.res    # raster error of the distance field
        self.half_span = 0.5 * robot.seg_length * robot.n_segments + 0.6     # track needed each side [m]

    # ---------------------------------------------------------------- body geometry
    def body_points(self, phi, pose, per_segment: int = 4) -> np.ndarray:
        jp = joint_points(phi, self.robot.seg_length, root=self.robot.body_index, root_pose=pose)
        t = np.linspace(0.0, 1.0, per_segment + 1)[:-1]
        mid = jp[:-1, None, :] + t[None, :, None] * np.diff(jp, axis=0)[:, None, :]
        return np.vstack([mid.reshape(-1, 2), jp[-1:]])

    def fits_numpy(self, phi, pose) -> bool:
        """Plain-numpy reference of the clearance test."""
        return bool(np.all(self.field.clearance(self.body_points(phi, pose)) >= self.margin))

    def fits(self, phi, pose) -> bool:
        """Does the posture keep every segment inside the free space (with the raster margin)?"""
        f = self.field
        return bool(_fits_kernel(np.ascontiguousarray(phi, dtype=np.float64), np.asarray(pose, np.float64), f.dist,
                                 f.ox, f.oy, f.res, self.robot.seg_length, self.robot.body_index, self.margin, 4))

    def _wave_base(self, track: Track, m: float):
        key = (id(track), len(track.nodes), round(track.length, 6), round(m, 6))
        if getattr(self, "_base_key", None) != key:
            lo, hi = max(m - self.half_span, 0.0), min(m + self.half_span, track.length)
            s = np.arange(lo, hi + 1e-9, 0.01)
            if len(s) < 10:
                self._base = None
            else:
                c = uniform_filter1d(track.point(s), size=31, axis=0, mode="nearest")
                g = np.gradient(c, axis=0)
                g /= np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)
                nrm = np.column_stack([-g[:, 1], g[:, 0]])
                room = np.clip(self.field.clearance(c) - self.margin - 0.01, 0.0, None)
                self._base = (s, c, nrm, room)
            self._base_key = key
        return self._base

    def _wave(self, track: Track, m: float, phase: float, scale: float, dphase: float = 0.0, side: str = "front",
              ramp: float = 0.6):
        """Concertina curve about the smoothed centreline around arc ``m``: (points, index of m).
        With ``dphase`` the phase shifts by that much on the ``side`` half, ramped in over ``ramp``
        metres from the midpoint so that the curve stays continuous with the other half."""
        base = self._wave_base(track, m)
        if base is None:
            return None, 0
        s, c, nrm, room = base
        # Session 28: the wave presses the walls in every width. The cap was 0.16 m (a body
        # 0.065 m off each wall of a 0.49 m pipe, its sweeps' hull 0.1 m narrower than the pipe and
        # lopsided, the front curves bowed: extending fits at the true poses of generated curved
        # 2004 biased by -8 mrad, -1.8 with the cap at 0.25) and a posture that did not fit
        # shrank ``scale`` × the cap, not × the wave that fits (experiments/results/generalize.md).
        amp = uniform_filter1d(np.minimum(self.amplitude, room) * scale, size=41, mode="nearest")
        ph = phase
        if dphase:
            r = np.clip(((s - m) if side == "front" else (m - s)) / ramp, 0.0, 1.0)
            ph = phase + dphase * (3 * r ** 2 - 2 * r ** 3)
        q = c + (amp * np.sin(2 * np.pi * (s - m) / self.wavelength + ph))[:, None] * nrm
        return q, int(np.argmin(np.abs(s - m)))

    def place(self, track: Track, m: float, phase: float):
        """Rest posture with its midpoint at track arc ``m``: (φ, body pose) or None."""
        n_half = self.robot.n_segments // 2
        for scale in (1.0, 0.7, 0.45, 0.2, 0.0):
            q, k0 = self._wave(track, m, phase, scale)
            if q is None:
                return None
            fwd = _march(q, k0, self.robot.seg_length, self.robot.n_segments - n_half)
            bwd = _march(q[::-1], len(q) - 1 - k0, self.robot.seg_length, n_half)
            if fwd is None or bwd is None:
                return None
            pts = np.vstack([bwd[::-1], fwd[1:]])
            phi, th = phi_from_points(pts)
            pose = np.array([pts[n_half, 0], pts[n_half, 1], th[n_half]])
            if np.max(np.abs(phi)) <= self.robot.joint_limit and self.fits(phi, pose):
                return phi, pose
        return None

    def reshape_half(self, track: Track, m: float, phi0, pose, side: str, phase: float, dphase: float):
        """The free half re-laid on a concertina wave of another ``phase`` (the anchored half and
        the body-frame segment fixed); None if it does not fit."""
        b = self.robot.body_index
        jp = joint_points(phi0, self.robot.seg_length, root=b, root_pose=pose)
        for scale in (1.0, 0.7, 0.45):
            q, _ = self._wave(track, m, phase, scale, dphase, side)
            if q is None:
                return None
            if side == "front":
                p0 = jp[b + 1]
                k = int(np.argmin(np.sum((q - p0) ** 2, axis=1)))
                new = _march(q, k, self.robot.seg_length, self.robot.n_segments - b - 1, p0=p0)
                if new is None:
                    continue
                pts = np.vstack([jp[:b + 1], new])
            else:
                p0 = jp[b - 1]
                rq = q[::-1]
                k = int(np.argmin(np.sum((rq - p0) ** 2, axis=1)))
                new = _march(rq, k, self.robot.seg_length, b - 1, p0=p0)
                if new is None:
                    continue
                pts = np.vstack([new[::-1], jp[b:]])
            phi, _ = phi_from_points(pts)
            keep = slice(0, b) if side == "front" else slice(b - 1, None)
            phi[keep] = np.asarray(phi0)[keep]
            if np.max(np.abs(phi)) <= self.robot.joint_limit and self.fits(phi, pose):
                return phi
        return None

    # ---------------------------------------------------------------- sweeps
    def sweep(self, phi0, pose, side: str, track: Track | None = None, m: float = 0.0, phase: float = 0.0) -> np.ndarray:
        """Snapshots (S, N−1) of a front or back sweep from rest posture ``phi0``: first the free
        half slides its concertina wave through ``slither`` phases (the body brushes the pipe
        from wall to wall), then the Curl/PokeWalls sequence of the tip joints (section 5.13)."""
        nj = self.robot.n_joints
        cur = np.array(phi0, float)
        snaps = [cur.copy()]
        if track is not None and self.slither > 0:
            for k in range(1, self.slither + 1):
                new = self.reshape_half(track, m, phi0, pose, side, phase, 2 * np.pi * k / self.slither)
                if new is not None:
                    snaps.append(new)
        for jt in self.sweep_joints:
            jt = min(jt, nj // 2)
            idx = np.arange(nj - jt, nj) if side == "front" else np.arange(0, jt)
            for a in self.curl:
                target = cur.copy()
                target[idx] = a
                d = target - cur
                if self.fits(cur + d, pose):
                    f = 1.0
                else:
                    lo, hi = 0.0, 1.0
                    for _ in range(8):
                        mid = 0.5 * (lo + hi)
                        if self.fits(cur + mid * d, pose):
                            lo = mid
                        else:
                            hi = mid
                    f = lo
                cur = cur + f * d
                snaps.append(cur.copy())
        return np.array(snaps)

    # ---------------------------------------------------------------- travel
    def _tips(self, track: Track, phi, pose):
        jp = joint_points(phi, self.robot.seg_length, root=self.robot.body_index, root_pose=pose)
        return track.project(jp[0]), track.project(jp[-1]), jp[0], jp[-1]

    def _try_move(self, state, direction: str, chooser) -> bool:
        track = state["track"]
        sign = 1.0 if direction == "f" else -1.0
        for frac in (1.0, 0.5, 0.25):
            m = state["m"] + sign * self.step * frac
            # extend only the leading end; the trailing end is already covered
            if direction == "f":
                while track.length < m + self.half_span and track.candidates("head"):
                    track.extend_head(chooser(track, "head", track.candidates("head")))
            else:
                while m - self.half_span < 0.0 and track.candidates("tail"):
                    shift = track.extend_tail(chooser(track, "tail", track.candidates("tail")))
                    m += shift
                    state["m"] += shift
            placed = self.place(track, m, state["phase"])
            if placed is not None:
                phi, pose = placed
                tail_s, head_s, _, _ = self._tips(track, phi, pose)
                state["m"] = m + track.trim(tail_s - 0.05, head_s + 0.05)
                state["phi"], state["pose"] = phi, pose
                return True
        return False

    # ---------------------------------------------------------------- records
    def _noisy(self, a):
        if self.joint_noise > 0:
            return a + self.rng.normal(0.0, self.joint_noise, np.shape(a))
        return np.array(a, float)

    def _emit(self, state, action: str, label: str):
        phi, pose = state["phi"], state["pose"]
        gp = compose(pose, gpac_frame(phi, self.robot, GPACConfig()))
        prev = state.get("prev_gpac")
        if prev is None:
            motion = np.zeros(3)
        else:
            motion = relative(prev, gp)
            if action != "0" and np.any(self.motion_noise > 0):
                motion = motion + self.rng.normal(0.0, 1.0, 3) * self.motion_noise
                motion[2] = wrap_angle(motion[2])
        rest = self._noisy(phi)
        for k, side in enumerate(("front", "back")):
            snaps = self.sweep(phi, pose, side, state["track"], state["m"], state["phase"])
            rec_snaps = self._noisy(snaps)
            rec_snaps[0] = rest
            node = len(state["nodes"])
            if "next_node" in state:          # a command-driven body hands out its nodes per move
                node = state["next_node"]
                state["next_node"] += 1
            state["nodes"].append(NodeRecord(
                node=node, sweep=side, action=action if k == 0 else "0", rest_phi=rest,
                snapshots=rec_snaps, snapshot_poses=np.zeros((len(snaps), 3)),
                motion=motion if k == 0 else np.zeros(3),
                truth_body_pose=pose.copy(), truth_gpac_pose=gp.copy(),
                extra={"rest": state["rest"], "leg": label, "motion_sigma": self.motion_noise.tolist(),
                       "joint_sigma": self.joint_noise}))
        state["prev_gpac"] = gp
        state["rest"] += 1

    # ---------------------------------------------------------------- routes
    def _run_leg(self, state, leg: Leg, max_nodes, max_moves=400) -> bool:
        """Execute a leg; True if its goal was reached."""
        for _ in range(max_moves):
            if leg.goal(state):
                return True
            if max_nodes is not None and len(state["nodes"]) >= max_nodes:
                return False
            if not self._try_move(state, leg.direction, leg.chooser):
                return leg.goal(state)
            self._emit(state, leg.direction, leg.label)
            self._mark_visited(state)
        return leg.goal(state)

    def _dead_ends(self):
        g = self.truth.graph
        return [n for n in g.nodes if g.degree(n) == 1]

    def _mark_visited(self, state):
        jp = joint_points(state["phi"], self.robot.seg_length, root=self.robot.body_index, root_pose=state["pose"])
        g = self.truth.graph
        for d in self._dead_ends():
            xy = g.nodes[d]["xy"]
            if min(np.linalg.norm(jp[0] - xy), np.linalg.norm(jp[-1] - xy)) <= self.reach:
                state["visited"].add(d)

    def _tip_arc(self, state, end):
        t, h, _, _ = self._tips(state["track"], state["phi"], state["pose"])
        return h if end == "head" else t

    def _explore_leg(self, state):
        track: Track = state["track"]
        g = self.truth.graph
        todo = [d for d in self._dead_ends() if d not in state["visited"] and d not in state["skip"]]
        if not todo:
            return None
        best = None
        for d in todo:
            dist, path = nx.multi_source_dijkstra(g, set(track.nodes), target=d,
                                                  weight=lambda u, v, e: float(np.linalg.norm(np.diff(e["points"], axis=0), axis=1).sum()))
            if best is None or dist < best[0]:
                best = (dist, d, path)
        _, d, path = best
        src = path[0]
        xy = g.nodes[d]["xy"]

        def reached(st, end):
            jp = joint_points(st["phi"], self.robot.seg_length, root=self.robot.body_index, root_pose=st["pose"])
            return np.linalg.norm((jp[-1] if end == "head" else jp[0]) - xy) <= self.reach

        if src == track.nodes[-1]:
            return d, Leg("f", toward(path), lambda st: reached(st, "head"), f"head to dead end {d}")
        if src == track.nodes[0]:
            return d, Leg("b", toward(path), lambda st: reached(st, "tail"), f"tail to dead end {d}")
        clear = self.world.pipe_width / 2.0 + 0.3
        arc_j = track.node_arc[track.nodes.index(src)]
        head_back = self._tip_arc(state, "head") - (arc_j - clear)
        tail_fwd = (arc_j + clear) - self._tip_arc(state, "tail")

        def head_clear(st):
            tr = st["track"]
            return src in tr.nodes and self._tip_arc(st, "head") <= tr.node_arc[tr.nodes.index(src)] - clear

        def tail_clear(st):
            tr = st["track"]
            return src in tr.nodes and self._tip_arc(st, "tail") >= tr.node_arc[tr.nodes.index(src)] + clear

        # room the trailing move has before the other tip meets a dead end
        deg = g.degree
        room_b = self._tip_arc(state, "tail") - 0.2 if deg(track.nodes[0]) == 1 else np.inf
        room_f = track.length - self._tip_arc(state, "head") - 0.2 if deg(track.nodes[-1]) == 1 else np.inf
        options = [(head_back, room_b, Leg("b", most_room, head_clear, f"head back past junction {src}")),
                   (tail_fwd, room_f, Leg("f", most_room, tail_clear, f"tail forward past junction {src}"))]
        feasible = [o for o in options if o[0] <= o[1]]
        pick = min(feasible, key=lambda o: o[0]) if feasible else max(options, key=lambda o: o[1] - o[0])
        return d, pick[2]

    def start_state(self, **extra) -> dict:
        """The rest posture at the start pose (its concertina phase drawn from the source's rng):
        the one-edge track under the start, extended straight ahead of the head and behind the
        tail, the body placed on it and the track trimmed to its tips."""
        w = self.world
        track, m = start_track(self.truth.graph, w.start[:2], float(w.start[2]))
        state = dict(track=track, m=m, phase=float(self.rng.uniform(0, 2 * np.pi)), nodes=[], rest=0,
                     prev_gpac=None, **extra)
        while track.length < m + self.half_span and track.candidates("head"):
            track.extend_head(straightest(track, "head", track.candidates("head")))
        while m - self.half_span < 0 and track.candidates("tail"):
            m += track.extend_tail(straightest(track, "tail", track.candidates("tail")))
        state["m"] = m
        placed = self.place(track, m, state["phase"])
        if placed is None:
            raise SyntheticError(f"{w.name}: the body does not fit in a rest posture at the start pose")
        state["phi"], state["pose"] = placed
        tail_s, head_s, _, _ = self._tips(track, *placed)
        state["m"] += track.trim(tail_s - 0.05, head_s + 0.05)
        return state

    def run(self, route: str = "explore", max_nodes: int | None = None) -> Experience:
        """Generate the experience of a route: 'explore' (every arm) or 'forward'."""
        if route not in ("explore", "forward"):
            raise SyntheticError(f"synthetic source: route must be 'explore' or 'forward', got {route!r}")
        t0 = time.perf_counter()
        w = self.world
        state = self.start_state(visited=set(), skip=set())
        self._emit(state, "0", "start")
        self._mark_visited(state)
        if route == "forward":
            self._run_leg(state, Leg("f", straightest, lambda st: False, "forward"), max_nodes)
        else:
            for _ in range(50):
                if max_nodes is not None and len(state["nodes"]) >= max_nodes:
                    break
                nxt = self._explore_leg(state)
                if nxt is None:
                    break
                d, leg = nxt
                ok = self._run_leg(state, leg, max_nodes)
                if not ok and d not in state["visited"]:
                    state["skip"].add(d)
                    log.info("%s: dead end %s given up (%s blocked)", w.name, d, leg.label)
        nodes = state["nodes"][:max_nodes] if max_nodes is not None else state["nodes"]
        meta = dict(world=w.name, start=np.asarray(w.start, float).tolist(), source="synthetic", seed=self.seed,
                    route=route, joint_noise=self.joint_noise, motion_noise=self.motion_noise.tolist(),
                    step=self.step, robot=dict(n_segments=self.robot.n_segments, seg_length=self.robot.seg_length,
                                               seg_width=self.robot.seg_width),
                    dead_ends_visited=len(state["visited"]), dead_ends=len(self._dead_ends()),
                    seconds=round(time.perf_counter() - t0, 3))
        return Experience(nodes=nodes, meta=meta)

"""The kinematic body: the synthetic source's posture, wave, sweep and clipping model
(:mod:`sim.synthetic`) driven by the brain's moves instead of a planned route.

It implements :class:`mhmap.body.Body`. One move is one concertina step of ``step`` metres
(halved, then quartered, when the body does not fit); a move that fits nowhere is ``stalled`` (a
dead end, or an arm too tight to enter) and takes no sweeps. The body lies along a *track* of the
ground-truth centreline graph (:mod:`sim.route`); the track grows at the leading end only when
the leading tip comes within reach of its last graph node, and then takes the branch the move's
*steer* asks for, seen in the direction of travel: ``left``/``right`` the arm turning most to
that side (at least 20°), ``straight`` or no such arm the straightest. Nothing else is looked up:
the body never sees a route, the arms beyond the mouth it stands at, or where it has been. A tip
standing in a junction's mouth (within half a pipe width of its node) may still take another arm.

Motion noise (σx, σy, σθ per step) and joint noise are those of the synthetic source; each
node's record carries its motion σ in ``extra['motion_sigma']`` (the body's own uncertainty).
``state()`` / ``restore()`` give the body's whole mutable state for checkpoints.
"""
from __future__ import annotations

import math

import numpy as np

from mhmap.body import Felt, Move
from mhmap.geometry.kinematics import joint_points

from .route import Track, _edge_dir, straightest
from .synthetic import SyntheticError, SyntheticSource

MIN_SIDE_TURN = math.radians(20.0)


def steer_chooser(steer: str):
    """Track chooser for a steer (see the module docstring)."""
    def choose(track: Track, end: str, cands: list):
        if steer in ("left", "right") and len(cands) > 1:
            node = track.nodes[-1] if end == "head" else track.nodes[0]
            t = track.tangent(track.length if end == "head" else 0.0) * (1 if end == "head" else -1)
            turns = {}
            for n in cands:
                v = _edge_dir(track.graph, node, n)
                turns[n] = math.atan2(t[0] * v[1] - t[1] * v[0], float(np.dot(t, v)))
            sign = 1.0 if steer == "left" else -1.0
            side = [n for n in cands if sign * turns[n] >= MIN_SIDE_TURN]
            if side:
                return max(side, key=lambda n: sign * turns[n])
        return straightest(track, end, cands)
    return choose


class KinematicBody(SyntheticSource):
    """Command-driven synthetic body (see the module docstring)."""

    def __init__(self, world, seed: int = 0, joint_noise: float = 0.0, motion_noise=(0.0, 0.0, 0.0), **kw):
        super().__init__(world, seed=seed, joint_noise=joint_noise, motion_noise=motion_noise, **kw)
        self.state_ = None

    # ------------------------------------------------------------------ Body protocol
    def meta(self) -> dict:
        w = self.world
        return dict(world=w.name, start=np.asarray(w.start, float).tolist(), source="kinematic", seed=self.seed,
                    joint_noise=self.joint_noise, motion_noise=self.motion_noise.tolist(), step=self.step,
                    robot=dict(n_segments=self.robot.n_segments, seg_length=self.robot.seg_length,
                               seg_width=self.robot.seg_width))

    def start(self) -> Felt:
        if self.state_ is not None:
            raise SyntheticError("kinematic body: already started")
        st = self.start_state(next_node=0)
        self.state_ = st
        return self._felt("ok", "0", "start")

    def move(self, move: Move) -> Felt:
        if self.state_ is None:
            raise SyntheticError("kinematic body: move before start")
        chooser = steer_chooser(move.steer)
        self._rechoose(move.direction, chooser)
        if not self._try_move(self.state_, move.direction, chooser):
            return Felt("stalled", [], np.zeros(3), self.motion_noise.copy(), info={"steer": move.steer})
        return self._felt("ok", move.direction, move.label())

    def _rechoose(self, direction: str, chooser) -> None:
        """A junction the leading tip reaches in this move (its node from half a pipe width
        behind the tip to one step ahead of it) lets the tip take the arm the steer asks for,
        even if the track was laid through it before: re-route the track there."""
        st = self.state_
        track: Track = st["track"]
        tail_s, head_s, _, _ = self._tips(track, st["phi"], st["pose"])
        mouth = 0.5 * self.world.pipe_width
        g = track.graph
        head = direction == "f"
        tip_s = head_s if head else tail_s
        lo, hi = (tip_s - mouth, tip_s + self.step) if head else (tip_s - self.step, tip_s + mouth)
        idx = [i for i, a in enumerate(track.node_arc)
               if lo <= a <= hi and 0 < i < len(track.nodes) - 1 and g.degree(track.nodes[i]) >= 3]
        if not idx:
            return
        i = idx[0] if head else idx[-1]            # the first junction in the direction of travel
        keep = track.nodes[:i + 1] if head else track.nodes[i:]
        cands = [n for n in g.neighbors(track.nodes[i]) if n not in keep]
        alt = Track(g, keep)
        pick = chooser(alt, "head" if head else "tail", cands)
        if pick == track.nodes[i + 1 if head else i - 1]:
            return
        if head:
            alt.extend_head(pick)
        else:
            st["m"] += alt.extend_tail(pick) - track.node_arc[i]
        st["track"] = alt

    def _felt(self, status: str, action: str, label: str) -> Felt:
        st = self.state_
        st["nodes"] = []
        self._emit(st, action, label)
        for rec in st["nodes"]:
            rec.extra["motion_sigma"] = self.motion_noise.tolist()
        return Felt(status, list(st["nodes"]), st["nodes"][0].motion.copy(), self.motion_noise.copy())

    # ------------------------------------------------------------------ harness (truth)
    def true_points(self) -> np.ndarray:
        """True joint points (N+1, 2), tail first — harness only, never given to the brain."""
        st = self.state_
        return joint_points(st["phi"], self.robot.seg_length, root=self.robot.body_index, root_pose=st["pose"])

    def true_tips(self) -> tuple[np.ndarray, np.ndarray]:
        """True (tail, head) tip positions — harness only."""
        jp = self.true_points()
        return jp[0].copy(), jp[-1].copy()

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> dict:
        st = self.state_
        return {"track_nodes": list(st["track"].nodes), "m": st["m"], "phase": st["phase"], "rest": st["rest"],
                "prev_gpac": None if st["prev_gpac"] is None else np.asarray(st["prev_gpac"]).copy(),
                "next_node": st["next_node"], "phi": np.asarray(st["phi"]).copy(),
                "pose": np.asarray(st["pose"]).copy(), "rng": self.rng.bit_generator.state}

    def restore(self, s: dict) -> None:
        self.state_ = dict(track=Track(self.truth.graph, s["track_nodes"]), m=s["m"], phase=s["phase"], nodes=[],
                           rest=s["rest"], prev_gpac=s["prev_gpac"], next_node=s["next_node"],
                           phi=np.asarray(s["phi"]), pose=np.asarray(s["pose"]))
        self.rng.bit_generator.state = s["rng"]

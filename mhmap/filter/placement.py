"""Where a map hypothesis places a node (Algorithm 11 and 8.10, as the junction mapper) and how
its particles follow: a mixin of :class:`mhmap.filter.mapper.ParticleFilterMapper`."""
from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ..geometry.poses import compose, inverse
from ..mapping.localize import contained_fit, motion_fit
from ..mapping.skeleton import SkeletonError

if TYPE_CHECKING:
    from .mapper import Hypothesis


def blend_pose(pred, fit, gain: float) -> np.ndarray:
    """``pred`` + ``gain`` (``fit`` − ``pred``), the heading difference wrapped; ``fit`` itself
    at gain 1 (LocalizeConfig.fit_sigma_theta)."""
    fit = np.asarray(fit, float)
    if gain == 1.0:
        return fit
    pred = np.asarray(pred, float)
    d = fit - pred
    d[2] = math.atan2(math.sin(d[2]), math.cos(d[2]))
    return pred + gain * d


class NodePlacement:
    """Node placement of :class:`~mhmap.filter.mapper.ParticleFilterMapper`."""

    def _refine(self, h: Hypothesis, x, pred, ng, idx, rec, fit: bool = True) -> np.ndarray:
        """MOTIONONSKELETONS (Algorithm 11) per hypothesis, as the junction mapper's step 2: one
        ICP of the node's curve on every splice of ``h`` from ``pred`` (the hypothesis' previous
        node pose ⊕ the motion estimate) with the 8.6 motion prior, extensions allowed, gated by
        the motion gate; the accepted fit (else ``pred``) — weighed against ``pred`` by the node's
        fit gain (:func:`blend_pose`, :func:`mhmap.mapping.motion_noise.fit_gain`), whether it
        extends the map or lies inside it — becomes the node pose and the
        hypothesis' particles move rigidly with it from their best pose ``x`` (their spread is
        kept). Contained fits taken whole were measured worse (explore_table.md, session 24):
        the curve cut of :func:`~mhmap.mapping.node_geometry.centred_in_hull` makes a front
        node's curve stop short of the map's tip, so its fit counts as contained, and a whole
        fit there carries its along-pipe slip into the map. An in-place node (``fit`` False)
        takes ``pred`` — the previous node's pose, as the junction mapper — so resampling
        between the two sweeps does not move the rest posture."""
        b = None
        if fit:
            try:
                b = motion_fit(ng.curve, pred, h.splice_arrays, self.cfg, self._node_lp)
            except SkeletonError:
                pass
        new = np.asarray(pred if b is None else b.pose, float)
        if b is None and fit:
            h.last_unfitted = ng.node
        if b is not None:
            new = blend_pose(pred, new, getattr(self, "_fit_gain", 1.0))
        self._move_particles(idx, x, new)
        rec.setdefault("refined", []).append({"hyp": h.id, "fit": b is not None,
                                              "shift": round(float(np.hypot(*(new[:2] - x[:2]))), 4),
                                              "dtheta": round(float(new[2] - x[2]), 4)})
        return new

    def _move_particles(self, idx, x, new) -> np.ndarray:
        """Moves particles ``idx`` rigidly by the world-frame correction taking ``x`` to ``new``;
        returns that correction."""
        shift = compose(new, inverse(x))
        for i in idx:
            self.particles[i] = replace(self.particles[i], pose=compose(shift, self.particles[i].pose))
        return shift

    def _relocalize(self, h: Hypothesis, k: int, x, ng, idx, rec, partner: int | None = None) -> int | None:
        """8.10 for a node contained in hypothesis ``h``'s map (as the junction mapper): ICP from
        spaced initial poses on the neighbourhood's splices with the 8.6 motion prior about the
        node pose ``x``; the best accepted fit, weighed against ``x`` by the node's fit gain
        (:func:`blend_pose`, :func:`mhmap.mapping.motion_noise.fit_gain`: with exact odometry the
        node stays where it is), becomes the node pose and the hypothesis' particles move
        rigidly with it (their spread is kept). Along a straight pipe the pose
        particles and the motion estimate drift together; the spaced starts find the fit the
        local ICP cannot reach. ``partner`` (the moving node of the same rest posture, whose own
        motion fit was refused) is moved by the same correction; returns its skeleton id, to be
        regenerated, or None. Moving the partner whatever its fit was measured worse (generated
        tuning set 29 -> 25 of 60; session 29, experiments/results/generalize.md), as in
        sessions 8 and 9 (map_accuracy.md)."""
        try:
            b = contained_fit(ng.curve, x, h.splice_arrays, self.cfg, self._node_lp)
        except SkeletonError:
            return None
        if b is None:
            return None
        new = blend_pose(x, b.pose, getattr(self, "_fit_gain", 1.0))   # weighed as a fit that extends
        h.map.set_node_pose(k, new)
        shift = self._move_particles(idx, x, new)
        moved = None
        if partner is not None and partner in h.map.owner:
            h.map.set_node_pose(partner, compose(shift, h.map.node_pose(partner)))
            moved = h.map.owner[partner][0]
        rec.setdefault("relocalized", []).append({"hyp": h.id, "shift": round(float(np.hypot(*(b.pose[:2] - x[:2]))), 4),
                                                  "dtheta": round(float(b.pose[2] - x[2]), 4)})
        return moved

    def _node_pose(self, idx, w) -> np.ndarray:
        """The weighted mean of a hypothesis' particles (circular mean of θ): where it adds the
        first node, and the start of its motion fit (the most probable particle alone was
        measured worse and deleted: T_side s0, ATE 0.89 m against 0.11 m)."""
        P = np.array([self.particles[i].pose for i in idx])
        ww = w[idx] / w[idx].sum()
        th = math.atan2(float(ww @ np.sin(P[:, 2])), float(ww @ np.cos(P[:, 2])))
        return np.array([float(ww @ P[:, 0]), float(ww @ P[:, 1]), th])

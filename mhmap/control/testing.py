"""Tiny kinematic stand-ins for a probe, for the gait's unit tests (no physics).

``FakeProbe``: angles move towards their targets at a clamped rate and no joint bends beyond
``wall`` rad (a stand-in for the pipe walls). The subclasses hold joints the way walls and
obstacles do: a front that cannot move, a front blocked part-way through Front-Extend, joints
held at fixed angles (a corner the body lies round).
"""
from __future__ import annotations

import numpy as np


class FakeProbe:
    def __init__(self, n=39, rate=0.02, wall=0.5):
        self.n_joints = n
        self.phi = np.zeros(n)
        self.alpha = np.zeros(n)
        self.torque = np.zeros(n)
        self.rate, self.wall = rate, wall

    def read_angles(self):
        return self.phi.copy()

    def set_targets(self, alpha, max_torque=None):
        assert np.all(np.isfinite(alpha))
        self.alpha = np.asarray(alpha, float).copy()
        if max_torque is not None:
            self.torque = np.asarray(max_torque, float).copy()

    def step(self, n=1):
        for _ in range(n):
            self.phi += np.clip(self.alpha - self.phi, -self.rate, self.rate)
            self.phi = np.clip(self.phi, -self.wall, self.wall)


class StuckFrontProbe(FakeProbe):
    """Joints from ``stuck_from`` up to the head cannot move: a tip held by an obstacle."""

    def __init__(self, stuck_from=30, **kw):
        super().__init__(**kw)
        self.stuck_from = stuck_from

    def step(self, n=1):
        frozen = self.phi[self.stuck_from:].copy()
        super().step(n)
        self.phi[self.stuck_from:] = frozen


class HeldJointsProbe(FakeProbe):
    """Joints the walls hold at fixed angles ({joint: angle}; a corner the body lies round)."""

    def __init__(self, held: dict, **k):
        super().__init__(**k)
        self.held = dict(held)
        for j, a in self.held.items():
            self.phi[j] = a

    def step(self, n=1):
        super().step(n)
        for j, a in self.held.items():
            self.phi[j] = a


class BlockingProbe(FakeProbe):
    """The front half stops moving ``after`` ticks into Front-Extend (a tip obstruction) and is
    released when the stage ends (see ``block_front_extend``); joints ``corner`` are held at
    ``angle`` each (a body round a corner), if given."""

    def __init__(self, *a, corner=(), angle=0.0, **k):
        super().__init__(*a, **k)
        self.ticks, self.block_at, self.blocked = 0, None, False
        self.corner, self.angle = np.asarray(corner, int), angle
        self.phi[self.corner] = angle

    def step(self, n=1):
        for _ in range(n):
            self.ticks += 1
            if self.block_at is not None and self.ticks >= self.block_at:
                self.blocked = True
            keep = self.phi.copy()
            super().step(1)
            if self.blocked:
                self.phi[self.n_joints // 2:] = keep[self.n_joints // 2:]
            self.phi[self.corner] = self.angle


def block_front_extend(probe: BlockingProbe, driver, after: int) -> None:
    """Block ``probe``'s front ``after`` ticks into the next step's Front-Extend (once)."""
    def cb(name, status):
        if name == "rest" and probe.block_at is None:
            probe.block_at = probe.ticks + after
        elif name == "front_extend":
            probe.blocked, probe.block_at = False, 10 ** 9     # released; not blocked again
    driver.stage_listeners.append(cb)


def gait_with(**sections):
    """A GaitConfig with some fields of some sections changed: ``gait_with(extend=dict(lead=4))``."""
    from dataclasses import replace

    from ..config.gait import GaitConfig
    g = GaitConfig()
    return replace(g, **{s: replace(getattr(g, s), **kw) for s, kw in sections.items()})

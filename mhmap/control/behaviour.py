"""Behaviour architecture (section 5.6), smooth motion (5.7), merges (5.8), compliance (5.9).

A behaviour is time-driven: ``step(phi)`` is called once per 10 ms tick with the actual joint
angles and returns an ``Output``: target angles α̂ (NaN = NULL, "keep the previous command"),
maximum torques m̂ (NaN = NULL) and control bits c (1 = this behaviour is moving the joint,
0 = untouched since the behaviour was instantiated). ``done`` says the behaviour has finished;
``status`` carries the result of composite behaviours ("ok", "stalled", "anchor_failed", ...).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Generator, Sequence

import numpy as np


@dataclass
class Output:
    alpha: np.ndarray      # (n,) target angles, NaN = NULL
    torque: np.ndarray     # (n,) max torques, NaN = NULL
    bits: np.ndarray       # (n,) bool control bits

    @classmethod
    def null(cls, n: int) -> "Output":
        return cls(np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, bool))

    @classmethod
    def of(cls, alpha, torque=None, bits=None) -> "Output":
        alpha = np.asarray(alpha, float).copy()
        n = alpha.size
        t = np.full(n, np.nan) if torque is None else np.broadcast_to(np.asarray(torque, float), (n,)).copy()
        b = np.zeros(n, bool) if bits is None else np.broadcast_to(np.asarray(bits, bool), (n,)).copy()
        return cls(alpha, t, b)

    def copy(self) -> "Output":
        return Output(self.alpha.copy(), self.torque.copy(), self.bits.copy())


class Behaviour:
    """Base class: subclasses implement ``step``."""
    done: bool = False
    status: str = "running"

    def step(self, phi: np.ndarray) -> Output:  # pragma: no cover - interface
        raise NotImplementedError


# ---------------------------------------------------------------- merges (section 5.8)

def precedence_merge(outputs: Sequence[Output]) -> Output:
    """Per joint, the first non-NULL α (and m) in the children's order; bits from the behaviour
    that supplied α (section 5.8, precedence merging)."""
    n = outputs[0].alpha.size
    res = Output.null(n)
    for o in outputs:
        take = np.isnan(res.alpha) & ~np.isnan(o.alpha)
        res.alpha[take] = o.alpha[take]
        res.bits[take] = o.bits[take]
        tt = np.isnan(res.torque) & ~np.isnan(o.torque)
        res.torque[tt] = o.torque[tt]
    return res


def splice_merge(a: Output, b: Output, joint: int, a_low: bool = True) -> Output:
    """Splice at joint j_s (Figure 5.10): behaviour ``a`` owns the joints on one side (below j_s
    when ``a_low``), ``b`` the other, and the splice joint gets α_s = α_a + α_b so that both
    behaviours keep their positional assumptions."""
    n = a.alpha.size
    if not 0 <= joint < n:
        raise ValueError(f"splice joint {joint} outside 0..{n - 1}")
    idx = np.arange(n)
    lo, hi = (a, b) if a_low else (b, a)
    res = Output.null(n)
    for src, m in ((lo, idx < joint), (hi, idx > joint)):
        res.alpha[m] = src.alpha[m]
        res.torque[m] = src.torque[m]
        res.bits[m] = src.bits[m]
    aa = 0.0 if np.isnan(a.alpha[joint]) else a.alpha[joint]
    bb = 0.0 if np.isnan(b.alpha[joint]) else b.alpha[joint]
    res.alpha[joint] = aa + bb
    res.torque[joint] = np.nanmax([a.torque[joint], b.torque[joint]]) if not (np.isnan(a.torque[joint]) and np.isnan(b.torque[joint])) else np.nan
    res.bits[joint] = a.bits[joint] | b.bits[joint]
    return res


def convergence_weights(index_from_front: np.ndarray, c: float) -> np.ndarray:
    """w_i = 1/(1 + exp(i − c)) of eq. 5.6 (i counted from the front tip)."""
    z = np.clip(np.asarray(index_from_front, float) - c, -50.0, 50.0)
    return 1.0 / (1.0 + np.exp(z))


def convergence_merge(alpha_a: np.ndarray, alpha_b: np.ndarray, index_from_front: np.ndarray, c: float) -> np.ndarray:
    """Eq. 5.6: α_i = α_a + (α_b − α_a)/(1 + exp(i − c)); c → +∞ gives B, c → −∞ gives A.
    NULL (NaN) in B keeps A."""
    a = np.asarray(alpha_a, float)
    b = np.where(np.isnan(alpha_b), a, alpha_b)
    return a + (b - a) * convergence_weights(index_from_front, c)


def compliance_merge(out: Output, joints, torque: float) -> Output:
    """Make a group of joints compliant (low torque, 0 = unactuated) to isolate two behaviours
    mechanically (Figure 5.12, section 5.9)."""
    res = out.copy()
    res.torque[np.asarray(joints, int)] = torque
    return res


# ---------------------------------------------------------------- primitives (5.7, 5.11.1)

class HoldPosition(Behaviour):
    """Outputs the same posture indefinitely (bits 0: nothing is being moved)."""

    def __init__(self, posture, torque=None):
        self.out = Output.of(posture, torque)

    def step(self, phi=None) -> Output:
        return self.out.copy()


class HoldTransition(Behaviour):
    """Linear interpolation from S to T over ``steps`` ticks, g_jr = s_j + (t_j − s_j)·r/steps
    (section 5.7; 100 steps by default). NULL t_j keeps s_j. ``done`` once r = steps; it then
    holds T. Bits are 1 on joints whose target differs from the start."""

    def __init__(self, start, target, steps: int = 100, torque=None):
        self.torque = torque
        self.reset(start, target, steps)

    def reset(self, start, target, steps: int | None = None):
        s = np.asarray(start, float).copy()
        t = np.asarray(target, float).copy()
        if s.shape != t.shape:
            raise ValueError(f"HoldTransition: start {s.shape} and target {t.shape} differ in shape")
        if np.any(np.isnan(s)):
            raise ValueError("HoldTransition: the start posture must be complete (no NULL)")
        t = np.where(np.isnan(t), s, t)
        self.s, self.t = s, t
        if steps is not None:
            self.steps = max(1, int(steps))
        self.r = 0
        self.done = False
        self.moving = np.abs(t - s) > 1e-9
        return self

    def retarget(self, target, steps: int | None = None):
        """Start a new transition from the current output towards ``target``."""
        return self.reset(self.current(), target, steps)

    def current(self) -> np.ndarray:
        return self.s + (self.t - self.s) * (self.r / self.steps)

    def step(self, phi=None) -> Output:
        if self.r < self.steps:
            self.r += 1
        self.done = self.r >= self.steps
        return Output.of(self.current(), self.torque, self.moving)


class HoldSlideTransition(Behaviour):
    """Sliding convergence merge (section 5.8/5.11.1): c runs from ``c_from`` to ``c_to``; for
    each value a transition of ``steps`` ticks moves from the previous merged posture to
    convergence_merge(A, B, i, c)."""

    def __init__(self, posture_a, posture_b, index_from_front, c_from=8, c_to=20, steps: int = 40,
                 torque=None, c_step: float = 1.0):
        self.a = np.asarray(posture_a, float)
        self.b = np.asarray(posture_b, float)
        self.i = np.asarray(index_from_front, float)
        self.c = float(c_from)
        self.c_to = float(c_to)
        self.c_step = c_step
        self.steps = steps
        self.torque = torque
        self.trans = HoldTransition(self.a, convergence_merge(self.a, self.b, self.i, self.c), steps, torque)
        self.moving = np.abs(convergence_merge(self.a, self.b, self.i, self.c_to) - self.a) > 1e-6

    def step(self, phi=None) -> Output:
        out = self.trans.step()
        if self.trans.done and not self.done:
            if self.c >= self.c_to:
                self.done = True
            else:
                self.c = min(self.c + self.c_step, self.c_to)
                self.trans.retarget(convergence_merge(self.a, self.b, self.i, self.c))
        out.bits = self.moving.copy()
        return out


class GenBehaviour(Behaviour):
    """A composite behaviour written as a generator that yields one ``Output`` per tick; the
    latest joint angles are in ``self.phi``. Returning from the generator ends the behaviour
    (its return value, if a string, is the status)."""

    def __init__(self):
        self.phi = None
        self._gen: Generator | None = None
        self._last: Output | None = None

    def run(self) -> Generator[Output, None, str | None]:  # pragma: no cover - interface
        raise NotImplementedError
        yield

    def step(self, phi) -> Output:
        self.phi = np.asarray(phi, float)
        if self._gen is None:
            self._gen = self.run()
        if self.done:
            return self._last.copy()
        try:
            self._last = next(self._gen)
        except StopIteration as stop:
            self.done = True
            self.status = stop.value or "ok"
            if self._last is None:
                self._last = Output.of(self.phi)
        return self._last.copy()


def drive(child: Behaviour, gen_self: GenBehaviour, max_ticks: int, merge: Callable[[Output], Output] | None = None):
    """Generator helper: step ``child`` every tick until done or ``max_ticks``; yields the child's
    (optionally post-processed) output. Returns True when the child finished in time."""
    for _ in range(max_ticks):
        out = child.step(gen_self.phi)
        yield merge(out) if merge else out
        if child.done:
            return True
    return False

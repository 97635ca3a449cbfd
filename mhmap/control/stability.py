"""Stability assurance (section 5.10): sliding-window joint variances (eqs. 5.7/5.8).

Each tick the joint angles are pushed into a window of the last K samples; a joint is stable
when its window variance has stayed below S_v for at least S_t. Local stability of a segment
looks only at the joints in its neighbourhood; prescriptive stability is the behaviour's
control bits being 0 (section 4.2).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..config import StabilityConfig


@numba.njit(cache=True)
def window_variance(buf: np.ndarray, k: int) -> np.ndarray:
    """Population variance of the first ``k`` rows of ``buf`` per column (eq. 5.8), summed row
    by row as numpy's ``buf[:k].var(axis=0)`` does, so the same bits (its reference; test)."""
    n = buf.shape[1]
    out = np.empty(n)
    for j in range(n):
        s = 0.0
        for i in range(k):
            s += buf[i, j]
        m = s / k
        q = 0.0
        for i in range(k):
            d = buf[i, j] - m
            q += d * d
        out[j] = q / k
    return out


class StabilityMonitor:
    def __init__(self, n_joints: int, cfg: StabilityConfig = StabilityConfig(), tick: float = 0.01):
        if cfg.window < 2:
            raise ValueError(f"stability window must hold at least 2 samples, got {cfg.window}")
        self.n = n_joints
        self.cfg = cfg
        self.K = cfg.window
        self.hold_ticks = max(1, int(math.ceil(cfg.hold_time / tick - 1e-9)))
        self.buf = np.zeros((self.K, n_joints))
        self.count = 0
        self.stable_for = np.zeros(n_joints, int)   # consecutive ticks below S_v

    def reset(self):
        self.count = 0
        self.stable_for[:] = 0

    def prime(self, phi) -> None:
        """Fill the window with a posture known to be at rest (the start posture)."""
        self.buf[:] = np.asarray(phi, float)
        self.count = self.K
        self.stable_for[:] = self.hold_ticks

    def update(self, phi) -> None:
        phi = np.asarray(phi, float)
        self.buf[self.count % self.K] = phi
        self.count += 1
        if self.count >= self.K:
            below = self.variance() < self.cfg.var_threshold
            self.stable_for = np.where(below, self.stable_for + 1, 0)

    def mean(self) -> np.ndarray:
        k = min(self.count, self.K)
        return self.buf[:k].mean(axis=0) if k else np.zeros(self.n)

    def variance(self) -> np.ndarray:
        """σ² of eq. 5.8 over the window (population variance); zeros before any sample."""
        k = min(self.count, self.K)
        return window_variance(self.buf, k) if k else np.zeros(self.n)

    def joint_stable(self) -> np.ndarray:
        """Per joint: variance below S_v for at least S_t."""
        return self.stable_for >= self.hold_ticks

    def all_stable(self, joints=None) -> bool:
        js = self.joint_stable()
        return bool(np.all(js if joints is None else js[np.asarray(joints, int)]))

    def segment_local_stable(self, radius: int = 1) -> np.ndarray:
        """Per segment i (N = n_joints + 1): all joints within ``radius`` of its two joints
        (i−1 and i) are stable (local stability). Counted with one cumulative sum of the
        unstable joints (called every control tick; :func:`segment_local_stable_ref` is the
        segment-by-segment loop it replaces)."""
        return _windows_all(self.joint_stable(), radius)


_WINDOWS: dict = {}


def _windows_all(js: np.ndarray, radius: int) -> np.ndarray:
    """out[i] = all(js[max(0, i−1−r) : min(n−1, i+r) + 1]) for i in 0..n (n = len(js)): the
    unstable joints counted between the window's ends of one cumulative sum."""
    n = len(js)
    ends = _WINDOWS.get((n, radius))
    if ends is None:
        i = np.arange(n + 1)
        lo = np.maximum(0, i - 1 - radius)
        hi = np.maximum(np.minimum(n - 1, i + radius) + 1, lo)       # an empty window: hi == lo
        ends = _WINDOWS[(n, radius)] = (lo, hi)
    bad = np.zeros(n + 1, np.int64)
    np.cumsum(~np.asarray(js, bool), out=bad[1:])
    return bad[ends[1]] == bad[ends[0]]


def segment_local_stable_ref(js, radius: int = 1) -> np.ndarray:
    """The reference of :meth:`StabilityMonitor.segment_local_stable`: per segment, the joints
    of its neighbourhood checked one slice at a time."""
    js = np.asarray(js, bool)
    n = len(js)
    out = np.zeros(n + 1, bool)
    for i in range(n + 1):
        lo = max(0, i - 1 - radius)
        hi = min(n - 1, i + radius)
        out[i] = bool(np.all(js[lo:hi + 1]))
    return out


def segment_prescriptive_stable(bits) -> np.ndarray:
    """Per segment: the control bits of both attached joints are 0 (prescriptive stability)."""
    bits = np.asarray(bits, bool)
    n_seg = bits.size + 1
    out = np.ones(n_seg, bool)
    out[:-1] &= ~bits
    out[1:] &= ~bits
    return out

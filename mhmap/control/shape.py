"""The body's shape read from joint angles alone (section 5.9: the walls guide the body).

Bends and corners the walls gave the body, how far the front turns, the shape a following
Front-Extend goes to, and the rear tip's distance to a joint. No stage state, no probe.
"""
from __future__ import annotations

import numpy as np

from ..geometry.kinematics import joint_points
from ..geometry.runs import true_runs
from .side import Side


def follow_target(shape, side: Side, shift: int, upto: int, skip: int = 0) -> np.ndarray:
    """Shape-following Front-Extend target (5.9: the walls guide the body): the bend the walls
    gave the front (``shape``, absolute joint indices) moved ``shift`` joints towards the rear,
    because the extension carries the body that far along a bend that stays put in the world;
    the ``shift`` joints nearest the tip extend straight (on into the new pipe) and joints
    more than ``upto`` from the tip are not used, nor the ``skip`` nearest the tip (the curl
    of an accepted retry is a command, not a shape the walls gave)."""
    shape = np.asarray(shape, float)
    ifr = side.index_from_front
    by_t = np.zeros(side.n)
    by_t[ifr] = shape
    out_t = np.zeros(side.n)
    hi = min(side.n, int(upto) + 1)
    src = np.arange(hi) - int(shift)
    ok = src >= int(skip)
    out_t[:hi][ok] = by_t[src[ok]]
    return out_t[ifr]


def bend_joints(phi, window: int, min_turn: float) -> np.ndarray:
    """Joints lying in a bend of the body (5.9: the shape the walls give it), from joint angles
    only: joint j is in a bend when the mean heading of the ``window`` segments ahead of it
    differs from that of the ``window`` segments behind it by at least ``min_turn`` rad. Anchor
    waves of about one period per window average out; a corner does not. Bool per joint."""
    phi = np.asarray(phi, float)
    n = phi.size
    w = int(window)
    if w < 1:
        raise ValueError(f"bend_joints: window must be >= 1 segment, got {window}")
    h = np.concatenate([[0.0], np.cumsum(phi)])          # segment headings, segment 0 = 0
    c = np.concatenate([[0.0], np.cumsum(h)])           # prefix sums of the headings
    out = np.zeros(n, bool)
    for j in range(n):                                    # joint j between segments j and j+1
        lo, hi = max(0, j + 1 - w), min(n + 1, j + 1 + w)
        behind = (c[j + 1] - c[lo]) / (j + 1 - lo)
        ahead = (c[hi] - c[j + 1]) / (hi - j - 1)
        out[j] = abs(ahead - behind) >= float(min_turn)
    return out


def corner_runs(flags, side: Side, min_len: int = 3) -> np.ndarray:
    """The ``bend_joints`` flags (absolute joint index) kept only in runs of at least ``min_len``
    neighbouring joints: a corner flags a run, an anchor wave's crest 1-2 joints."""
    f = np.asarray(flags, bool)
    order = side.joints(0, side.n - 1)
    out = np.zeros(f.size, bool)
    for t, e in true_runs(f[order]):
        if e - t >= min_len:
            out[t:e] = True
    res = np.zeros_like(f)
    res[order] = out
    return res


def corner_centre(phi, side: Side, window: int, min_turn: float, lo: int, hi: int,
                  centred: bool = False) -> float | None:
    """Where the body lies round a corner, from joint angles only (5.9): the centre (joints from
    the front tip, mean of the run's ends) of the first run (>= 3 joints) of ``bend_joints`` that
    starts at or beyond ``lo`` joints from the tip (``centred``: whose centre is at or beyond
    ``lo``, so a corner reaching into the front anchor counts), when that centre is at most
    ``hi``; otherwise None."""
    if lo < 0 or hi < lo:
        raise ValueError(f"corner_centre: need 0 <= lo <= hi, got lo={lo}, hi={hi}")
    # runs of >= 3 flagged joints (corner_runs), ordered from the tip; a run that began before
    # lo (the head's curl) is skipped unless ``centred`` and its centre lies at or beyond lo
    b = corner_runs(bend_joints(phi, window, min_turn), side)[side.joints(0, side.n - 1)]
    for t, stop in true_runs(b):
        c = 0.5 * (t + stop - 1)
        if (c if centred else t) >= lo:
            return c if c <= hi else None
    return None


def back_corner_joints(phi, side: Side, merge: int, window: int, min_turn: float) -> np.ndarray:
    """The back-half joints lying in a corner (``corner_runs`` of ``bend_joints``, 5.9), for the
    back anchor to keep (``AnchoringConfig.back_corner_turn``): from merge + 2 joints from the tip
    (not the merge's neighbours) to the last half window before the rear tip (too few segments
    behind to judge). Bool per joint (absolute index)."""
    if not 0 <= merge < side.n:
        raise ValueError(f"back_corner_joints: merge joint {merge} outside 0..{side.n - 1}")
    c = corner_runs(bend_joints(phi, window, min_turn), side)
    ifr = side.index_from_front
    return c & (ifr >= merge + 2) & (ifr <= side.n - 1 - window // 2)


def front_turn(phi, side: Side, upto: int) -> float:
    """|Σ φ| over the joints 0..``upto`` from the front tip: how far the front turns (rad)
    between joint ``upto`` and the tip, from joint angles only (5.9: the walls deflect the
    compliant head; a head pushed straight into an end wall stays straight and only buckles,
    the buckle's alternating angles cancelling in the sum)."""
    phi = np.asarray(phi, float)
    if phi.shape != (side.n,):
        raise ValueError(f"front_turn: {phi.shape[0] if phi.ndim else 0} joint angles for a {side.n}-joint side")
    k = max(0, min(side.n - 1, int(upto)))
    return float(abs(np.sum(phi[side.joints(0, k)])))


def rear_to_front(phi, side: Side, merge: int, seg_length: float) -> float:
    """Distance [m] from the rear tip to joint ``merge`` (from the front tip), from the joint
    angles alone: a tail catch-up that pulled the tail forward behind a fixed front anchor
    shortens it."""
    phi = np.asarray(phi, float)
    if phi.shape != (side.n,):
        raise ValueError(f"rear_to_front: {phi.shape[0] if phi.ndim else 0} joint angles for a {side.n}-joint side")
    if not 0 <= int(merge) < side.n:
        raise ValueError(f"rear_to_front: merge joint {merge} outside 0..{side.n - 1}")
    pts = joint_points(phi, seg_length, root=0)          # N + 1 points: tail tip, joints, head tip
    j = side.joint(int(merge))
    rear = pts[0] if side.forward else pts[-1]
    return float(np.linalg.norm(pts[j + 1] - rear))

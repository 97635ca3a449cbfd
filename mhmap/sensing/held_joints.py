"""Joints held at their rest angle during a sweep, read once (issue 15: sensing under joint noise).

A sweep moves few joints at a time (section 5.13): the anchored half lies still in its rest
posture, and the Curl/PokeWalls sequence turns only the tip joints while the rest of the swept
half holds its rest angles. Every snapshot reads every joint, each reading with the encoder's own
noise σ, and the posture image is the union of all snapshots, so that noise reaches the hull and
the spatial curve once per snapshot: at σ = 0.01 rad the curve of a node tilts by 0.018 rad (sd,
against 0.002 without noise) and its end fifths stray 3–5 × further from the pipe's middle
(experiments/results/noise.md).

Decision (not in the text; measured in generalize.md, session 19): a reading within ``k``·σ of
the joint's rest reading is taken as the joint still holding its rest angle. The held readings of
a joint, the rest reading among them, become their mean — the mean is refined twice (the
readings within ``k``·σ of it) so that the rest reading's own noise does not choose them. A joint
truly turned by less than ``k``·σ is moved by at most that much, the size of the noise itself.
σ comes with the record (``NodeRecord.extra["joint_sigma"]``: the encoder's σ, as the motion's
own σ in ``extra["motion_sigma"]``); a record without one, or σ = 0, is left exactly as it is.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .posture_image import SensingError

HOLD_K = 4.0          # readings within HOLD_K·σ of the rest angle are held
REFINE = 2            # refinements of the held mean


def joint_sigma(record) -> float:
    """The encoder σ [rad] a node record carries in ``extra['joint_sigma']`` (0 without one)."""
    extra = getattr(record, "extra", None) or {}
    s = extra.get("joint_sigma", 0.0) if isinstance(extra, dict) else 0.0
    try:
        s = float(s)
    except (TypeError, ValueError):
        s = math.nan
    if not (math.isfinite(s) and s >= 0.0):
        raise SensingError(f"node {getattr(record, 'node', '?')}: extra['joint_sigma'] must be a finite σ >= 0 [rad], "
                           f"got {extra.get('joint_sigma')!r}")
    return s


def held_means(snapshots, rest, sigma: float, k: float = HOLD_K) -> tuple[np.ndarray, np.ndarray]:
    """(snapshots, rest) with every joint's held readings — those within ``k``·``sigma`` of its
    held mean, which starts at the rest reading — replaced by that mean. ``snapshots`` (S, J),
    ``rest`` (J,); new arrays, the inputs are not changed."""
    s = np.array(snapshots, float)
    r = np.array(rest, float).reshape(-1)
    if s.ndim != 2 or s.shape[1] != r.size:
        raise SensingError(f"snapshots must have shape (S, {r.size}) for a rest posture of {r.size} joints, "
                           f"got {s.shape}")
    if not sigma > 0.0 or len(s) == 0:
        return s, r
    tau = k * sigma
    readings = np.vstack([r, s])                      # the rest reading counts as one of them
    m = r.copy()
    for _ in range(REFINE + 1):
        held = np.abs(readings - m) <= tau
        n = held.sum(axis=0)
        m = np.where(n > 0, np.where(held, readings, 0.0).sum(axis=0) / np.maximum(n, 1), m)
    held = np.abs(readings - m) <= tau
    out = np.where(held, m, readings)
    return out[1:], out[0]


def with_held_means(record):
    """``record`` with :func:`held_means` applied to its snapshots and rest posture at the σ it
    carries; the record itself when it carries none (σ = 0)."""
    sigma = joint_sigma(record)
    if sigma == 0.0:
        return record
    snaps, rest = held_means(record.snapshots, record.rest_phi, sigma)
    return dataclasses.replace(record, snapshots=snaps, rest_phi=rest)

"""``mhmap bench sim``: speed of the Bullet body (``sim.bullet_probe``).

The 40-segment snake lies in a straight 0.4 m pipe and is commanded the sinusoidal anchor
posture of eq. 5.1 (α_j = A sin(2πj/10), A = 0.7) that presses both walls just beyond the contact
threshold of Algorithm 5 (max joint error ≈ 0.35 rad > 0.3). After an untimed settling second the
held posture is stepped for ``args.seconds`` simulated seconds; the same posture in free space
(walls 1.5 m away, no contacts) is the baseline. Printed per case: ticks per wall second, real-time
factor (simulated seconds per wall second), contact points, max joint error; then the ratio of
pipe to free space. Without ``--quick`` the capsule-segment and sequential-impulse variants are
measured too.
"""
from __future__ import annotations

import time

import numpy as np

from ..bullet_probe import BulletProbe

AMPLITUDE = 0.7
PERIOD = 10


def _worlds():
    from ..worlds.builder import straight_pipe
    return straight_pipe(16.0, 0.4, name="bench_pipe_0.4"), straight_pipe(16.0, 3.0, name="bench_free")


def measure(world, seconds: float, settle: float = 1.0, **probe_kw) -> dict:
    alpha = AMPLITUDE * np.sin(2 * np.pi * np.arange(39) / PERIOD)
    with BulletProbe(world, **probe_kw) as p:
        p.set_targets(alpha)
        ticks_settle = int(round(settle / p.dt))
        t0 = time.perf_counter()
        p.step(ticks_settle)
        t_settle = time.perf_counter() - t0
        n = max(1, int(round(seconds / p.dt)))
        t0 = time.perf_counter()
        p.step(n)
        wall = time.perf_counter() - t0
        err = float(np.abs(p.read_angles() - alpha).max())
        return dict(ticks=n, wall=wall, ticks_per_s=n / wall, rtf=n * p.dt / wall,
                    settle_rtf=ticks_settle * p.dt / t_settle, contacts=p.contact_count(), max_err=err)


def _line(name: str, r: dict) -> str:
    return (f"{name:<34s} {r['ticks_per_s']:8.0f} ticks/s   real-time x{r['rtf']:6.1f}   "
            f"(settling x{r['settle_rtf']:5.1f})   contacts {r['contacts']:3d}   max joint error {r['max_err']:.3f} rad")


def main(args) -> int:
    seconds = float(getattr(args, "seconds", 5.0))
    quick = bool(getattr(args, "quick", False))
    if quick:
        seconds = min(seconds, 0.5)
    settle = 0.5 if quick else 1.0
    pipe, free = _worlds()
    print(f"bench sim: 40-segment snake, anchor posture A={AMPLITUDE}, {seconds:g} s simulated per case "
          f"after {settle:g} s settling; tick 10 ms")
    cases = [("pipe 0.4 m, both walls (default)", pipe, {}),
             ("free space (baseline)", free, {})]
    if not quick:
        cases += [("pipe 0.4 m, capsule segments", pipe, {"shape": "capsule"}),
                  ("free space, capsule segments", free, {"shape": "capsule"}),
                  ("pipe 0.4 m, SI solver 10 it", pipe, {"solver": "si"}),
                  ("free space, SI solver 10 it", free, {"solver": "si"})]
    res = {}
    for name, world, kw in cases:
        res[name] = measure(world, seconds, settle, **kw)
        print(_line(name, res[name]), flush=True)
    a, b = res[cases[0][0]], res[cases[1][0]]
    print(f"ratio pipe/free (default body): {a['rtf'] / b['rtf']:.2f}")
    return 0

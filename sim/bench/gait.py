"""``mhmap bench gait``: wall time per adaptive concertina step (section 5.11) in Bullet.

The snake starts straight in the ``straight`` world (0.4 m pipe), makes its initial anchor, then
takes ``K`` forward steps (K = 3 with ``--quick``, else 10), stopping at the first step that is not
"ok". Printed: per step the status, simulated seconds, wall seconds, real-time factor and the
true forward travel of the body midpoint; then the means. Sweeps are timed here once
``mhmap.control`` provides them (issue 3).
"""
from __future__ import annotations

import time

import numpy as np

from ..bullet_probe import BulletProbe


def main(args) -> int:
    try:
        from mhmap.control.driver import Driver
        from mhmap.control.step import concertina_step, initial_anchor
    except ImportError as exc:
        from mhmap.cli import UserError
        raise UserError(f"bench gait needs mhmap.control (driver, step): {exc}") from None
    from ..worlds import load_world

    quick = bool(getattr(args, "quick", False))
    k_max = 3 if quick else 10
    world = load_world("straight")
    with BulletProbe(world) as probe:
        driver = Driver(probe)
        t0 = time.perf_counter()
        tick0 = probe.ticks
        res = initial_anchor(driver, forward=True)
        wall = time.perf_counter() - t0
        sim_s = (probe.ticks - tick0) * probe.dt
        print(f"bench gait: initial anchor {res.status}: {sim_s:.2f} s simulated in {wall:.2f} s wall "
              f"(x{sim_s / max(wall, 1e-9):.1f})", flush=True)
        rows = []
        for k in range(k_max):
            x0 = probe.true_body_pose()
            tick0 = probe.ticks
            t0 = time.perf_counter()
            res = concertina_step(driver, forward=True)
            wall = time.perf_counter() - t0
            sim_s = (probe.ticks - tick0) * probe.dt
            x1 = probe.true_body_pose()
            travel = float(np.dot(x1[:2] - x0[:2], [np.cos(world.start[2]), np.sin(world.start[2])]))
            rows.append((sim_s, wall, travel))
            print(f"step {k}: {res.status:<13s} {sim_s:6.2f} s simulated  {wall:6.2f} s wall  "
                  f"x{sim_s / max(wall, 1e-9):5.1f}  true travel {travel:+.3f} m", flush=True)
            if res.status != "ok":
                break
        if rows:
            a = np.array(rows)
            print(f"mean per step: {a[:, 0].mean():.2f} s simulated, {a[:, 1].mean():.2f} s wall, "
                  f"real-time x{a[:, 0].sum() / a[:, 1].sum():.1f}, travel {a[:, 2].mean():+.3f} m")
    return 0

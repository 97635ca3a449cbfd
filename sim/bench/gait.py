"""``mhmap bench gait``: wall time per adaptive concertina step and per sweep in Bullet."""
from __future__ import annotations

import time

import numpy as np


def main(args) -> int:
    from mhmap.control.driver import Driver
    from mhmap.control.side import Side
    from mhmap.config.gait import GaitConfig
    from mhmap.control.step import concertina_step, initial_anchor
    from mhmap.control.sweep import PokeWalls
    from sim.bullet_probe import BulletProbe
    from sim.worlds import load_world

    quick = bool(getattr(args, "quick", False))
    n_steps = 1 if quick else 3
    probe = BulletProbe(load_world("straight"))
    try:
        d = Driver(probe)
        cfg = GaitConfig()
        t = time.time(); initial_anchor(d, True, cfg); t_init = time.time() - t
        st, ticks = [], []
        for _ in range(n_steps):
            t0, k0 = time.time(), d.ticks
            concertina_step(d, True, cfg)
            st.append(time.time() - t0); ticks.append(d.ticks - k0)
        t0, k0 = time.time(), d.ticks
        d.run(PokeWalls(d, Side(d.n, True), cfg), cfg.settle.step_max_ticks)
        t_sweep, k_sweep = time.time() - t0, d.ticks - k0
    finally:
        probe.close()
    sim_rate = sum(ticks) * 0.01 / max(sum(st), 1e-9)
    print(f"initial anchor: {t_init:.2f} s wall")
    print(f"gait step: {np.mean(st):.2f} s wall per step ({np.mean(ticks) * 0.01:.1f} s simulated, {sim_rate:.1f}x real time)")
    print(f"front sweep: {t_sweep:.2f} s wall ({k_sweep * 0.01:.1f} s simulated)")
    return 0

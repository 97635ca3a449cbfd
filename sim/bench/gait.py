"""``mhmap bench gait``: wall time per adaptive concertina step and per sweep in Bullet, split
into the physics (``pybullet.stepSimulation``, timed by a wrapper) and the rest of each tick (the
brain's control, the probe's PID and joint reads); and the per-tick control kernels against
their references, as ratios measured in this run."""
from __future__ import annotations

import time

import numpy as np


def _per_call(fn, reps: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps


def control_kernels(reps: int = 2000) -> list[tuple[str, float, float]]:
    """(name, seconds per call, seconds per call of its reference) of the per-tick control
    kernels: segment local stability (5.10) and one bisection evaluation of the anchor-curve
    crossing (5.3)."""
    from mhmap.control.fitting import AnchorCurve, _g, _g_scalar
    from mhmap.control.stability import _windows_all, segment_local_stable_ref
    js = np.random.default_rng(0).random(39) < 0.9
    c = AnchorCurve((0.1, 0.2, 0.15), 0.6)
    return [("segment local stability, 39 joints", _per_call(lambda: _windows_all(js, 1), reps),
             _per_call(lambda: segment_local_stable_ref(js, 1), reps // 10)),
            ("anchor-curve crossing, one angle", _per_call(lambda: _g_scalar(c, 0.3, 0.05, 0.15, 0.4), reps),
             _per_call(lambda: _g(c, 0.3, 0.05, 0.15, np.float64(0.4)), reps))]


class _PhysicsTimer:
    """Wraps ``pybullet.stepSimulation`` while active: its total seconds and calls."""

    def __enter__(self):
        import pybullet
        self.mod, self.orig = pybullet, pybullet.stepSimulation
        self.seconds, self.calls = 0.0, 0

        def timed(*a, **k):
            t = time.perf_counter()
            try:
                return self.orig(*a, **k)
            finally:
                self.seconds += time.perf_counter() - t
                self.calls += 1
        pybullet.stepSimulation = timed
        return self

    def __exit__(self, *exc):
        self.mod.stepSimulation = self.orig
        return False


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
    t_all = time.perf_counter()
    try:
        with _PhysicsTimer() as timer:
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
        wall = time.perf_counter() - t_all
    finally:
        probe.close()
    sim_rate = sum(ticks) * 0.01 / max(sum(st), 1e-9)
    print(f"initial anchor: {t_init:.2f} s wall")
    print(f"gait step: {np.mean(st):.2f} s wall per step ({np.mean(ticks) * 0.01:.1f} s simulated, {sim_rate:.1f}x real time)")
    print(f"front sweep: {t_sweep:.2f} s wall ({k_sweep * 0.01:.1f} s simulated)")
    n = max(timer.calls, 1)
    print(f"per tick: physics {timer.seconds / n * 1e3:.3f} ms, the rest (control, PID, reads) "
          f"{(wall - timer.seconds) / n * 1e3:.3f} ms over {timer.calls} ticks "
          f"(physics {timer.seconds / max(wall, 1e-9):.0%} of {wall:.1f} s)")
    for name, t_new, t_ref in control_kernels(200 if quick else 2000):
        print(f"control kernel {name}: {t_new * 1e6:.1f} us per call, reference {t_ref * 1e6:.1f} us: x{t_ref / t_new:.1f}")
    return 0

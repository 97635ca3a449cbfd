"""The particles' fits in one GIL-free numba batch (mhmap.filter.batch) equal the Python reference
(particles.fit_jobs) bit for bit, for any number of threads."""
from dataclasses import replace

import numpy as np
import pytest

from mhmap.config import DivergenceConfig, FilterConfig, ICPConfig, LocalizeConfig
from mhmap.filter import fits as FF
from mhmap.filter import particles as PP
from mhmap.filter import splice_frames as SF
from mhmap.filter.batch import fit_all
from mhmap.filter.curves import to_curves
from mhmap.geometry.curves import Curve, ExactCurve


def _t_splices(rng):
    """Three splices through a T junction, slightly noisy, 5 cm spacing."""
    def line(a, b):
        n = int(round(np.hypot(*np.subtract(b, a)) / 0.05)) + 1
        return np.linspace(a, b, n) + rng.normal(0.0, 0.004, (n, 2))
    left, right, arm = line([-3, 0], [0, 0]), line([0, 0], [3, 0]), line([0, 0], [0, 3])
    return to_curves([np.vstack([left, right[1:]]), np.vstack([left, arm[1:]]), np.vstack([right[::-1], arm[1:]])])


def _scene(seed, cfg, motion=(0.3, 0.0, 0.0), n=40):
    rng = np.random.default_rng(seed)
    splices = {0: _t_splices(rng), 1: _t_splices(rng)[:2]}
    s = np.linspace(-1.5, 1.5, 90)
    curve = np.column_stack([s, 0.1 * np.tanh(2 * s) + rng.normal(0.0, 0.01, s.size)])
    prev = np.array([rng.uniform(-2.5, 2.5), 0.02, rng.normal(0.0, 0.05)])
    particles = []
    for i in range(n):
        h = i % 2
        u, th = SF.splice_utheta(splices[h][0], prev)
        particles.append(PP.PoseParticle(h, 0, u, th, prev + rng.normal(0, [0.1, 0.05, 0.05]), i))
    moved, pred = PP.move(particles, motion, splices, rng, cfg)
    jobs, per = FF.icp_jobs(moved, splices, cfg)
    icp = replace(ICPConfig(), max_iter=min(ICPConfig().max_iter, cfg.icp_max_iter))
    _scene.last = (per, pred)              # each particle's jobs and predicted pose, for the best-fit test
    return FF.FitContext(ExactCurve(curve), splices, cfg, icp, DivergenceConfig(), LocalizeConfig()), jobs


def _same(a: FF.Fit, b: FF.Fit) -> bool:
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif not (x == y or (x != x and y != y)):
            return False
    return True


@pytest.mark.parametrize("seed,cfg,motion", [
    (0, FilterConfig(), (0.3, 0.0, 0.0)),
    (1, FilterConfig(), (0.8, 0.1, 0.3)),                          # far moves: rejections, extensions
    (2, FilterConfig(icp_prior_sigma_arc=0.0), (0.3, 0.0, 0.0)),  # the ICP prior off
    (3, FilterConfig(), (4.0, 0.0, 0.0)),                          # past the splices' ends: no overlap
], ids=["nominal", "far", "no-prior", "beyond"])
def test_the_batch_equals_the_python_reference_bit_for_bit(seed, cfg, motion):
    ctx, jobs = _scene(seed, cfg, motion)
    ref = FF.fit_jobs(ctx, jobs)
    one = fit_all(ctx, jobs, 1)
    two = fit_all(ctx, jobs, 2)
    assert len(ref) == len(one) == len(two) == len(jobs) > 10
    for r, a, b in zip(ref, one, two):
        assert all(_same(x, y) and _same(x, z) for x, y, z in zip(r, a, b))
    fits = [f for pr in ref for f in pr]
    if seed == 3:
        assert any(f.reason == "no overlap" for f in fits)
    else:
        assert any(f.accepted for f in fits) and any(f.kind != "contained" for f in fits)


def test_splices_the_kernel_was_not_written_for_go_through_the_reference():
    """A plain Curve splice (its point_at interpolates differently) is fitted by the Python path."""
    ctx, jobs = _scene(0, FilterConfig())
    plain = {h: [Curve(sp.points, spline=False, samples=len(sp.points)) for sp in sps] for h, sps in ctx.splices.items()}
    ctx2 = replace(ctx, splices=plain)
    ref = FF.fit_jobs(ctx2, jobs)
    got = fit_all(ctx2, jobs, 2)
    assert all(_same(x, y) for r, g in zip(ref, got) for x, y in zip(r, g))
    assert fit_all(ctx, [], 2) == []


@pytest.mark.parametrize("seed,motion", [(0, (0.3, 0.0, 0.0)), (1, (0.8, 0.1, 0.3)), (3, (4.0, 0.0, 0.0))],
                         ids=["nominal", "far", "beyond"])
def test_the_particles_move_start_and_land_alike_with_the_packed_splices(seed, motion):
    """move, icp_jobs and apply_fits through the packed-splice kernels give the Python loops' bits."""
    from mhmap.filter.packed import PackedSplices
    cfg = FilterConfig()
    ctx, _ = _scene(seed, cfg, motion)
    splices = ctx.splices
    packed = PackedSplices.of(splices)
    rng = np.random.default_rng(seed)
    prev = np.array([0.5, 0.02, 0.01])
    parts = [PP.PoseParticle(i % 2, i % 3, 0.0, 0.0, prev + rng.normal(0, [0.3, 0.05, 0.05]), i) for i in range(30)]
    parts.append(PP.PoseParticle(7, 0, 0.0, 0.0, prev.copy(), 99))           # a hypothesis without splices
    splices = {**splices, 7: []}
    packed = PackedSplices.of(splices)
    a, pa = PP.move_ref(parts, motion, splices, np.random.default_rng(5), cfg)
    b, pb = PP.move(parts, motion, splices, np.random.default_rng(5), cfg, packed)
    assert np.array_equal(pa, pb)
    assert all(x.hyp == y.hyp and x.splice == y.splice and x.arc == y.arc and x.dtheta == y.dtheta
               and np.array_equal(x.pose, y.pose) for x, y in zip(a, b))
    a = a[:-1]
    ja, per_a = FF.icp_jobs_ref(a, splices, cfg)
    jb, per_b = FF.icp_jobs(a, splices, cfg, packed)
    assert ja == jb and per_a == per_b and len(ja) > 5
    ctx = replace(ctx, splices=splices)
    fits = [f for pr in FF.fit_jobs(ctx, ja) for f in pr]
    per2 = [[3 * j + e for j in js for e in (0, 1, 2)] for js in per_a]
    best = FF.best_fits(fits, per2, pa[:-1], cfg)
    qa, la = PP.apply_fits_ref(a, best, splices, pa[:-1], cfg)
    qb, lb = PP.apply_fits(a, best, splices, pa[:-1], cfg, packed)
    assert np.array_equal(la, lb)
    assert all(x.arc == y.arc and x.dtheta == y.dtheta and np.array_equal(x.pose, y.pose) for x, y in zip(qa, qb))


@pytest.mark.parametrize("seed,cfg,motion", [
    (0, FilterConfig(), (0.3, 0.0, 0.0)),
    (1, FilterConfig(), (0.8, 0.1, 0.3)),                          # far moves: rejections, extensions
    (3, FilterConfig(), (4.0, 0.0, 0.0)),                          # past the splices' ends: all rejected
], ids=["nominal", "far", "beyond"])
@pytest.mark.parametrize("with_prediction", [True, False])
def test_best_of_rows_equals_best_fits_of_the_fits(seed, cfg, motion, with_prediction):
    """The filter's choice from the kernel's rows (candidates judged as numbers, the chosen made
    Fits) is best_fits over every candidate's Fit: the same fit of every particle, bit for bit."""
    from mhmap.filter.batch import best_of_rows, fit_rows
    ctx, jobs = _scene(seed, cfg, motion)
    per, pred = _scene.last
    pred = pred if with_prediction else None
    out_f, out_i = fit_rows(ctx, jobs, 1)
    fits = [f for pr in fit_all(ctx, jobs, 1) for f in pr]
    ref = FF.best_fits(fits, [[3 * j + e for j in js for e in (0, 1, 2)] for js in per], pred, cfg)
    got = best_of_rows(ctx, jobs, out_f, out_i, per, pred, cfg)
    assert len(got) == len(ref) and sum(f is not None for f in got) > 10
    assert all((a is None and b is None) or _same(a, b) for a, b in zip(got, ref))
    if motion[0] > 3:
        assert not any(f.accepted for f in got)               # the fallback branch was the one taken
    else:
        assert sum(f.accepted for f in got) > 10
    assert best_of_rows(ctx, jobs, out_f, out_i, [[] for _ in per], pred, cfg) == [None] * len(per)

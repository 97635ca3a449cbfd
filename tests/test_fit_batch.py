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
    _scene.last = (per, pred, moved)       # each particle's jobs, predicted pose and moved self, for the best-fit test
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
    """move and icp_jobs through the packed-splice kernels give the Python loops' bits."""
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
    from mhmap.filter.packed import PackedSplices
    ctx, jobs = _scene(seed, cfg, motion)
    per, pred, moved = _scene.last
    pred = pred if with_prediction else None
    packed = PackedSplices.of(ctx.splices)
    rows = fit_rows(ctx, FF.Starts.of_jobs(jobs, per, packed), packed, 1)
    fits = [f for pr in FF.fit_jobs(ctx, jobs) for f in pr]
    ref = FF.best_fits(fits, [[3 * j + e for j in js for e in (0, 1, 2)] for js in per], pred, cfg)
    starts = FF.Starts.of_jobs(jobs, per, packed)
    got, ll, bj, bc = best_of_rows(ctx, starts, rows, pred, cfg)
    assert len(got) == len(ref) and sum(f is not None for f in got) > 10
    assert all((a is None and b is None) or _same(a, b) for a, b in zip(got, ref))
    ref_placed, ref_ll = PP.apply_fits(moved, ref, ctx.splices, pred, cfg)   # where and with what log L they land
    assert np.array_equal(ll, ref_ll)
    placed = PP.place_arrays(PP.ParticleArrays.of(moved), starts, rows[0], bj, bc, packed).particles()
    assert all(x.hyp == y.hyp and x.splice == y.splice and x.arc == y.arc and x.dtheta == y.dtheta
               and np.array_equal(x.pose, y.pose) and x.ident == y.ident for x, y in zip(placed, ref_placed))
    if motion[0] > 3:
        assert not any(f.accepted for f in got)               # the fallback branch was the one taken
    else:
        assert sum(f.accepted for f in got) > 10
    none, ll, bj, _ = best_of_rows(ctx, FF.Starts.of_jobs(jobs, [[] for _ in per]), rows, pred, cfg)
    assert none == [None] * len(per) and np.all(ll == FF.REJECTED_LOGL) and np.all(bj == -1)


@pytest.mark.parametrize("seed,motion", [(0, (0.3, 0.0, 0.0)), (1, (0.8, 0.1, 0.3)), (3, (4.0, 0.0, 0.0))],
                         ids=["nominal", "far", "beyond"])
def test_the_update_through_the_kernels_equals_the_python_update(seed, motion, monkeypatch):
    """pose_update with the particles as arrays through the kernels equals pose_update through the
    Python reference (the splices not packed) bit for bit, 1 or 2 threads: particles, log L,
    best fits, number of starts; a hypothesis without splices keeps its particles."""
    from mhmap.filter import packed as PK
    cfg = FilterConfig()
    ctx, _ = _scene(seed, cfg, motion)
    splices = {**ctx.splices, 5: []}
    rng = np.random.default_rng(seed)
    prev = np.array([0.5, 0.02, 0.01])
    parts = [PP.PoseParticle((0, 1, 5)[i % 3], i % 4, 0.1 * i, 0.0, prev + rng.normal(0, [0.3, 0.05, 0.05]), i)
             for i in range(40)]
    curve = ctx.curve.points
    ups = [PP.pose_update(parts, motion, curve, splices, np.random.default_rng(9), cfg=replace(cfg, n_jobs=nj))
           for nj in (1, 2)]
    monkeypatch.setattr(PK.PackedSplices, "of", classmethod(lambda cls, sp: None))
    ref = PP.pose_update(parts, motion, curve, splices, np.random.default_rng(9), cfg=cfg)
    for up in ups:
        assert up.n_icp == ref.n_icp > 5 and np.array_equal(up.log_lik, ref.log_lik)
        assert np.array_equal(up.predicted, ref.predicted)
        assert all(x.hyp == y.hyp and x.splice == y.splice and x.arc == y.arc and x.dtheta == y.dtheta
                   and np.array_equal(x.pose, y.pose) and x.ident == y.ident for x, y in zip(up.particles, ref.particles))
        assert all((a is None and b is None) or _same(a, b) for a, b in zip(up.best, ref.best))
    assert all(up.best[i] is None and up.particles[i].splice == parts[i].splice for i in range(2, 40, 3))


def test_the_kernels_hypot_is_pythons_bit_for_bit():
    """fit_kernel._hypot (posDist and the motion bias in numba) equals math.hypot on pairs of
    every magnitude the filter meets and beyond, signs, zeros, subnormals and infinities."""
    import math
    from mhmap.filter.fit_kernel import _hypot
    rng = np.random.default_rng(0)
    n = 300_000
    a = rng.normal(size=n) * 10.0 ** rng.integers(-8, 6, n)
    b = rng.normal(size=n) * 10.0 ** rng.integers(-8, 6, n)
    b[::7] = a[::7] * (1 + rng.normal(0, 1e-9, b[::7].size))      # near-equal legs
    b[::11] = 0.0
    pairs = list(zip(a.tolist(), b.tolist())) + [(3e-310, 4e-310), (-5e-324, 0.0), (0.0, -0.0), (math.inf, 1.0),
                                                  (1.0, -math.inf), (1e308, 1e308), (3.0, 4.0)]
    got = [_hypot(x, y) for x, y in pairs]
    assert got == [math.hypot(x, y) for x, y in pairs]
    assert math.isnan(_hypot(math.nan, 1.0)) and _hypot(math.nan, math.inf) == math.inf


def test_the_local_test_from_squared_distances_is_min_distance_s():
    """start_table's local test (_farther_than) answers min_distance(pts, x, y) > d, also for
    points at d to the last bits, NaN points and a negative or infinite d."""
    from mhmap.filter.fit_kernel import _farther_than
    from mhmap.mapping.kernels import min_distance
    rng = np.random.default_rng(3)
    pts = np.ascontiguousarray(rng.uniform(-2, 2, (80, 2)))
    n_near = 0
    for _ in range(3000):
        x, y = rng.uniform(-3, 3, 2)
        d0 = min_distance(pts, x, y)
        for d in (d0, np.nextafter(d0, 0), np.nextafter(d0, 9), d0 * (1 + 1e-10), rng.uniform(0, 3)):
            n_near += abs(d - d0) < 1e-9
            assert _farther_than(pts, x, y, d) == (min_distance(pts, x, y) > d)
    assert n_near > 5000
    bad = pts.copy()
    bad[5] = np.nan
    for d in (0.0, 1.0, -1.0, np.inf):
        assert _farther_than(bad, 0.1, 0.2, d) == (min_distance(bad, 0.1, 0.2) > d)
        assert _farther_than(pts, 0.1, 0.2, d) == (min_distance(pts, 0.1, 0.2) > d)

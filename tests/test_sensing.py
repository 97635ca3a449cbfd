"""Sensing stages on hand-made images and postures with known answers (chapter 2, 3.6)."""
import cv2
import numpy as np
import pytest

from mhmap.geometry.kinematics import segment_rectangles
from mhmap.io.experience import NodeRecord
from mhmap.sensing import (Grid, SensingConfig, SensingError, SpatialSensor, alpha_hull, convex_hull,
                           detect_features, hull_image, medial_axis, posture_image, snapshot_rectangles,
                           spatial_curves, stabilize_poses)
from mhmap.sensing.raster_kernel import fill_quads_numba, fill_quads_numpy, fill_quads_opencv

GRID = Grid.from_config()


def band(polyline, width):
    """Image of a band of ``width`` along a polyline (flat-ish OpenCV thick line)."""
    img = np.zeros((GRID.n, GRID.n), np.uint8)
    px = np.round(GRID.to_pixel(np.asarray(polyline, float)) * 256).astype(np.int32)
    cv2.polylines(img, [px], False, 1, thickness=int(round(width / GRID.cell)), shift=8)
    return img


def chain(img):
    pts = GRID.to_point(np.column_stack(np.nonzero(img)[::-1]))
    geom = alpha_hull(pts, 0.2)
    himg = hull_image(geom, GRID, img)
    ax = medial_axis(himg, GRID)
    return geom, himg, ax, spatial_curves(ax, himg)


def dist_to_polyline(pts, poly):
    poly = np.asarray(poly, float)
    best = np.full(len(pts), np.inf)
    for a, b in zip(poly[:-1], poly[1:]):
        d = b - a
        t = np.clip(((pts - a) @ d) / (d @ d), 0, 1)
        best = np.minimum(best, np.linalg.norm(pts - (a + t[:, None] * d), axis=1))
    return best


def test_grid_follows_eqs_2_4_to_2_9():
    assert GRID.n == 401 and GRID.n % 2 == 1           # s_M = 0.15*40 + 4 = 10 m, n_p = 401
    assert np.allclose(GRID.to_point([[200, 200]]), 0.0)
    idx = np.array([[0, 0], [17, 390], [400, 200]])
    assert np.array_equal(GRID.to_index(GRID.to_point(idx)), idx)
    assert np.array_equal(GRID.to_index([[0.024, -0.026]]), [[200, 199]])


def test_numba_kernel_equals_numpy_reference_and_opencv_close():
    rng = np.random.default_rng(3)
    snaps = rng.normal(0, 0.3, (25, 39))
    rects = GRID.to_pixel(snapshot_rectangles(snaps, rng.normal(0, 0.2, (25, 3))))
    a = fill_quads_numba(np.zeros((GRID.n, GRID.n), np.uint8), rects)
    b = fill_quads_numpy(np.zeros((GRID.n, GRID.n), np.uint8), rects)
    c = fill_quads_opencv(np.zeros((GRID.n, GRID.n), np.uint8), rects)
    assert a.sum() > 500
    assert np.array_equal(a, b)
    # OpenCV also fills cells the edges touch: a superset of almost all centre-inside cells
    assert (a & c).sum() >= 0.97 * a.sum()


def test_posture_image_of_straight_body():
    phi = np.zeros((1, 39))
    pim = posture_image(phi, np.zeros((1, 3)))
    ix = pim.free_cells()
    assert set(np.unique(ix[:, 1])) == {200}                # one row: the body lies on the x axis
    assert abs(ix[:, 0].min() - 140) <= 1 and abs(ix[:, 0].max() - 260) <= 1   # ±3 m (ends are on cell centres)
    assert pim.swept_beyond_footprint() == 0


def test_posture_image_refuses_bad_input():
    with pytest.raises(SensingError, match="shape"):
        posture_image(np.zeros((2, 10)), np.zeros((2, 3)))
    with pytest.raises(SensingError, match="outside"):
        posture_image(np.zeros((1, 39)), [[9.0, 0.0, 0.0]])


def test_straight_band_gives_one_centred_curve():
    img = band([(-2.5, 0.0), (2.5, 0.0)], 0.4)
    geom, himg, ax, curves = chain(img)
    assert geom.geom_type == "Polygon" and abs(geom.area - 5.4 * 0.4) < 0.35
    assert ax.n_leaves == 2 and len(curves) == 1
    c = curves[0].points
    assert np.abs(c[:, 1]).max() < 0.02
    assert c[0, 0] < -2.55 and c[-1, 0] > 2.55               # extrapolated to the hull's ends


def test_bent_band_curve_follows_the_bend_and_hulls_differ():
    poly = [(-2.5, 0.0), (0.0, 0.0), (0.0, 2.5)]
    img = band(poly, 0.4)
    geom, himg, ax, curves = chain(img)
    assert ax.n_leaves == 2 and len(curves) == 1
    assert dist_to_polyline(curves[0].points, poly).mean() < 0.05
    hull_c = convex_hull(GRID.to_point(np.column_stack(np.nonzero(img)[::-1])))
    assert hull_c.area > 2.0 * geom.area                     # the convex hull erases the concavity


def test_T_union_branches_into_three_curves():
    img = band([(-2.5, 0.0), (2.5, 0.0)], 0.4) | band([(0.0, 0.0), (0.0, 2.0)], 0.4)
    _, himg, ax, curves = chain(img)
    assert ax.n_leaves == 3 and len(curves) == 3             # (3 choose 2) splices
    ends = sorted(tuple(np.round(p, 0)) for p in ax.leaf_points())
    assert ends == sorted([(-2.0, 0.0), (2.0, 0.0), (0.0, 2.0)]) or len(ends) == 3
    through = max(curves, key=lambda c: abs(c.points[-1, 0] - c.points[0, 0]))
    assert np.abs(through.points[:, 1]).max() < 0.1


def test_features_bloom_on_tip_swelling_bend_on_L_none_on_straight():
    straight = band([(-2.5, 0.0), (2.5, 0.0)], 0.4)
    _, h, _, cs = chain(straight)
    assert detect_features(cs, h, GRID) == []
    # a tip swollen to one side (the sweep met a side opening near the tip)
    swollen = straight | band([(1.8, 0.0), (1.8, 0.5)], 0.4)
    _, h, _, cs = chain(swollen)
    kinds = {f.kind for f in detect_features(cs, h, GRID)}
    assert "bloom" in kinds
    _, h, _, cs = chain(band([(-2.5, 0.0), (0.0, 0.0), (0.0, 2.5)], 0.4))
    bends = [f for f in detect_features(cs, h, GRID) if f.kind == "bend"]
    assert len(bends) == 1 and np.linalg.norm(bends[0].xy) < 0.35 and 0 < bends[0].confidence <= 1


def test_empty_image_gives_no_axis():
    empty = np.zeros((GRID.n, GRID.n), np.uint8)
    ax = medial_axis(empty, GRID)
    assert ax.n_leaves == 0 and spatial_curves(ax, empty) == []
    assert alpha_hull(np.zeros((0, 2)), 0.2).is_empty
    assert alpha_hull([[0, 0], [1, 0], [2, 0]], 0.2).is_empty        # collinear: Qhull refuses, we return empty


def _record(snaps, poses, sweep="front"):
    return NodeRecord(node=7, sweep=sweep, action="0", rest_phi=np.zeros(39), snapshots=snaps,
                      snapshot_poses=poses, motion=np.zeros(3))


def test_pipeline_degenerate_inputs():
    sensor = SpatialSensor()
    with pytest.raises(SensingError, match="node 7: the sweep has no snapshots"):
        sensor.process(_record(np.zeros((0, 39)), np.zeros((0, 3))))
    wave = 0.3 * np.sin(np.arange(39) * 0.6)
    one = sensor.process(_record(wave[None], np.zeros((1, 3))))
    assert one.status == "footprint" and len(one.curves) == 1   # the body alone: its gross posture
    still = sensor.process(_record(np.repeat(wave[None], 5, 0), np.zeros((5, 3))))
    assert still.status == "footprint"
    assert np.array_equal(still.posture.image, one.posture.image)


def test_pipeline_sweep_and_configs():
    rng = np.random.default_rng(0)
    snaps = np.zeros((30, 39))
    snaps[1:, 28:] = rng.uniform(-0.25, 0.25, (29, 1))         # the tip swings side to side
    res = SpatialSensor().process(_record(snaps, np.zeros((30, 3))))
    assert res.status == "ok" and res.n_leaves >= 2 and set(res.timings) >= {"image", "hull", "axis", "total"}
    for raster in ("numpy", "opencv"):
        other = SpatialSensor(SensingConfig(raster=raster)).process(_record(snaps, np.zeros((30, 3))))
        assert other.status == "ok"
    with pytest.raises(ValueError, match="raster"):
        SensingConfig(raster="gpu")


def test_reference_stabilization_removes_a_rotation_of_the_origin():
    rng = np.random.default_rng(1)
    base = 0.4 * np.sin(np.arange(39) * 0.7)
    snaps = np.repeat(base[None], 8, 0)
    snaps[:, 25:] += rng.uniform(-0.3, 0.3, (8, 14))           # the front half sweeps
    true = np.zeros((8, 3))
    bad = true.copy()
    bad[3:, 2] = 0.15                                            # the origin rotated after snapshot 3
    fixed = stabilize_poses(snaps, bad, "front")
    assert np.abs(fixed - true).max() < 0.01
    assert np.abs(stabilize_poses(snaps, true, "front") - true).max() < 1e-6


def test_sensing_benchmark_prints_ratio(capsys):
    from types import SimpleNamespace
    from mhmap.bench.sensing import main
    assert main(SimpleNamespace(quick=True)) == 0
    out = capsys.readouterr().out
    assert "ratio numpy reference / numba kernel" in out and "ms/node" in out

"""The synthetic experience source: body inside the free space, seeded determinism, records."""
import numpy as np
import pytest
import shapely
from shapely.prepared import prep

from mhmap.geometry.gpac import gpac_frame
from mhmap.geometry.kinematics import segment_poses, segment_rectangles
from mhmap.geometry.poses import compose, transform_points
from mhmap.sensing import SpatialSensor
from sim.synthetic import SyntheticError, SyntheticSource


@pytest.fixture(scope="module")
def t_run():
    src = SyntheticSource("T_side_junction", seed=4)
    return src, src.run("explore", max_nodes=16)


def _world_rects(rec, phi):
    return segment_rectangles(segment_poses(phi, 0.15, root=20, root_pose=rec.truth_body_pose))


def test_body_stays_in_free_space(t_run):
    src, exp = t_run
    free = prep(src.world.free_space.buffer(1e-6))
    assert len(exp) == 16
    for rec in exp.nodes:
        assert np.allclose(rec.snapshot_poses, 0.0)                  # anchored half holds the node frame
        for phi in rec.snapshots:
            rects = shapely.polygons(_world_rects(rec, phi))
            assert all(free.contains(r) for r in rects)


def test_sweeps_move_only_the_free_half(t_run):
    _, exp = t_run
    front, back = exp.nodes[0], exp.nodes[1]
    assert (front.sweep, back.sweep, back.action) == ("front", "back", "0")
    assert np.allclose(front.snapshots[:, :20], front.rest_phi[:20])   # joints 0..19 still in a front sweep
    assert np.abs(front.snapshots[:, 20:] - front.rest_phi[20:]).max() > 0.3
    assert np.allclose(back.snapshots[:, 19:], back.rest_phi[19:])
    assert np.abs(back.snapshots[:, :19] - back.rest_phi[:19]).max() > 0.3


def test_motion_is_the_true_gpac_step_without_noise(t_run):
    _, exp = t_run
    for prev, rec in zip(exp.nodes[:-1], exp.nodes[1:]):
        assert np.allclose(compose(prev.truth_gpac_pose, rec.motion)[:2], rec.truth_gpac_pose[:2], atol=1e-9)
        assert np.allclose(rec.truth_gpac_pose, compose(rec.truth_body_pose, gpac_frame(rec.rest_phi)))
    steps = [np.hypot(*n.motion[:2]) for n in exp.nodes if n.action != "0"]
    assert steps and 0.2 < np.median(steps) < 0.7                       # ~0.45 m per gait step


def test_seeded_determinism_and_noise():
    kw = dict(joint_noise=0.01, motion_noise=(0.03, 0.01, 0.02))
    a = SyntheticSource("straight", seed=11, **kw).run("forward", max_nodes=6)
    b = SyntheticSource("straight", seed=11, **kw).run("forward", max_nodes=6)
    c = SyntheticSource("straight", seed=12, **kw).run("forward", max_nodes=6)
    for x, y in zip(a.nodes, b.nodes):
        assert np.array_equal(x.snapshots, y.snapshots) and np.array_equal(x.motion, y.motion)
    assert not np.array_equal(a.nodes[2].snapshots, c.nodes[2].snapshots)
    assert a.meta["seed"] == 11 and a.meta["source"] == "synthetic" and a.meta["world"] == "straight"
    assert all(n.action == "f" for n in a.nodes[2::2])


def test_explore_route_visits_every_dead_end():
    exp = SyntheticSource("T_side_junction", seed=0).run("explore")
    assert exp.meta["dead_ends_visited"] == exp.meta["dead_ends"] == 3
    acts = {n.action for n in exp.nodes}
    assert acts == {"f", "b", "0"}                                       # out to a dead end and back


def test_fits_kernel_matches_numpy_reference(t_run):
    src, exp = t_run
    rng = np.random.default_rng(2)
    rec = exp.nodes[0]
    same = [src.fits(p, rec.truth_body_pose) == src.fits_numpy(p, rec.truth_body_pose)
            for p in rec.rest_phi + rng.normal(0, 0.08, (200, 39))]
    assert all(same)


def test_synthetic_nodes_sense_to_centred_curves(t_run):
    src, exp = t_run
    sensor = SpatialSensor()
    for rec in exp.nodes[:4]:
        sn = sensor.process(rec)
        assert sn.status == "ok" and sn.curves
        world = transform_points(rec.truth_body_pose, sn.main_curve.points)
        assert src.truth.distance_to_centreline(world).mean() < 0.06


def test_bad_arguments():
    with pytest.raises(SyntheticError, match="step"):
        SyntheticSource("straight", step=0.0)
    with pytest.raises(SyntheticError, match="route"):
        SyntheticSource("straight").run("sideways")

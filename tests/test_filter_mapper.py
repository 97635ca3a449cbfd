"""The particle-filter mapper on synthetic experiences (seeded).

The sensed nodes here are a *test stand-in* for mhmap.sensing: the union of the swept body
capsules (the region the posture image marks free) and the rest posture's GPAC as the spatial
curve — so these tests exercise the filter, not the sensing pipeline."""
import json

import numpy as np
import pytest
from conftest import body_sensed, synthetic_experience as experience

from mhmap.config import FilterConfig, MhmapConfig
from mhmap.filter.mapper import Hypothesis, ParticleFilterMapper
from mhmap.geometry.poses import compose
from mhmap.io.run_dir import write_json
from mhmap.mappers import make_mapper


def run(exp, n_particles=10, n_jobs=1, seed=0, n=None, hook=None, sensed=body_sensed):
    cfg = MhmapConfig(filter=FilterConfig(n_particles=n_particles, n_jobs=n_jobs))
    m = ParticleFilterMapper(cfg, np.random.default_rng(seed))
    m.set_origin(np.asarray(exp.meta["start"], float))
    for i, r in enumerate(exp.nodes[:n]):
        m.add_node(r, sensed(r))
        if hook:
            hook(m, i)
    return m


def test_factory_builds_pf():
    m = make_mapper("pf", MhmapConfig(), np.random.default_rng(0))
    assert isinstance(m, ParticleFilterMapper) and m.kind == "pf"


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_straight_follows_truth(seed):
    """Sensed by the real pipeline (mhmap.sensing): the node geometry cuts each curve to its swept
    stretch, which the stand-in's curve (the whole body, its anchored concertina wave included)
    is not. Measured on this code: 0.05 / 0.07 / 0.09 m at most over the 16 nodes of seeds 0 / 1 / 2.
    On the stand-in the contained fits slide back ~0.09 m a move (0.55 m after 16 nodes), a
    property of the stand-in, not of the filter (session 24)."""
    from mhmap.sensing.pipeline import SpatialSensor
    exp = experience("straight", seed, 16)
    m = run(exp, n_particles=10, sensed=SpatialSensor(MhmapConfig()).process)
    truth = np.array([r.truth_gpac_pose for r in exp.nodes[:16]])
    err = np.hypot(*(m.poses[:, :2] - truth[:, :2]).T)
    assert err.max() < 0.2, f"largest node error {err.max():.3f} m"


def test_straight_records_population(tmp_path):
    exp = experience("straight", 0, 16)
    m = run(exp, n_particles=10)
    d = m.to_map_dict()
    assert d["frame"] == "world" and d["junctions"] == []
    m.write_artifacts(tmp_path)
    from mhmap.filter.population import load_population
    recs = load_population(tmp_path)
    assert len(recs) == 16 and all(len(r["particles"]) == 10 for r in recs)
    assert all(abs(sum(p["weight"] for p in r["particles"]) - 1) < 1e-5 for r in recs)
    assert all(1.0 <= r["ess"] <= 10.0 + 1e-6 for r in recs)


def _map_bytes(m, path):
    write_json(path, m.to_map_dict())
    return path.read_bytes()


@pytest.mark.slow
def test_same_seed_byte_identical_and_n_jobs_agree(tmp_path):
    exp = experience("straight", 1, 8)
    a = _map_bytes(run(exp, 8, n_jobs=1), tmp_path / "a.json")
    b = _map_bytes(run(exp, 8, n_jobs=1), tmp_path / "b.json")
    c = _map_bytes(run(exp, 8, n_jobs=2), tmp_path / "c.json")
    assert a == b == c
    d = _map_bytes(run(exp, 8, n_jobs=1, seed=5), tmp_path / "d.json")
    assert json.loads(d)["frame"] == "world"


def test_wrong_initial_hypothesis_is_dropped():
    """A hypothesis whose map is deliberately wrong (the map turned by 1 rad about the start)
    holding half the particles, at their true-so-far poses: the new nodes do not fit it, its
    weight share collapses and it is dropped; the right one survives."""
    from dataclasses import replace
    exp = experience("straight", 2, 14)
    events = {}
    a = 1.0

    def hook(m, i):
        if i == 3:
            wrong = m.hyps[0].map.copy()
            root = wrong.skeletons[0]
            s = np.asarray(exp.meta["start"], float)
            c, sn = np.cos(a), np.sin(a)
            turn = np.array([s[0] - c * s[0] + sn * s[1], s[1] - sn * s[0] - c * s[1], a])   # rotation about the start
            wrong.skeletons[0] = replace(root, frame=compose(turn, root.frame))
            wrong._invalidate()
            m.hyps[99] = Hypothesis(99, wrong, "injected-wrong", born=i)
            for j in range(len(m.particles) // 2):
                m.particles[j] = replace(m.particles[j], hyp=99)
            events["injected"] = True

    m = run(exp, n_particles=12, n=14, hook=hook)
    assert events.get("injected")
    assert 99 not in m.hyps, "the contradicted hypothesis survived"
    assert 0 in m.hyps
    dropped = [d for r in m.population.records for d in r["dropped"] if d["hyp"] == 99]
    assert dropped and "kept" not in dropped[0]


@pytest.mark.slow
def test_t_junction_traversed_twice_has_one_junction_near_truth():
    """The explore route of the synthetic T passes the junction on the way in, again on the way
    back from the side arm and once more into the far arm. Sensed by the real pipeline
    (mhmap.sensing). The stand-in above (curve = the body's GPAC) is too crude for this: on it
    the junction mapper, too, maps two junctions at (2.34, 0.07) and (3.14, 0.18)."""
    from mhmap.sensing.pipeline import SpatialSensor
    from sim.truth import truth_of
    from sim.worlds import load_world
    exp = experience("T_side_junction", 0)
    cfg = MhmapConfig(filter=FilterConfig(n_particles=10))
    sensor = SpatialSensor(cfg)
    m = ParticleFilterMapper(cfg, np.random.default_rng(0))
    m.set_origin(np.asarray(exp.meta["start"], float))
    for r in exp.nodes:
        m.add_node(r, sensor.process(r))
    d = m.to_map_dict()
    tj = truth_of(load_world("T_side_junction")).junctions
    js = np.array([j["xy"] for j in d["junctions"]]).reshape(-1, 2)
    assert len(js) == 1, f"map junctions {js.tolist()}"
    assert np.min(np.hypot(*(js[0] - tj).T)) <= 0.4


@pytest.mark.parametrize("field, value, says", [("n_particles", 0, "filter.n_particles"),
                                                ("splice_window", 0.0, "filter.splice_window")])
def test_bad_filter_settings_are_refused_by_name(field, value, says):
    import dataclasses
    cfg = MhmapConfig(filter=dataclasses.replace(FilterConfig(), **{field: value}))
    with pytest.raises(ValueError, match=says):
        ParticleFilterMapper(cfg)


def test_pipe_axis_pools_the_middles_of_both_sweeps():
    """Each sweep bends its own swept end; the middles of both, pooled, give the pipe axis. A
    single curve gives start_heading_offset's answer."""
    from mhmap.mapping.junction import pipe_axis, start_heading_offset
    phi = 0.03
    s = np.linspace(-1.5, 1.5, 61)
    def sweep(bend_end):                                  # straight along phi, one end bent by 0.25 rad
        bend = np.where(s * bend_end > 0.6, 0.25 * (np.abs(s) - 0.6), 0.0)
        lat = 0.004 * np.sin(7 * s) + bend + 0.01 * s * bend_end        # each tilted a little its own way
        return np.column_stack([s * np.cos(phi) - lat * np.sin(phi), s * np.sin(phi) + lat * np.cos(phi)])
    front, back = sweep(+1), sweep(-1)
    one = start_heading_offset(front)
    assert one == pipe_axis([front])
    both = pipe_axis([front, back])
    assert abs(both - phi) < 0.2 * abs(one - phi) and abs(one - phi) > 0.005
    assert pipe_axis([front[::-1], back]) == pytest.approx(both, abs=1e-12)   # the sign follows +x


def test_the_start_posture_is_placed_again_from_both_sweeps():
    """At the start posture's second sweep (in place) the root is placed again with the pooled
    axis of both sweeps' curves: the first node at the told start turned by it, the second from
    there (relocalized in the map like any in-place node, by centimetres)."""
    from types import SimpleNamespace

    from mhmap.geometry.poses import transform_points
    from mhmap.mapping.junction import pipe_axis, start_heading_offset
    from mhmap.mapping.node_geometry import node_geometry
    from mhmap.mapping.skeleton import transform_polygon
    exp = experience("straight", 0, 3)
    assert [r.action for r in exp.nodes[:2]] == ["0", "0"]
    cfg = MhmapConfig(filter=FilterConfig(n_particles=6))
    told = np.asarray(exp.meta["start"], float)
    s0 = body_sensed(exp.nodes[0])
    s1 = body_sensed(exp.nodes[1])                           # the other sweep: its curve and hull tilted 0.02 rad
    s1 = SimpleNamespace(curves=[transform_points([0.0, 0.0, 0.02], s1.curves[0])],
                         hull=transform_polygon([0.0, 0.0, 0.02], s1.hull))
    m = ParticleFilterMapper(cfg, np.random.default_rng(0))
    m.set_origin(told)
    m.add_node(exp.nodes[0], s0)
    first = m.poses[0].copy()
    m.add_node(exp.nodes[1], s1)
    c0 = node_geometry(exp.nodes[0], s0, cfg.robot, cfg.gpac).curve
    c1 = node_geometry(exp.nodes[1], s1, cfg.robot, cfg.gpac).curve
    assert np.array_equal(first, told - np.array([0.0, 0.0, start_heading_offset(c0)]))
    want = told - np.array([0.0, 0.0, pipe_axis([c0, c1])])
    assert abs(want[2] - first[2]) > 0.003                     # the second sweep moved the start
    assert np.array_equal(m.poses[0], want)
    # by centimetres: the relocalization's along-pipe slide on the straight pipe, times the fit
    # gain (0.8 at the nominal σ since session 28: 7.4 cm; 0.5 before: under 5 cm)
    assert np.hypot(*(m.poses[1][:2] - want[:2])) < 0.08 and abs(m.poses[1][2] - want[2]) < 0.03
    assert m.order == [0, 1] and list(m.hyps) == [0] and len(m.particles) == 6


def test_a_refused_fit_is_mended_by_its_partner_sweep(monkeypatch):
    """A moving node whose motion fit is refused keeps the odometry's pose; the other sweep of the
    same rest posture, relocalized in the map (8.10), moves it along (6.2.3), so its hull does not
    turn the map's frontier for every later node (explored straight s3 node 24: a 3.4 σ odometry
    heading error, the fit refused by the gate, coverage 0.55; session 29). Here the refusal is
    forced and the odometry carries a 0.05 rad heading error."""
    from dataclasses import replace
    import mhmap.filter.placement as placement
    from mhmap.geometry.poses import relative
    from mhmap.sensing.pipeline import SpatialSensor
    exp = experience("straight", 0, 24)
    k = next(i for i, r in enumerate(exp.nodes) if i >= 8 and r.action == "f")
    front, back = exp.nodes[k].node, exp.nodes[k + 1].node
    true_step = relative(exp.nodes[k - 1].truth_gpac_pose, exp.nodes[k].truth_gpac_pose)
    bad = [replace(r, motion=true_step + [0.0, 0.0, 0.05]) if i == k else r for i, r in enumerate(exp.nodes)]
    fit, refuse, seen = placement.motion_fit, [False], {}
    monkeypatch.setattr(placement, "motion_fit",
                        lambda curve, pred, *a, **kw: None if refuse[0] else fit(curve, pred, *a, **kw))

    def hook(m, i):
        refuse[0] = i + 1 == k                                          # the next node's fit is refused
        if i in (k, k + 1):
            seen[i] = m.ml_hyp.map.node_pose(front).copy()
    m = run(type(exp)(bad, exp.meta), sensed=SpatialSensor(MhmapConfig()).process, hook=hook)
    h = m.ml_hyp
    assert h.last_unfitted == front
    np.testing.assert_allclose(h.map.node_pose(front), h.map.node_pose(back))
    truth = np.array([r.truth_gpac_pose for r in exp.nodes])
    assert seen[k][2] - truth[k][2] > 0.04                             # the odometry's pose
    assert abs(seen[k + 1][2] - truth[k][2]) < 0.02                    # turned back by the back sweep
    dth = np.abs(np.angle(np.exp(1j * (m.poses[:, 2] - truth[:, 2]))))
    assert dth[k] < 0.03 and dth[k:].max() < 0.03, dth[k:].round(3)

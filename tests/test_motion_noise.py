"""The 8.6 motion gates and priors follow the node's own motion σ (mhmap.mapping.motion_noise)."""
import dataclasses
import math

import numpy as np
import pytest

from mhmap.config import FilterConfig, LocalizeConfig, MhmapConfig, MotionConfig
from mhmap.io.experience import NodeRecord
from mhmap.mapping.localize import Candidate, best
from mhmap.mapping.motion_noise import (GATE_TERMS, MotionNoiseError, heading_scale, node_filter, node_params,
                                        node_sigma, scaled_filter, scaled_gate)
from mhmap.filter.fits import motion_log_lik

NOMINAL = MotionConfig().nominal_sigma


def test_identity_at_nominal_sigma():
    p, f = LocalizeConfig(), FilterConfig()
    assert scaled_gate(p, NOMINAL) is p
    assert scaled_filter(f, list(NOMINAL)) is f
    # below nominal the factors are clamped at min_sigma_scale = 1: still the identity
    assert scaled_gate(p, (0.0, 0.0, 0.0)) is p


def test_gate_widens_with_sigma():
    p = LocalizeConfig()
    prev = p
    for k in (1.5, 2.0, 3.0):
        q = scaled_gate(p, np.asarray(NOMINAL) * k)
        for name in GATE_TERMS:
            assert getattr(q, name) == pytest.approx(getattr(p, name) * k)
            assert getattr(q, name) > getattr(prev, name)
        # the position terms and what the gates do not cover are left alone
        assert (q.motion_gate, q.motion_sigma, q.prior_sigma_arc, q.init_spacing, q.crop_radius) == \
            (p.motion_gate, p.motion_sigma, p.prior_sigma_arc, p.init_spacing, p.crop_radius)
        prev = q


def test_only_the_heading_sigma_scales():
    # heading noise ×3: the heading terms widen ×3
    q = scaled_gate(LocalizeConfig(), (0.03, 0.01, 0.06))
    p = LocalizeConfig()
    assert q.motion_gate_theta == pytest.approx(3 * p.motion_gate_theta)
    assert q.prior_sigma_theta == pytest.approx(3 * p.prior_sigma_theta)
    # position noise only: nothing changes (the odometry stays the better along-pipe estimate)
    assert scaled_gate(p, (0.09, 0.03, 0.02)) is p
    assert heading_scale((0.09, 0.03, 0.02), NOMINAL) == 1.0
    # a lower clamp below 1 lets a quieter odometry narrow the gates
    assert heading_scale((0.015, 0.005, 0.01), NOMINAL, min_scale=0.0) == pytest.approx(0.5)


def test_filter_terms_scale_and_bias_follows():
    f = FilterConfig()
    g = scaled_filter(f, np.asarray(NOMINAL) * 2)
    assert (g.motion_sigma_pos, g.motion_sigma_ang) == pytest.approx((f.motion_sigma_pos, 2 * f.motion_sigma_ang))
    assert (g.icp_prior_sigma_arc, g.icp_prior_sigma_theta) == pytest.approx(
        (f.icp_prior_sigma_arc, 2 * f.icp_prior_sigma_theta))
    assert (g.move_sigma_arc, g.move_sigma_theta, g.n_particles) == (f.move_sigma_arc, f.move_sigma_theta, f.n_particles)
    # the particles' heading bias of a 0.1 rad turn is 4× milder at twice the σ
    pose, pred = np.array([0.0, 0.0, 0.1]), np.zeros(3)
    assert motion_log_lik(pose, pred, g) == pytest.approx(motion_log_lik(pose, pred, f) / 4)


def _cand(pos_dist, ang_dist, utility=1.0):
    return Candidate(np.array([pos_dist, 0.0, ang_dist]), 0, 0.0, 0.0, 50, 1.0, 0.0, 0.0, pos_dist, ang_dist,
                     "contained", utility, None)


def test_motion_gate_admits_fit_beyond_nominal_when_noisier():
    """A fit 0.09 rad from the prediction is refused by the nominal heading gate (0.06) and
    taken under twice the nominal σ; a fit 0.15 m away stays refused by the position gate (0.12)."""
    p = LocalizeConfig()
    wide = scaled_gate(p, np.asarray(NOMINAL) * 2)
    turned, shifted = _cand(0.02, 0.09), _cand(0.15, 0.0)
    assert best([turned], p, motion=True) is None
    assert best([turned], wide, motion=True) is turned
    assert best([shifted], p, motion=True) is None
    assert best([shifted], wide, motion=True) is None
    # and the bias prefers the prediction less: a better-fitting 0.05 rad candidate beats one at
    # the prediction only when the σ is wide
    near, far = _cand(0.0, 0.0, utility=1.0), _cand(0.0, 0.05, utility=2.0)
    assert best([near, far], p, motion=True) is near
    assert best([near, far], wide, motion=True) is far


def test_node_sigma_from_record_or_nominal():
    cfg = MhmapConfig()
    rec = NodeRecord(node=3, sweep="front", action="f", rest_phi=np.zeros(39), snapshots=np.zeros((1, 39)),
                     snapshot_poses=np.zeros((1, 3)), motion=np.zeros(3), extra={})
    assert np.array_equal(node_sigma(rec, cfg.motion), NOMINAL)            # no σ recorded: nominal
    assert node_params(rec, cfg, cfg.mapping.localize) is cfg.mapping.localize
    assert node_filter(rec, cfg) is cfg.filter
    rec.extra["motion_sigma"] = [0.06, 0.02, 0.04]
    assert node_params(rec, cfg, cfg.mapping.localize).motion_gate_theta == pytest.approx(0.12)
    assert node_params(rec, cfg, cfg.mapping.localize).motion_gate == cfg.mapping.localize.motion_gate     # heading only
    assert node_filter(rec, cfg).motion_sigma_ang == pytest.approx(0.30)
    quiet = dataclasses.replace(cfg, motion=dataclasses.replace(cfg.motion, min_sigma_scale=0.0))
    rec.extra["motion_sigma"] = [0.03, 0.01, 0.01]
    assert node_params(rec, quiet, quiet.mapping.localize).motion_gate_theta == pytest.approx(0.03)
    rec.extra["motion_sigma"] = [0.06, 0.02, 0.04]
    rec.extra["motion_sigma"] = [0.06, -0.02, 0.04]
    with pytest.raises(MotionNoiseError, match="node 3"):
        node_sigma(rec, cfg.motion)


@pytest.mark.parametrize("bad", [(0.1, 0.1), (0.1, math.nan, 0.1), (0.1, 0.1, -1.0), "abc", None])
def test_bad_sigma_refused(bad):
    with pytest.raises(MotionNoiseError):
        scaled_gate(LocalizeConfig(), bad)


def test_bad_nominal_and_types_refused():
    with pytest.raises(MotionNoiseError, match="positive"):
        heading_scale(NOMINAL, (0.03, 0.0, 0.02))
    with pytest.raises(MotionNoiseError, match="min_sigma_scale"):
        heading_scale(NOMINAL, NOMINAL, min_scale=-1.0)
    with pytest.raises(TypeError):
        scaled_gate(FilterConfig(), NOMINAL)
    with pytest.raises(TypeError):
        scaled_filter(LocalizeConfig(), NOMINAL)


def test_synthetic_source_records_its_sigma():
    from sim.synthetic import DEFAULT_MOTION_NOISE, SyntheticSource
    sig = np.asarray(DEFAULT_MOTION_NOISE) * 2
    exp = SyntheticSource("straight", seed=1, motion_noise=sig).run("forward", max_nodes=4)
    assert all(np.allclose(r.extra["motion_sigma"], sig) for r in exp.nodes)
    assert all(r.extra["rest"] == i // 2 for i, r in enumerate(exp.nodes))   # the rest of extra unchanged


def _stand_in_sensed(r, width=0.18):
    """Test stand-in for mhmap.sensing (as tests/test_filter_mapper.py): the union of the swept
    body capsules as the hull and the rest posture's GPAC as the spatial curve."""
    from types import SimpleNamespace

    from shapely.geometry import LineString
    from shapely.ops import unary_union

    from mhmap.geometry.gpac import gpac
    from mhmap.geometry.kinematics import joint_points
    polys = [LineString(joint_points(phi, 0.15, root=20, root_pose=pose)).buffer(width, quad_segs=4)
             for phi, pose in zip(list(r.snapshots) + [r.rest_phi], list(r.snapshot_poses) + [np.zeros(3)])]
    return SimpleNamespace(curves=[gpac(r.rest_phi).points], hull=unary_union(polys).buffer(0))


@pytest.mark.parametrize("kind", ["junction", "pf"])
def test_mappers_use_each_nodes_scaled_gate(kind, monkeypatch):
    """Both mappers hand every motion fit (and the pf its particle update) the 8.6 terms scaled
    by that node's recorded σ: ×2 on the nodes recorded with twice the nominal σ, the
    constants on the nodes without a record (seeded straight pipe, 8 nodes)."""
    import mhmap.filter.mapper as pfm
    import mhmap.filter.placement as pfp
    import mhmap.mapping.junction as jm
    from mhmap.filter.mapper import ParticleFilterMapper
    from mhmap.mapping.junction import JunctionMapper
    from sim.synthetic import SyntheticSource
    exp = SyntheticSource("straight", seed=3, motion_noise=np.asarray(NOMINAL) * 2).run("forward", max_nodes=8)
    for r in exp.nodes[4:]:
        del r.extra["motion_sigma"]                       # an old file / Bullet: nominal σ
    seen = []
    mod = jm if kind == "junction" else pfp
    real_fit = mod.motion_fit
    monkeypatch.setattr(mod, "motion_fit", lambda curve, pred, splices, cfg, params, *a: (
        seen.append(("fit", params.motion_gate_theta, params.prior_sigma_theta, params.motion_gate)) or real_fit(curve, pred, splices, cfg, params, *a)))
    if kind == "pf":
        real_update = pfm.pose_update
        monkeypatch.setattr(pfm, "pose_update", lambda *a, cfg, **kw: (
            seen.append(("pf", cfg.motion_sigma_ang, cfg.icp_prior_sigma_theta, cfg.motion_sigma_pos)) or real_update(*a, cfg=cfg, **kw)))
        m = ParticleFilterMapper(MhmapConfig(filter=FilterConfig(n_particles=4)), np.random.default_rng(0))
    else:
        m = JunctionMapper(MhmapConfig())
    m.set_origin(np.asarray(exp.meta["start"], float))
    nodes = []
    for r in exp.nodes:
        n0 = len(seen)
        m.add_node(r, _stand_in_sensed(r))
        nodes += [r.node] * (len(seen) - n0)
    assert seen, "no motion fit was made"
    p, f = LocalizeConfig(), FilterConfig()
    for node, (what, a, b, c) in zip(nodes, seen):
        k = 2.0 if node < 4 else 1.0
        # heading terms ×k, position terms unchanged
        want = (p.motion_gate_theta * k, p.prior_sigma_theta * k, p.motion_gate) if what == "fit" else \
            (f.motion_sigma_ang * k, f.icp_prior_sigma_theta * k, f.motion_sigma_pos)
        assert (a, b, c) == pytest.approx(want), (node, what)
    assert {n < 4 for n in nodes} == {True, False}       # both kinds of node were fitted


def test_fit_gain_follows_the_nodes_heading_sigma():
    """K = σθ² / (σθ² + σ_fit²): 4/5 at the nominal σ (σ_fit = 0.01 rad), 0 with exact odometry,
    16/17 at twice the nominal σ; σ_fit 0 gives the fit alone; a bad σ_fit is refused by name."""
    from mhmap.mapping.motion_noise import fit_gain
    cfg = MhmapConfig()
    rec = NodeRecord(node=5, sweep="front", action="f", rest_phi=np.zeros(39), snapshots=np.zeros((1, 39)),
                     snapshot_poses=np.zeros((1, 3)), motion=np.zeros(3), extra={})
    assert fit_gain(rec, cfg) == pytest.approx(0.8)       # no σ recorded: the nominal one
    rec.extra["motion_sigma"] = [0.0, 0.0, 0.0]
    assert fit_gain(rec, cfg) == 0.0                      # not clamped: exact odometry is kept
    rec.extra["motion_sigma"] = [0.06, 0.02, 0.04]
    assert fit_gain(rec, cfg) == pytest.approx(16 / 17)
    alone = dataclasses.replace(cfg, mapping=dataclasses.replace(
        cfg.mapping, localize=dataclasses.replace(cfg.mapping.localize, fit_sigma_theta=0.0)))
    assert fit_gain(rec, alone) == 1.0
    bad = dataclasses.replace(cfg, mapping=dataclasses.replace(
        cfg.mapping, localize=dataclasses.replace(cfg.mapping.localize, fit_sigma_theta=-0.1)))
    with pytest.raises(MotionNoiseError, match="fit_sigma_theta"):
        fit_gain(rec, bad)


def test_blend_pose_weighs_fit_against_prediction():
    from mhmap.filter.placement import blend_pose
    pred = np.array([1.0, 2.0, 3.1])
    fit = np.array([1.2, 1.8, -3.1])                     # +0.083 rad across the ±π seam
    out = blend_pose(pred, fit, 0.5)
    assert out[:2] == pytest.approx([1.1, 1.9])
    assert out[2] == pytest.approx(3.1 + 0.5 * (2 * math.pi - 6.2))
    assert blend_pose(pred, fit, 0.0) == pytest.approx(pred)
    assert blend_pose(pred, fit, 1.0) is not None and np.array_equal(blend_pose(pred, fit, 1.0), fit)


def test_exact_odometry_keeps_its_straight_map():
    """With exact odometry (σ 0 recorded) a front node's motion fit no longer moves it off the
    prediction: on a seeded straight pipe every fitted node of the pf map stays within 1 mm and
    0.001 rad of its true pose relative to the start (the fits alone put them centimetres off)."""
    from mhmap.filter.mapper import ParticleFilterMapper
    from mhmap.sensing.pipeline import SpatialSensor
    from sim.synthetic import SyntheticSource
    exp = SyntheticSource("straight", seed=4, motion_noise=np.zeros(3)).run("forward", max_nodes=12)
    cfg = MhmapConfig(filter=FilterConfig(n_particles=8))
    cfg = dataclasses.replace(cfg, mapping=dataclasses.replace(cfg.mapping, relocalize=False))   # the motion fit alone
    sensor = SpatialSensor(cfg)
    errs = {}
    for name, c in (("blend", cfg), ("fit alone", dataclasses.replace(cfg, mapping=dataclasses.replace(
            cfg.mapping, localize=dataclasses.replace(cfg.mapping.localize, fit_sigma_theta=0.0))))):
        m = ParticleFilterMapper(c, np.random.default_rng(0))
        m.set_origin(np.asarray(exp.meta["start"], float))
        for r in exp.nodes:
            m.add_node(r, sensor.process(r))
        est = m.poses
        tru = np.array([r.truth_gpac_pose for r in exp.nodes])
        e0 = est[0] - tru[0]                              # the start's own alignment error
        errs[name] = max(abs(float(((est[i] - tru[i] - e0)[2] + math.pi) % (2 * math.pi) - math.pi))
                         for i in range(len(exp.nodes)))
    assert errs["blend"] < 1e-3 < 5e-3 < errs["fit alone"], errs


def test_exact_odometry_relocalized_nodes_stay_put():
    """The relocalization (8.10) is weighed by the same fit gain: with exact odometry and the
    relocalization on, every node of a seeded straight pf map keeps its true heading within
    1e-3 rad and its position within 3 cm (taken whole, the relocalizations turned the map by
    0.017 rad and moved nodes 8 cm)."""
    from mhmap.filter.mapper import ParticleFilterMapper
    from mhmap.sensing.pipeline import SpatialSensor
    from sim.synthetic import SyntheticSource
    exp = SyntheticSource("straight", seed=4, motion_noise=np.zeros(3)).run("forward", max_nodes=16)
    cfg = MhmapConfig(filter=FilterConfig(n_particles=8))
    assert cfg.mapping.relocalize
    sensor = SpatialSensor(cfg)
    m = ParticleFilterMapper(cfg, np.random.default_rng(0))
    m.set_origin(np.asarray(exp.meta["start"], float))
    for r in exp.nodes:
        m.add_node(r, sensor.process(r))
    d = m.poses - np.array([r.truth_gpac_pose for r in exp.nodes])
    d -= d[0]                                              # the start's own alignment error
    dth = (d[:, 2] + math.pi) % (2 * math.pi) - math.pi
    assert np.max(np.abs(dth)) < 1e-3 and np.max(np.hypot(d[:, 0], d[:, 1])) < 0.03, (dth, d)

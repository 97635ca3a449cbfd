"""Localization on splices (8.10): neighbourhood rule, ICP from spaced initial poses, filter."""
import numpy as np

from mhmap.geometry.poses import compose, inverse, transform_points
from mhmap.mapping.localize import Candidate, LocalizeConfig, best, choose_splices, localize, utility


def L_splice():
    a = np.column_stack([np.linspace(-4, 0, 81), np.zeros(81)])
    t = np.linspace(0, np.pi / 2, 30)[1:]
    arc = np.column_stack([0.8 * np.sin(t), 0.8 - 0.8 * np.cos(t)])
    b = np.column_stack([np.full(60, 0.8), np.linspace(0.85, 3.8, 60)])
    return np.vstack([a, arc, b])


def test_localize_recovers_a_pose_on_a_bend():
    host = L_splice()
    true = np.array([-0.6, 0.0, 0.0])
    curve = transform_points(inverse(true), host[50:110])        # a piece round the bend, own frame
    guess = compose(true, [0.2, 0.05, 0.05])
    cands = localize(curve, guess, [host], params=LocalizeConfig(), spaced=True, allow_extension=False)
    b = best(cands)
    assert b is not None and b.rejected is None
    assert np.hypot(*(b.pose[:2] - true[:2])) < 0.05


def test_neighbourhood_rule_collapses_splices_that_differ_far_away():
    host = L_splice()
    other = np.vstack([host[:100], host[99:100] + np.column_stack([np.linspace(0, 3, 40), np.zeros(40)])])
    # near the far end of the first leg the two splices are identical: one crop
    assert len(choose_splices([host, other], [-3.5, 0.0, 0.0], LocalizeConfig(crop_radius=1.5))) == 1
    # at the bend they differ: both kept
    assert len(choose_splices([host, other], [0.6, 0.3, 0.0], LocalizeConfig(crop_radius=1.5))) == 2


def test_filter_and_motion_gate():
    mk = lambda pos, ang, rej=None: Candidate(np.zeros(3), 0, 0.0, 0.0, 10, 0.9, 0.1, 0.1, pos, ang, "contained",
                                              utility(0.1, 0.9, pos, False), rej)
    near, far, bad = mk(0.05, 0.01), mk(0.5, 0.0), mk(0.0, 0.0, "extension")
    assert best([far, bad]) is far
    assert best([near, far], motion=True) is near
    assert best([far], motion=True) is None
    assert best([bad]) is None




def test_full_pose_frontier_fit_moves_towards_the_true_pose():
    """Frontier motion fit (8.6 prior, extension allowed) in the full (x, y, θ) form: the node's curve runs round the bend and 0.5 m past the map's
    end; from a prediction 4.5 cm / 0.03 rad off, the fit lands within 1.5 cm / 0.012 rad of
    the true pose (the prior pulls it a little towards the prediction), and from the true pose
    it stays there."""
    host = L_splice()
    true = np.array([-0.5, 0.03, 0.02])
    ext = np.column_stack([np.full(10, 0.8), np.linspace(3.85, 4.3, 10)])
    curve = transform_points(inverse(true), np.vstack([host[60:], ext]))
    p = LocalizeConfig()
    for err, tol_xy, tol_th in (([0.04, -0.02, 0.03], 0.015, 0.012), ([0.0, 0.0, 0.0], 0.002, 0.002)):
        pred = compose(true, err)
        b = best(localize(curve, pred, [host[:130]], params=p, spaced=False, allow_extension=True, motion_prior=True),
                 p, motion=True)
        assert b is not None and b.kind == "extending"
        assert np.hypot(*(b.pose[:2] - true[:2])) < tol_xy, b.pose
        assert abs(b.pose[2] - true[2]) < tol_th, b.pose


def test_localization_settings_come_from_the_configuration():
    """MhmapConfig.mapping.localize (8.6 / 8.10 gates and priors) reaches both mappers and loads from a
    partial dictionary such as a run.json's config; an unknown key is refused by name."""
    import dataclasses

    import pytest

    from mhmap.config import MhmapConfig, from_dict
    from mhmap.filter.mapper import ParticleFilterMapper
    from mhmap.mapping.junction import JunctionMapper

    cfg = from_dict(MhmapConfig, {"mapping": {"localize": {"motion_gate_theta": 0.12, "prior_sigma_theta": 0.08}}})
    assert cfg.mapping.localize.motion_gate_theta == 0.12 and cfg.mapping.localize.prior_sigma_theta == 0.08
    assert cfg.mapping.localize.motion_gate == MhmapConfig().mapping.localize.motion_gate   # the rest keep their defaults
    assert JunctionMapper(cfg).params.localize == cfg.mapping.localize
    loc = dataclasses.replace(cfg.mapping.localize, motion_gate=0.2)
    pf = ParticleFilterMapper(dataclasses.replace(cfg, mapping=dataclasses.replace(cfg.mapping, localize=loc)))
    assert pf.loc_params.motion_gate_theta == 0.12 and pf.loc_params.motion_gate == 0.2
    with pytest.raises(ValueError, match="motion_gate_thet"):
        from_dict(MhmapConfig, {"mapping": {"localize": {"motion_gate_thet": 0.1}}})

"""Joints held at their rest angle during a sweep are read once (mhmap.sensing.held_joints)."""
import numpy as np
import pytest

from mhmap.io.experience import NodeRecord
from mhmap.sensing.held_joints import HOLD_K, held_means, joint_sigma, with_held_means
from mhmap.sensing.posture_image import SensingError


def _sweep(rng, sigma, n_snap=40, n_joints=39):
    """A sweep whose first 20 joints hold their rest angles, joints 20–29 turn once by 0.4 rad
    halfway through and the last 9 change at every snapshot; readings with noise σ."""
    rest = rng.uniform(-0.5, 0.5, n_joints)
    true = np.tile(rest, (n_snap, 1))
    true[n_snap // 2:, 20:30] += 0.4
    true[:, 30:] += rng.uniform(-0.6, 0.6, (n_snap, n_joints - 30))
    true[0] = rest                                  # the first snapshot is the rest posture
    noisy = true + rng.normal(0.0, sigma, true.shape)
    return rest, true, noisy


def test_held_readings_become_their_mean_and_moved_ones_stay():
    rng = np.random.default_rng(0)
    sigma = 0.01
    rest, true, noisy = _sweep(rng, sigma)
    snaps, r = held_means(noisy, noisy[0], sigma)
    # still joints: every reading is the mean of the readings, its error ~ σ/√S
    assert np.all(snaps[:, :20] == snaps[0, :20])
    assert np.abs(snaps[0, :20] - rest[:20]).max() < 0.6 * sigma
    assert np.abs(noisy[0, :20] - rest[:20]).max() > 1.5 * sigma   # the single readings were worse
    # the turned joints: held before the turn, untouched after it
    half = len(noisy) // 2
    assert np.all(snaps[:half, 20:30] == snaps[0, 20:30])
    np.testing.assert_array_equal(snaps[half:, 20:30], noisy[half:, 20:30])
    # the rest posture is the held mean too
    np.testing.assert_array_equal(r[:30], snaps[0, :30])
    # inputs unchanged
    assert not np.shares_memory(snaps, noisy)


def test_moving_joints_are_not_snapped():
    rng = np.random.default_rng(1)
    sigma = 0.01
    rest, true, noisy = _sweep(rng, sigma)
    snaps, _ = held_means(noisy, noisy[0], sigma)
    moved = np.abs(true[:, 30:] - rest[30:]) > 2 * HOLD_K * sigma
    assert moved.sum() > 200
    np.testing.assert_array_equal(snaps[:, 30:][moved], noisy[:, 30:][moved])


def test_no_sigma_leaves_the_record_as_it_is():
    rng = np.random.default_rng(2)
    rest, true, noisy = _sweep(rng, 0.0)
    rec = NodeRecord(0, "front", "0", noisy[0], noisy, np.zeros((len(noisy), 3)), np.zeros(3))
    assert with_held_means(rec) is rec
    rec.extra["joint_sigma"] = 0.0
    assert with_held_means(rec) is rec
    rec.extra["joint_sigma"] = 0.01
    out = with_held_means(rec)
    assert out is not rec and out.snapshots.shape == rec.snapshots.shape
    np.testing.assert_array_equal(rec.snapshots, noisy)                 # the record is not changed


@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf"), "loud", [0.01]])
def test_bad_sigma_refused_with_the_node(bad):
    rec = NodeRecord(7, "back", "0", np.zeros(39), np.zeros((2, 39)), np.zeros((2, 3)), np.zeros(3),
                     extra={"joint_sigma": bad})
    with pytest.raises(SensingError, match="node 7.*joint_sigma"):
        joint_sigma(rec)


def test_shape_mismatch_refused():
    with pytest.raises(SensingError, match="shape"):
        held_means(np.zeros((3, 5)), np.zeros(4), 0.01)


def test_synthetic_source_records_its_joint_sigma():
    from sim.synthetic import SyntheticSource
    exp = SyntheticSource("straight", seed=1, joint_noise=0.01).run("forward", max_nodes=2)
    assert all(r.extra["joint_sigma"] == 0.01 for r in exp.nodes)
    nominal = SyntheticSource("straight", seed=1).run("forward", max_nodes=2)
    assert all(r.extra["joint_sigma"] == 0.0 for r in nominal.nodes)


class _Seen(Exception):
    pass


class _CapturingSensor:
    """Stops the loop at the first node it is given to sense, carrying that record."""

    def process(self, rec):
        raise _Seen(rec)


def _noisy_record():
    rng = np.random.default_rng(3)
    rest, true, noisy = _sweep(rng, 0.01)
    return NodeRecord(0, "front", "0", noisy[0], noisy, np.zeros((len(noisy), 3)), np.zeros(3),
                      extra={"joint_sigma": 0.01})


def test_both_brain_loops_sense_the_held_means(tmp_path):
    from mhmap.body import Felt
    from mhmap.explore.explorer import Explorer
    from mhmap.io.experience import Experience
    from mhmap.pipeline import MappingPipeline
    raw = _noisy_record()
    want, want_rest = held_means(raw.snapshots, raw.rest_phi, 0.01)
    # the mapping pipeline over a recorded experience
    exp = Experience([raw], {"world": "straight", "start": [0.0, 0.0, 0.0]})
    with pytest.raises(_Seen) as seen:
        MappingPipeline(mapper_kind="pf", sensor=_CapturingSensor()).run(exp, tmp_path / "run", progress=False)
    np.testing.assert_array_equal(seen.value.args[0].snapshots, want)
    np.testing.assert_array_equal(seen.value.args[0].rest_phi, want_rest)
    # the explorer's online loop; the experience it keeps is the raw one
    ex = Explorer(body=None, mapper=None, sensor=_CapturingSensor())
    with pytest.raises(_Seen) as seen:
        ex.absorb(Felt("ok", [raw]))
    np.testing.assert_array_equal(seen.value.args[0].snapshots, want)
    np.testing.assert_array_equal(raw.snapshots, _noisy_record().snapshots)

"""Seeded tests of the filter's map-independent parts: resampling + ESS, the branch grid,
deterministic joblib evaluation, population records."""
import json

import numpy as np
import pytest

from mhmap.filter import branches as B
from mhmap.filter import parallel as P
from mhmap.filter import resampling as R
from mhmap.filter.population import PopulationLog, load_population


# ---------------------------------------------------------------- resampling

def test_ess_bounds():
    assert R.effective_sample_size(np.ones(40)) == pytest.approx(40.0)
    w = np.zeros(40)
    w[3] = 1.0
    assert R.effective_sample_size(w) == pytest.approx(1.0)
    assert R.effective_sample_size([1, 1, 0, 0]) == pytest.approx(2.0)


def test_systematic_resampling_preserves_weights_in_expectation():
    rng = np.random.default_rng(7)
    w = rng.random(20) ** 3
    w /= w.sum()
    counts = np.zeros(20)
    trials = 4000
    for _ in range(trials):
        idx = R.systematic_resample(w, rng)
        counts += np.bincount(idx, minlength=20)
    freq = counts / (trials * 20)
    assert np.max(np.abs(freq - w)) < 0.004
    # low variance: each particle is copied floor(N w) or ceil(N w) times
    idx = R.systematic_resample(w, rng)
    c = np.bincount(idx, minlength=20)
    assert np.all(c >= np.floor(20 * w) - 1e-9) and np.all(c <= np.ceil(20 * w) + 1e-9)


def test_resample_only_below_threshold():
    rng = np.random.default_rng(0)
    even = R.maybe_resample(np.ones(10), rng, 0.5)
    assert not even.resampled and np.array_equal(even.indices, np.arange(10))
    skew = np.r_[np.ones(1) * 100, np.ones(9)]
    out = R.maybe_resample(skew, rng, 0.5)
    assert out.ess < 5 and out.resampled
    assert np.allclose(out.weights, 0.1)
    assert np.sum(out.indices == 0) >= 8


def test_log_weights_and_bad_input():
    w = R.normalize_log_weights([0.0, -np.inf, np.log(3.0)])
    assert np.allclose(w, [0.25, 0.0, 0.75])
    assert np.allclose(R.normalize_log_weights([-np.inf, -np.inf]), 0.5)
    with pytest.raises(R.WeightError):
        R.effective_sample_size([0.0, 0.0])
    with pytest.raises(R.WeightError):
        R.systematic_resample([1.0, np.nan], np.random.default_rng(0))
    with pytest.raises(R.WeightError):
        R.maybe_resample([1.0], np.random.default_rng(0), 1.5)


# ---------------------------------------------------------------- branch grid

def test_branch_grid_deduplicates_and_evaluates_once():
    rng = np.random.default_rng(3)
    arcs = 2.0 + rng.normal(0, 0.08, size=40)          # 40 particles near u' = 2 m
    g = B.make_grid(child=1, parent=0, branch_arcs=arcs, parent_length=5.0, bin_width=0.1, n_bins=11)
    assert g.bins.shape == (40, 11)
    assert len(g.unique) < 40 * 11 and len(g.unique) <= 51
    assert np.array_equal(g.unique[g.inverse], g.bins)
    calls = []

    def score(a):
        calls.append(a)
        return max(0.0, 1.0 - abs(a - 2.05) / 0.5)

    s = g.evaluate(score)
    assert len(calls) == len(g.unique) == len(set(np.round(calls, 9)))
    assert g.n_evaluations == len(g.unique)
    assert s.shape == g.unique.shape
    assert g.best_bin() in (20, 21)
    p = g.row_probabilities()
    assert np.allclose(p.sum(axis=1), 1.0)
    arcs_u, belief = g.belief()
    assert belief.sum() == pytest.approx(1.0)
    assert abs(arcs_u[np.argmax(belief)] - 2.05) <= 0.1


def test_branch_grid_window_stays_on_parent():
    g = B.make_grid(2, 0, [0.0, 0.02, 4.99], parent_length=5.0, bin_width=0.1, n_bins=11)
    assert g.bins.min() == 0 and g.bins.max() == 50
    assert all(len(set(r)) == 11 for r in g.bins.tolist())
    assert g.bins.tolist() == [list(range(0, 11)), list(range(0, 11)), list(range(40, 51))]   # shifted inside
    mid = B.windows([7, 25], 11, 50)
    assert mid.tolist() == [list(range(2, 13)), list(range(20, 31))]                      # centred
    short = B.make_grid(2, 0, [0.1], parent_length=0.3, bin_width=0.1, n_bins=11)
    assert set(short.unique.tolist()) == {0, 1, 2, 3}
    assert short.bins.tolist() == [[0, 0, 0, 0, 0, 1, 2, 3, 3, 3, 3]]                     # every bin, ends repeated
    with pytest.raises(B.BranchGridError):
        B.make_grid(2, 0, [np.nan], 5.0, 0.1)
    with pytest.raises(B.BranchGridError):
        B.make_grid(2, 0, [1.0], 5.0, 0.0)


def test_second_observation_concentrates_belief_and_select():
    arcs = np.linspace(1.0, 3.0, 40)                   # wide spread of particle branch arcs
    g = B.make_grid(1, 0, arcs, 5.0, 0.1, 11)
    g.evaluate(lambda a: 1.0 + 0.0 * a)                # first observation: uninformative
    _, b1 = g.belief()
    g.evaluate(lambda a: float(np.exp(-0.5 * ((a - 2.5) / 0.1) ** 2)))   # second: consistent site 2.5
    _, b2 = g.belief()
    assert b2.max() > 3 * b1.max()
    lik = g.particle_likelihood()
    assert lik[np.argmin(abs(arcs - 2.5))] == pytest.approx(1.0)
    assert lik[0] < 1e-6                               # window around 1.0 m lacks the site
    keep = g.select(np.argsort(-lik)[:5])
    assert keep.n_particles == 5 and keep.scores is not None
    assert np.array_equal(keep.unique[keep.inverse], keep.bins)
    rec = keep.to_record()
    json.dumps(rec)


def test_branch_score():
    assert B.branch_score(0, np.inf, 0.2) == 0.0
    assert B.branch_score(10, 0.0, 0.2) == 10.0
    assert B.branch_score(10, 0.1, 0.2) == pytest.approx(5.0)


# ---------------------------------------------------------------- parallel

def test_strided_shares_cover_every_item_once_for_any_n_jobs():
    for k in (1, 2, 3):
        seen = np.zeros(13, int)

        def share(first, step):
            seen[first::step] += 1
        P.run_strided(share, k)
        assert seen.tolist() == [1] * 13
    with pytest.raises(ValueError):
        P.run_strided(lambda first, step: None, 0)


def test_an_error_in_a_helper_share_is_raised_after_every_share_finished():
    done = []

    def share(first, step):
        if first == 1:
            raise RuntimeError("share 1 failed")
        done.append(first)
    with pytest.raises(RuntimeError, match="share 1 failed"):
        P.run_strided(share, 2)
    assert done == [0]


# ---------------------------------------------------------------- population

def test_population_log_roundtrip(tmp_path):
    log = PopulationLog(tmp_path)
    log.append({"node": 0, "weights": np.array([0.5, 0.5]), "ess": np.float64(2.0), "x": float("inf")})
    log.append({"node": 1, "weights": [1.0], "resampled": np.bool_(True)})
    recs = load_population(tmp_path)
    assert [r["node"] for r in recs] == [0, 1]
    assert recs[0]["weights"] == [0.5, 0.5] and recs[0]["x"] == "inf" and recs[1]["resampled"] is True
    with pytest.raises(ValueError):
        log.append({"weights": []})
    with pytest.raises(FileNotFoundError):
        load_population(tmp_path / "nope")


def test_chosen_bin_prior_keeps_flat_scores_at_the_divergence_point():
    """A nearly flat overlap score over a window clipped at the parent's end (T_side s0, node 8)
    must not move the branch away from the particle's own branch point; a peaked score within ~2σ wins."""
    import dataclasses

    from mhmap.config import MhmapConfig
    from mhmap.filter.mapper import ParticleFilterMapper

    cfg = MhmapConfig()
    pf = ParticleFilterMapper(cfg, np.random.default_rng(0))
    g = B.make_grid_from_bins(1, 0, B.windows([69], 11, 70), 0.1, 7.0)   # window 60..70, centre 69
    assert g.bins[0].tolist() == list(range(60, 71))
    flat = np.array([0.080, 0.082, 0.086, 0.095, 0.098, 0.096, 0.096, 0.093, 0.095, 0.092, 0.086])
    g.scores = flat
    assert g.best_bin(0) == 64                       # the overlap alone: 0.5 m back
    assert pf._chosen_bin(g, 0, 69) == 69            # with the prior: at the divergence point
    peaked = flat.copy()
    peaked[6] = 5.0                                  # a clear overlap peak at bin 66, 0.3 m (2σ) back
    g.scores = peaked
    assert pf._chosen_bin(g, 0, 69) == 66
    off = ParticleFilterMapper(dataclasses.replace(cfg, filter=dataclasses.replace(cfg.filter, branch_prior_sigma=0.0)),
                               np.random.default_rng(0))
    g.scores = flat
    assert off._chosen_bin(g, 0, 69) == 64           # 0 switches the prior off


def test_population_record_line_rounds_and_names_non_finite_values():
    """The record's JSON: floats rounded to 6 decimals whether Python or numpy, NaN as null,
    ±inf as strings, tuples and arrays as lists, keys sorted — the same bytes on every path."""
    from mhmap.filter.population import record_line
    rec = {"b": 1.23456789, "a": [float("nan"), float("inf"), -float("inf")],
           "n": np.float64(2.0000004), "f": np.float32(0.5), "t": (True, np.bool_(False), 3, np.int64(4)),
           "arr": np.array([1.0, np.nan]), "d": {1: None, "s": "x"}}
    assert record_line(rec) == ('{"a":[null,"inf","-inf"],"arr":[1.0,null],"b":1.234568,'
                                '"d":{"1":null,"s":"x"},"f":0.5,"n":2.0,"t":[true,false,3,4]}')

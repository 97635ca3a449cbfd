"""``mhmap bench growth --quick`` runs end to end and prints its table and picture path."""
from types import SimpleNamespace

import numpy as np
import pytest

from sim.bench.growth import growth_ratio, network


def test_network_has_the_requested_arms():
    w, length = network(n_arms=3, arm=2.0)
    assert length == (2.0 + 5.0 * 2 + 3.0 + 5.0) + 3 * 2.0
    assert w.name.startswith("growth_3arms")


def test_peak_ratio_takes_the_costliest_block():
    from sim.bench.growth import peak_ratio
    s = np.ones(150)
    s[60:90] = 3.0
    assert peak_ratio(s) == 3.0 and np.isnan(peak_ratio(np.ones(80)))


def test_growth_ratio_needs_90_nodes():
    assert np.isnan(growth_ratio(np.ones(60)))
    s = np.concatenate([np.ones(60), np.full(40, 2.0)])
    assert growth_ratio(s) == 2.0


@pytest.mark.slow
def test_bench_growth_quick(capsys, tmp_path):
    from sim.bench.growth import main
    assert main(SimpleNamespace(quick=True, particles=8, out=str(tmp_path))) == 0
    out = capsys.readouterr().out
    assert "nodes" in out and "update [s]" in out and "picture:" in out
    assert "8 particles" in out and "peak resident memory:" in out
    assert (tmp_path / "growth.png").exists() and (tmp_path / "population.jsonl").exists()
    png = out.strip().splitlines()[-1].split("picture: ")[1]
    from pathlib import Path
    assert Path(png).stat().st_size > 0


def test_replayed_costs_time_each_block_from_its_pickle():
    from mhmap.config import MhmapConfig
    from mhmap.config_io import apply_overrides
    from sim.bench.growth import replayed_costs
    from sim.synthetic import SyntheticSource
    w, _ = network(n_arms=1, arm=2.0)
    exp = SyntheticSource(w, seed=0).run("explore", max_nodes=16)
    early, late = replayed_costs(apply_overrides(MhmapConfig(), 8), exp, [(3, 6), (12, 16)], repeats=2)
    assert early.shape == (3,) and late.shape == (4,)
    assert np.all(np.isfinite(early)) and np.all(early > 0) and np.all(late > 0)
    with pytest.raises(ValueError, match="repeats"):
        replayed_costs(apply_overrides(MhmapConfig(), 8), exp, [(3, 6)], repeats=0)


def test_bench_growth_refuses_negative_repeats():
    from sim.bench.growth import main
    with pytest.raises(SystemExit, match="repeats"):
        main(SimpleNamespace(quick=True, particles=8, out=None, repeats=-1))


def test_live_hypotheses_counts_each_nodes_alive_maps():
    from sim.bench.growth import live_hypotheses
    recs = [{"hypotheses": [{"id": 0}]}, {"hypotheses": [{"id": 0}, {"id": 3}]}, {}]
    assert live_hypotheses(recs).tolist() == [1.0, 2.0, 1.0]

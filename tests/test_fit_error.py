"""experiments.fit_error: the fits' own heading error on a map of the true poses."""
import numpy as np

from experiments.fit_error import fit_errors, summary
from mhmap.config import MhmapConfig


def test_fit_error_rows_on_exact_straight_pipe():
    import sim.synthetic as synthetic
    exp = synthetic.SyntheticSource("straight", seed=0, motion_noise=np.zeros(3)).run(max_nodes=14)
    rows = fit_errors(exp, MhmapConfig())
    moving = [r for r in exp.nodes[1:] if r.action != "0"]
    assert [r["node"] for r in rows] == [int(r.node) for r in moving]
    assert all(r["odometry"] == 0.0 for r in rows)             # exact odometry: the prediction is the truth
    assert all(r["motion"] is not None for r in rows)           # every fit accepted on a true map
    # a fit on a perfect map is right to within the sensing's bias (about 0.01 rad, generalize.md)
    assert max(abs(r["motion"]) for r in rows) < 0.02
    s = summary(rows)
    assert s["nodes"] == len(rows) and s["odometry"]["sd"] == 0.0
    assert s["motion_extending"]["n"] + s["motion_contained"]["n"] == len(rows)


def test_fit_error_plots_one_nodes_fit(tmp_path):
    import sim.synthetic as synthetic
    exp = synthetic.SyntheticSource("straight", seed=0, motion_noise=np.zeros(3)).run(max_nodes=10)
    node = [int(r.node) for r in exp.nodes[1:] if r.action != "0"][2]
    out = tmp_path / "fit.png"
    rows = fit_errors(exp, MhmapConfig(), plot=(node, out))
    assert rows[-1]["node"] == node                      # stopped at the plotted node
    assert out.stat().st_size > 10_000

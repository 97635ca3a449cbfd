"""The evaluator's two readings: strict (the map where it lies) and aligned (after the rigid fit of
the believed node poses to the true ones)."""
import csv
import json
import math

import numpy as np
import pytest

from mhmap.io.run_dir import TRAJECTORY_COLUMNS
from mhmap.geometry.poses import transform_points
from sim.evaluate import evaluate, rigid_fit
from sim.truth import truth_of
from sim.worlds import load_world


def test_rigid_fit_recovers_a_rotation_and_translation():
    rng = np.random.default_rng(3)
    p = rng.normal(size=(30, 2)) * 4.0
    f = np.array([0.4, -0.3, 0.08])
    np.testing.assert_allclose(rigid_fit(p, transform_points(f, p)), f, atol=1e-12)
    np.testing.assert_allclose(rigid_fit(p[:1], p[:1] + 1.0), np.zeros(3))      # too few points


def _run(tmp_path, world: str, drift: np.ndarray):
    """A run whose map is the true centreline and whose node poses are the true ones, both moved
    rigidly by ``drift`` about the world origin (a heading error made at the start)."""
    tr = truth_of(load_world(world))
    line = tr.centreline_points()
    true = line[::25]
    (tmp_path / "map.json").write_text(json.dumps(
        {"frame": "world", "skeletons": [{"polylines": [transform_points(drift, line).tolist()]}], "junctions": []}))
    est = transform_points(drift, true)
    with open(tmp_path / "trajectory.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=TRAJECTORY_COLUMNS)
        w.writeheader()
        for i, (e, t) in enumerate(zip(est, true)):
            w.writerow({"node": i, "action": "f", "sweep": "front", "est_x": e[0], "est_y": e[1], "est_theta": drift[2],
                        "true_x": t[0], "true_y": t[1], "true_theta": 0.0})
    return tmp_path


def test_a_rotated_map_fails_strict_and_passes_aligned(tmp_path):
    r = evaluate(_run(tmp_path, "straight", np.array([0.0, 0.0, 0.06])), "straight")
    assert r["coverage"] < 0.9 and r["ate"] > 0.15                      # 0.06 rad over 13 m of pipe
    assert r["aligned_coverage"] == 1.0 and r["aligned_topology_ok"]
    assert r["aligned_centreline_error"] < 0.01 and r["aligned_ate"] < 1e-6
    assert math.isclose(r["alignment"][2], -0.06, abs_tol=1e-4)


def test_an_exact_map_reads_the_same_both_ways(tmp_path):
    r = evaluate(_run(tmp_path, "T_side_junction", np.zeros(3)), "T_side_junction")
    assert r["coverage"] == r["aligned_coverage"] == 1.0
    assert r["centreline_error"] == r["aligned_centreline_error"]
    assert np.allclose(r["alignment"], 0.0, atol=1e-6)


def test_aligned_reading_rescores_an_exploration_table(tmp_path, capsys):
    from experiments.aligned_reading import main
    run = tmp_path / "explore_straight_s0"
    run.mkdir()
    _run(run, "straight", np.array([0.0, 0.0, 0.06]))
    (tmp_path / "rows.jsonl").write_text(json.dumps({"kind": "explore", "world": "straight", "seed": 0}) + "\n")
    assert main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| straight | 1 | 0 | 1 |" in out and "Pass only when aligned (1): straight s0" in out
    with pytest.raises(SystemExit):
        main([str(tmp_path / "missing")])

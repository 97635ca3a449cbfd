"""experiments.along_error: the odometer's and the mapper's shares of the along-pipe error."""
import csv

import numpy as np
import pytest

from experiments.along_error import along_rows, main
from mhmap.geometry.poses import compose


def _run_dir(tmp_path, motion_noise):
    """A dead-reckoned straight-pipe run: the estimate is the recorded odometry composed from
    the true start, so the mapper's share is zero by construction."""
    import sim.synthetic as synthetic
    exp = synthetic.SyntheticSource("straight", seed=3, motion_noise=np.asarray(motion_noise)).run(max_nodes=20)
    exp.save(tmp_path / "experience.npz")
    est = [np.asarray(exp.nodes[0].truth_gpac_pose, float)]
    for r in exp.nodes[1:]:
        est.append(compose(est[-1], r.motion))
    with open(tmp_path / "trajectory.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["node", "action", "sweep", "est_x", "est_y", "est_theta", "true_x", "true_y", "true_theta"])
        for r, e in zip(exp.nodes, est):
            w.writerow([r.node, r.action, r.sweep, *e, *r.truth_gpac_pose])
    return tmp_path


def test_along_noise_alone_is_the_odometers_share_and_the_pose_error(tmp_path):
    rows = along_rows(_run_dir(tmp_path, (0.03, 0.0, 0.0)))
    assert len(rows) > 5 and all(r["action"] != "0" for r in rows)
    assert max(abs(r["mapper_along"]) for r in rows) < 1e-9        # dead reckoning: the mapper added nothing
    assert abs(rows[-1]["odometer_along"]) > 0.01                   # the noise is there
    # along a straight pipe (x) the pose error along x is the summed along error
    for r in rows:
        assert r["err_x"] == pytest.approx(r["odometer_along"], abs=0.01)


def test_exact_odometry_has_no_along_error(tmp_path, capsys):
    d = _run_dir(tmp_path, (0.0, 0.0, 0.0))
    assert max(abs(r["odometer_along"]) for r in along_rows(d)) < 1e-6
    assert main([str(d), "--every", "2"]) == 0
    assert "odometer along" in capsys.readouterr().out


def test_a_trajectory_that_does_not_match_the_experience_is_refused(tmp_path):
    d = _run_dir(tmp_path, (0.0, 0.0, 0.0))
    lines = (d / "trajectory.csv").read_text().splitlines()
    (d / "trajectory.csv").write_text("\n".join(lines[:-3]) + "\n")
    with pytest.raises(ValueError, match="trajectory.csv"):
        along_rows(d)

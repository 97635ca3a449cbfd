"""`mhmap sense --source bullet` on the shortest Bullet experience: the initial anchor and its
front and back sweeps (no gait step), sensed and placed by the true pose in the straight pipe."""
import argparse
import json

import numpy as np
import pytest

import pybullet  # noqa: F401  (a missing body is a failure, not a skip)


@pytest.mark.bullet
def test_bullet_sweeps_sensed_near_the_true_centreline(tmp_path):
    from experiments.sensing_bullet import evaluate
    from mhmap.io.experience import Experience
    from sim.commands.sense import run

    args = argparse.Namespace(world="straight", seed=0, out=str(tmp_path), source="bullet", steps=0, no_pictures=False)
    assert run(args) == 0
    doc = json.loads((tmp_path / "curves.json").read_text())
    nodes = doc["nodes"]
    assert [n["sweep"] for n in nodes] == ["front", "back"]
    assert doc["meta"]["source"] == "bullet" and doc["meta"]["initial_anchor"] == "ok"
    assert sorted(p.name for p in (tmp_path / "pictures").iterdir()) == ["node_0000.png", "node_0001.png"]
    for n in nodes:
        assert n["status"] == "ok" and n["leaves"] == 2 and len(n["curves"]) == 1
        pts = np.asarray(n["curves"][0])
        assert np.ptp(pts[:, 0]) > 3.5                 # along the pipe (x), most of the 6 m body
        assert np.abs(pts[:, 1]).max() < 0.35          # inside the 0.4 m pipe give or take the tips
        assert "snapshot_pose_error" in n

    exp = Experience.load(tmp_path / "experience.npz")
    from sim.worlds import load_world
    rows = evaluate(load_world("straight"), exp)
    for m in rows:
        assert m["snaps"] == 35                        # 5 curls x 7 transitions (section 5.13)
        assert m["swept_len"] > 1.0                    # the sweep left the body's footprint
        assert m["reach"] > 0.15                       # ... and reached (near) the wall
        assert m["span"] > 0.9
        # placed by the true snapshot poses, or by the anchored half laid onto the rest posture
        # (joint angles only), the curve lies within the 0.05 m of the centreline
        assert m["d_true_pose"] < 0.05 and m["d_anchor"] < 0.05
        assert m["pose_err_anchor"] < 0.03
        # the brain's reference-pose snapshot poses are worse (the jump reported in issue 4)
        assert m["d_mean"] < 0.15

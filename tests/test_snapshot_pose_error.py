"""experiments.snapshot_pose_error: the snapshot poses' worst error against the recorded truth,
grouped by the move before the node and the half swept."""
import numpy as np

from experiments.snapshot_pose_error import node_errors, table, worst_error
from mhmap.config import RobotConfig
from mhmap.io.experience import Experience, NodeRecord


def _node(k, action, sweep, shift):
    r = RobotConfig()
    rest = np.zeros(r.n_joints)
    snaps = np.repeat(rest[None, :], 3, axis=0)           # nothing moves: stabilization keeps the poses
    poses = np.zeros((3, 3))
    truth = poses + np.array([shift, 0.0, 0.0])
    return NodeRecord(k, sweep, action, rest, snaps, poses, np.zeros(3),
                      extra={"true_snapshot_poses": truth.tolist()})


def test_errors_are_read_against_the_truth_and_grouped_by_move_and_half():
    exp = Experience([_node(0, "0", "front", 0.0), _node(1, "b", "back", 0.1), _node(2, "0", "front", 0.0)])
    rows = node_errors(exp)
    assert [(r["move"], r["sweep"]) for r in rows] == [("s", "front"), ("b", "back"), ("b", "front")]
    assert rows[1]["recorded"] == (0.1, 0.0) and abs(rows[1]["stabilized"][0] - 0.1) < 1e-9
    assert rows[0]["recorded"] == (0.0, 0.0)
    md = table(rows)
    assert "| b | back | 1 | 0.100 / 0.100 |" in md


def test_worst_error_wraps_the_heading():
    e = worst_error([[0.0, 0.0, 3.1]], [[0.0, 0.3, -3.1]])
    assert abs(e[0] - 0.3) < 1e-12 and abs(e[1] - (2 * np.pi - 6.2)) < 1e-9

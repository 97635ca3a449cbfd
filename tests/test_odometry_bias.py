"""experiments.odometry_bias: the odometer's systematic error from recorded truth."""
import numpy as np

from experiments.odometry_bias import step_errors, table
from mhmap.geometry.poses import compose
from mhmap.io.experience import Experience, NodeRecord


def _node(k, action, sweep, motion, truth, cls=None):
    return NodeRecord(node=k, sweep=sweep, action=action, rest_phi=np.zeros(39), snapshots=[np.zeros(39)],
                      snapshot_poses=[np.zeros(3)], motion=np.asarray(motion, float),
                      truth_gpac_pose=np.asarray(truth, float), extra={} if cls is None else {"step_class": cls})


def test_each_step_is_scored_from_the_previous_step_nodes_truth():
    """The in-place node between two steps carries no motion and its own (moved) truth; the
    step's truth is taken from the previous step node, as the odometer measures it."""
    t0 = np.array([0.0, 0.0, 0.0])
    t1 = np.array([0.05, 0.0, 0.01])                  # the second sweep's node: the body moved
    t2 = compose(t0, [0.5, 0.0, 0.0])
    nodes = [_node(0, "0", "front", [0, 0, 0], t0), _node(1, "0", "back", [0, 0, 0], t1),
             _node(2, "f", "front", [0.52, 0.01, 0.02], t2, "ok"),
             _node(3, "0", "back", [0, 0, 0], compose(t2, [0.04, 0.0, 0.0]), "ok"),
             _node(4, "b", "back", [-0.45, 0.0, 0.03], compose(t2, [-0.5, 0.0, 0.0]), "recovered")]
    errs = step_errors(Experience(nodes, meta={"start": [0, 0, 0]}))
    assert [(d, c) for d, c, _ in errs] == [("f", "ok"), ("b", "recovered")]
    np.testing.assert_allclose(errs[0][2], [0.02, 0.01, 0.02], atol=1e-12)
    np.testing.assert_allclose(errs[1][2], [0.05, 0.0, 0.03], atol=1e-12)
    text = table(errs)
    assert "| f | ok | 1 | +0.0200 / +0.0100 / +0.0200 |" in text

import numpy as np
import pytest

from mhmap.control.fitting import AnchorCurve, chain_angles, chain_points, fit_curve, next_point
from mhmap.geometry.kinematics import segment_poses


def test_fitted_joints_lie_on_curve_with_segment_spacing():
    curve = AnchorCurve((0.15, 0.2), 0.7)
    heads, complete = fit_curve(curve, 30, 0.15)
    assert complete
    pts = chain_points(heads, 0.15)
    assert np.allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), 0.15)
    assert np.all(np.diff(pts[:, 0]) > 0)                     # monotonic in x (t_i < t_{i+1})
    assert np.max(np.abs(pts[:, 1] - curve.y(pts[:, 0]))) < 1e-6
    assert pts[-1, 0] <= curve.x_max + 1e-9


def test_per_period_amplitudes_eq_5_5():
    c = AnchorCurve((0.1, 0.3), 1.0)
    assert c.y(0.25) == pytest.approx(0.1)
    assert c.y(1.25) == pytest.approx(0.3)
    assert c.y(1.0) == pytest.approx(0.0, abs=1e-12)


def test_incomplete_when_too_few_segments():
    curve = AnchorCurve((0.25, 0.25), 0.7, extent=0.875)
    _, complete = fit_curve(curve, 8, 0.15)
    assert not complete
    _, complete = fit_curve(curve, 12, 0.15)
    assert complete


def test_chain_angles_reproduce_fitted_shape_in_kinematics():
    curve = AnchorCurve((0.18, 0.18), 0.7, extent=0.875)
    heads, _ = fit_curve(curve, 10, 0.15)
    ang = chain_angles(heads, forward=True)
    n = len(ang)
    phi = np.zeros(n + 1)
    phi[1:] = ang                    # root joint 1: segment 1 heading 0, chain grows to the head
    poses = segment_poses(phi, 0.15, root=1, root_pose=(-0.15, 0, 0))   # joint 1 at the origin
    assert np.allclose(poses[2:2 + n, 2], heads, atol=1e-9)
    assert np.allclose(poses[2:2 + n, :2], chain_points(heads, 0.15)[:n], atol=1e-9)


def test_backward_chain_is_rotated_copy():
    heads, _ = fit_curve(AnchorCurve((0.18,), 0.7), 10, 0.15)
    f, b = chain_angles(heads, True), chain_angles(heads, False)
    assert np.allclose(f, -b)


def test_next_point_none_beyond_end():
    c = AnchorCurve((0.1,), 0.5)
    assert next_point(c, (0.45, c.y(0.45)), 0.15) is None


def test_bad_period_refused():
    with pytest.raises(ValueError, match="period"):
        AnchorCurve((0.1,), 0.0)


def test_bisection_step_in_plain_floats_gives_numpys_bits():
    """next_point's bisection evaluates the crossing function at one angle with math instead of
    numpy; every value must be the same float as the numpy expression, so fits are unchanged."""
    from mhmap.control.fitting import _g, _g_scalar
    rng = np.random.default_rng(3)
    for _ in range(2000):
        c = AnchorCurve(tuple(rng.uniform(-0.3, 0.3, int(rng.integers(1, 5)))), float(rng.uniform(0.2, 1.5)),
                        phase=float(rng.choice([0.0, np.pi / 2])), sign=float(rng.choice([-1.0, 1.0])))
        px, py, b = float(rng.uniform(-0.5, 3.0)), float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-1.57, 1.57))
        assert float(_g(c, px, py, 0.15, np.float64(b))) == _g_scalar(c, px, py, 0.15, b)

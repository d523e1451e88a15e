import math

import numpy as np
import pytest

from brain.learning.errors import LearningError
from brain.learning.map_quality import align_rigid, precision_recall, trajectory_error
from brain.learning.pose_graph import Factors, compose, inverse, relative, relax, wrap


def test_compose_inverse_and_relative_agree():
    rng = np.random.default_rng(0)
    a = np.column_stack([rng.normal(0, 1000, 50), rng.normal(0, 1000, 50), rng.uniform(-math.pi, math.pi, 50)])
    b = np.column_stack([rng.normal(0, 1000, 50), rng.normal(0, 1000, 50), rng.uniform(-math.pi, math.pi, 50)])
    np.testing.assert_allclose(compose(a, relative(a, b)), b, atol=1e-9)
    np.testing.assert_allclose(compose(a, inverse(a)), np.zeros((50, 3)), atol=1e-9)
    # a step of 500 mm straight ahead from a robot facing +y lands 500 mm further up
    np.testing.assert_allclose(compose([100.0, 200.0, math.pi / 2], [500.0, 0.0, 0.0]), [100.0, 700.0, math.pi / 2],
                               atol=1e-9)


def _square_loop(turn_error_rad: float):
    """Four sides of 1 m with 90 deg turns; odometry believes the turns, the robot
    turned ``turn_error_rad`` less each time."""
    truth, odometry = [np.zeros(3)], [np.zeros(3)]
    for side in range(4):
        for step in range(2):
            truth.append(compose(truth[-1], [500.0, 0.0, 0.0]))
            odometry.append(compose(odometry[-1], [500.0, 0.0, 0.0]))
        truth.append(compose(truth[-1], [0.0, 0.0, math.pi / 2 - turn_error_rad]))
        odometry.append(compose(odometry[-1], [0.0, 0.0, math.pi / 2]))
    return np.array(truth), np.array(odometry)


def test_a_loop_closure_corrects_the_heading_drift_of_odometry():
    truth, _ = _square_loop(0.0)  # the robot drove a closed square...
    n = len(truth)
    steps = relative(truth[:-1], truth[1:])
    steps[:, 2] += np.where(np.abs(steps[:, 2]) > 0.5, math.radians(8.0), 0.0)  # ...odometry read 98 deg turns
    odometry = np.vstack([np.zeros(3)] + [np.zeros(3)] * (n - 1))
    for k in range(1, n):
        odometry[k] = compose(odometry[k - 1], steps[k - 1])
    factors = Factors()
    factors.add(np.arange(n - 1), np.arange(1, n), steps, [20.0, 20.0, math.radians(3.0)], robust=False)
    # the last picture looks like the first: the same spot
    factors.add([0], [n - 1], np.zeros(3), [100.0, 50.0, math.radians(2.0)], robust=True)
    before = trajectory_error(odometry, truth)
    after = trajectory_error(relax(odometry, factors).poses, truth)
    assert before.rmse_mm > 100.0 and before.heading_rmse_deg > 8.0
    assert after.rmse_mm < before.rmse_mm / 3 and after.heading_rmse_deg < 3.0


def test_a_false_loop_closure_is_outvoted_by_robust_weights():
    truth, _ = _square_loop(0.0)
    n = len(truth)
    factors = Factors()
    factors.add(np.arange(n - 1), np.arange(1, n), relative(truth[:-1], truth[1:]), [20.0, 20.0, math.radians(2.0)],
                robust=False)
    factors.add([0], [n - 1], np.zeros(3), [100.0, 50.0, math.radians(2.0)], robust=True)
    factors.add([2], [7], np.zeros(3), [100.0, 50.0, math.radians(2.0)], robust=True)  # two places 1 m apart
    result = relax(truth, factors)
    assert trajectory_error(result.poses, truth).rmse_mm < 60.0
    assert result.inlier.tolist() == [True, False]


def test_relax_needs_a_fixed_pose():
    factors = Factors()
    factors.add([0], [1], [500.0, 0.0, 0.0], [10.0, 10.0, 0.01], robust=False)
    with pytest.raises(LearningError):
        relax(np.zeros((2, 3)), factors, fixed=())


def test_rigid_alignment_recovers_a_known_transform():
    rng = np.random.default_rng(1)
    truth = np.column_stack([rng.uniform(0, 4000, 30), rng.uniform(0, 4000, 30), rng.uniform(-3, 3, 30)])
    transform = np.array([1200.0, -300.0, math.radians(33.0)])
    estimated = compose(inverse(transform), truth)
    np.testing.assert_allclose(align_rigid(estimated, truth), transform, atol=1e-6)
    error = trajectory_error(estimated, truth)
    assert error.rmse_mm < 1e-6 and error.within_step == 1.0


def test_precision_recall_of_a_perfect_and_a_useless_ranking():
    correct = np.array([True, True, False, False])
    *_, perfect = precision_recall(np.array([0.1, 0.2, 0.8, 0.9]), correct)
    *_, inverted = precision_recall(np.array([0.9, 0.8, 0.2, 0.1]), correct)
    assert perfect == pytest.approx(1.0)
    assert inverted < 0.5
    assert float(wrap(3 * math.pi)) == pytest.approx(-math.pi)


def test_wilson_interval_of_all_and_none():
    from brain.experiments import wilson_interval

    low, high = wilson_interval(12, 12)
    assert high == 1.0 and 0.75 < low < 0.76  # 12 of 12 still admits 76 %
    low, high = wilson_interval(0, 20)
    assert low == 0.0 and 0.16 < high < 0.17

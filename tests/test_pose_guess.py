"""The global first guess of a pose graph: headings, then positions, false matches weighed out."""

import math

import numpy as np

from brain.learning.map_quality import trajectory_error
from brain.learning.pose_graph import Factors, compose, relative, relax, wrap
from brain.learning.pose_guess import headings_in_order, initial_guess

SIDE_STEPS = 8  # a lap is a 4 x 4 m square of 500 mm moves and left turns


def _laps(laps: int, seed: int):
    """True poses and odometry of ``laps`` laps around the square; odometry reads
    every turn 6 deg off (standard deviation) and every move 2% off."""
    rng = np.random.default_rng(seed)
    truth, odometry = [np.zeros(3)], [np.zeros(3)]
    for _ in range(laps * 4):
        for _ in range(SIDE_STEPS):
            truth.append(compose(truth[-1], [500.0, 0.0, 0.0]))
            odometry.append(compose(odometry[-1], [500.0 * (1 + rng.normal(0, 0.02)), 0.0, 0.0]))
        truth.append(compose(truth[-1], [0.0, 0.0, math.pi / 2]))
        odometry.append(compose(odometry[-1], [0.0, 0.0, math.pi / 2 + math.radians(rng.normal(0, 6.0))]))
    return np.array(truth), np.array(odometry)


def _graph(truth, odometry, false_pairs=()):
    """Odometry factors, a same-spot factor from every fourth picture of a later lap
    to the first lap's picture there, and ``false_pairs`` claimed to be one spot too."""
    n = len(truth)
    factors = Factors()
    factors.add(np.arange(n - 1), np.arange(1, n), relative(odometry[:-1], odometry[1:]),
                [15.0, 15.0, math.radians(5.0)], robust=False)
    lap = 4 * (SIDE_STEPS + 1)
    later = np.arange(lap, n, 4)
    first = later % lap
    factors.add(first, later, relative(truth[first], truth[later]) * [0, 0, 1],
                [100.0, 200.0, math.radians(6.0)], robust=True)
    for a, b, turn in false_pairs:
        factors.add([a], [b], [0.0, 0.0, turn], [100.0, 200.0, math.radians(6.0)], robust=True)
    return factors


def test_the_guess_finds_the_map_from_drifted_odometry_alone():
    truth, odometry = _laps(laps=5, seed=1)
    factors = _graph(truth, odometry)
    drifted = trajectory_error(odometry, truth)
    guess = initial_guess(odometry, factors)
    guessed = trajectory_error(guess.poses, truth)
    assert drifted.rmse_mm > 700.0 and drifted.heading_rmse_deg > 10.0
    assert guessed.rmse_mm < 80.0 and guessed.heading_rmse_deg < 3.0
    assert guess.inlier.all()
    # Gauss-Newton from the guess refines it further.
    assert trajectory_error(relax(guess.poses, factors).poses, truth).rmse_mm < guessed.rmse_mm


def test_false_matches_lose_their_weight_and_true_ones_keep_it():
    truth, odometry = _laps(laps=4, seed=5)
    rng = np.random.default_rng(7)
    lap = 4 * (SIDE_STEPS + 1)
    # Look-alike doors along a corridor: a picture and one three moves further on
    # in the next lap, facing the same way, claimed one spot; and opposite walls
    # alike: a picture and the one across the square, half a turn apart.
    false_pairs = []
    for _ in range(10):
        side, step = int(rng.integers(0, 4)), int(rng.integers(0, SIDE_STEPS - 3))
        a = int(rng.integers(0, 3)) * lap + side * (SIDE_STEPS + 1) + step
        false_pairs.append((a, a + lap + 3, 0.0))
    for _ in range(4):
        side, step = int(rng.integers(0, 2)), int(rng.integers(0, SIDE_STEPS))
        a = int(rng.integers(0, 3)) * lap + side * (SIDE_STEPS + 1) + step
        false_pairs.append((a, a + lap + 2 * (SIDE_STEPS + 1), 0.0))
    factors = _graph(truth, odometry, false_pairs)
    guess = initial_guess(odometry, factors)
    true_count = int(factors.robust.sum()) - len(false_pairs)
    assert guess.inlier[:true_count].mean() > 0.95
    assert not guess.inlier[true_count:].any()
    assert trajectory_error(guess.poses, truth).rmse_mm < 250.0


def test_fixed_poses_stay_and_an_unconnected_part_keeps_the_reference():
    truth, odometry = _laps(laps=2, seed=1)
    n = len(truth)
    factors = Factors()
    half = n // 2
    factors.add(np.arange(half - 1), np.arange(1, half), relative(truth[:half - 1], truth[1:half]),
                [15.0, 15.0, math.radians(5.0)], robust=False)
    reference = odometry + [300.0, -200.0, 0.1]
    guess = initial_guess(reference, factors, fixed=(0,))
    np.testing.assert_allclose(guess.poses[0], reference[0])
    np.testing.assert_allclose(guess.poses[half:], np.column_stack([reference[half:, :2],
                                                                    np.angle(np.exp(1j * reference[half:, 2]))]),
                               atol=1e-6)
    # the connected half follows its factors: the truth, carried to where pose 0 is held
    expected = compose(reference[0], relative(truth[0], truth[:half]))
    np.testing.assert_allclose(guess.poses[:half, :2], expected[:, :2], atol=1.0)


def test_headings_walked_in_order_keep_the_compass_that_odometry_loses():
    """Ten laps, odometry's turns 6 deg off each: its heading drifts up to 105
    deg from the truth; walked in order and corrected by the matches with the first lap, it
    stays within a few degrees, also where false matches join pictures facing
    half and a quarter turn apart."""
    truth, odometry = _laps(laps=10, seed=1)
    n = len(truth)
    turn = np.zeros(n)
    turn[1:] = relative(odometry[:-1], odometry[1:])[:, 2]
    factors = _graph(truth, odometry, false_pairs=[(40, 200, 0.0), (76, 300, 0.0)])
    robust = factors.robust
    walked = headings_in_order(odometry[:, 2], np.arange(n) > 0, turn, np.full(n, math.radians(6.0)),
                               factors.a[robust], factors.b[robust], factors.z[robust, 2], math.radians(6.0),
                               start_sigma=0.0)
    odometry_error = np.abs(wrap(odometry[:, 2] - truth[:, 2]))
    walked_error = np.abs(wrap(walked - truth[:, 2]))
    assert odometry_error.max() > math.radians(90.0)
    assert walked_error.max() < math.radians(15.0) and np.median(walked_error) < math.radians(3.0)

"""The truth carried into a bent map through its nearest pictures (``TruthFrame``)."""

import math

import numpy as np

from brain.learning.map_quality import align_rigid
from brain.learning.pose_graph import compose, inverse, wrap
from brain.truth_frame import TruthFrame


def _corridor_and_its_bent_map():
    """A 20 m corridor driven east, one picture every 250 mm, and a map of it that bends
    by 30 deg halfway (each picture's pose along an arc)."""
    along = np.arange(0.0, 20000.0, 250.0)
    truth = np.stack([along, np.zeros_like(along), np.zeros_like(along)], axis=1)
    headings = np.clip((along - 10000.0) / 10000.0, 0.0, None) * math.radians(30.0)
    steps = np.stack([250.0 * np.cos(headings), 250.0 * np.sin(headings)], axis=1)
    positions = np.concatenate([[[0.0, 0.0]], np.cumsum(steps[1:], axis=0)])
    return truth, np.column_stack([positions, headings])


def test_a_true_pose_lands_on_the_bent_maps_own_corridor_where_a_rigid_fit_does_not():
    truth, mapped = _corridor_and_its_bent_map()
    frame = TruthFrame(mapped, truth)
    rigid = inverse(align_rigid(mapped, truth))
    for index in (10, 40, 70, 79):
        between = truth[index] + np.array([125.0, 100.0, 0.0])  # between two pictures, 100 mm to one side
        expected = compose(mapped[index], np.array([125.0, 100.0, 0.0]))
        carried = frame.to_map(between)
        assert math.hypot(*(carried[:2] - expected[:2])) < 30.0
        assert abs(wrap(carried[2] - expected[2])) < math.radians(3.0)
    far = compose(rigid, truth[79])
    assert math.hypot(*(far[:2] - mapped[79, :2])) > 500.0  # a rigid fit misses the bent end by a step or more


def test_back_to_the_world_undoes_it():
    truth, mapped = _corridor_and_its_bent_map()
    frame = TruthFrame(mapped, truth)
    pose = np.array([15100.0, -80.0, 0.4])
    back = frame.to_world(frame.to_map(pose))
    assert math.hypot(*(back[:2] - pose[:2])) < 30.0 and abs(wrap(back[2] - pose[2])) < 0.02


def test_where_the_map_holds_a_spot_twice_the_larger_copy_carries_it():
    """Six of the eight pictures nearest a spot put it at one place, two (a fold) 4 m away."""
    rng = np.random.default_rng(3)
    truth = np.column_stack([rng.uniform(-200, 200, 8), rng.uniform(-200, 200, 8), np.zeros(8)])
    mapped = truth.copy()
    mapped[:2, 0] += 4000.0
    carried = TruthFrame(mapped, truth).to_map(np.zeros(3))
    assert math.hypot(carried[0], carried[1]) < 1.0

"""Which training pictures the compass compares when the map is larger than its
budget: those in the cells around the particles (and the global candidates)."""

import numpy as np

from brain.learning.picture_matcher import PlaceIndex


def test_the_place_index_gathers_the_pictures_in_and_around_the_cells_of_a_pose_cloud():
    xs, ys = np.meshgrid(np.arange(0.0, 5000.0, 250.0), np.arange(0.0, 5000.0, 250.0))
    poses = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)])
    index = PlaceIndex(poses, cell_mm=500.0)
    found = index.near(np.array([[1200.0, 1300.0, 0.5], [1100.0, 1400.0, -2.0]]))  # both in cell (2, 2)
    cells = np.floor(poses[found, :2] / 500.0)
    assert set(map(tuple, cells.tolist())) == {(a, b) for a in (1.0, 2.0, 3.0) for b in (1.0, 2.0, 3.0)}
    assert len(found) == 9 * 4  # every picture of those nine cells, once
    assert len(index.near(np.array([[-3000.0, -3000.0, 0.0]]))) == 0  # nothing was taken there
    two = index.near(np.array([[250.0, 250.0, 0.0], [4750.0, 4750.0, 0.0]]))
    assert len(two) == 4 * 4 + 4 * 4  # a corner's four cells at each end of the map

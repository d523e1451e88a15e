"""Which training pictures the compass compares when the map is larger than its
budget (those in the cells around the particles), and where a goal picture's
best matches put the goal."""

import numpy as np

from brain.learning.place_index import PlaceIndex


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


def test_the_place_index_leaves_out_pictures_taken_looking_another_way():
    xs, ys, headings = np.meshgrid(np.arange(0.0, 3000.0, 250.0), np.arange(0.0, 3000.0, 250.0),
                                   np.radians(np.arange(0.0, 360.0, 15.0)))
    poses = np.column_stack([xs.ravel(), ys.ravel(), headings.ravel()])
    index = PlaceIndex(poses, cell_mm=500.0)
    found = index.near(np.array([[1200.0, 1300.0, np.radians(100.0)]]))  # sector 90-135 deg
    turned = np.round(np.degrees(poses[found, 2]))
    assert turned.min() == 45.0 and turned.max() == 165.0  # that sector and the two beside it
    assert len(found) == 9 * 4 * 9  # nine cells, four places each, nine headings of 15 deg
    wrapped = np.round(np.degrees(poses[index.near(np.array([[1200.0, 1300.0, np.radians(-10.0)]])), 2]))
    assert set(wrapped.tolist()) == {270.0, 285.0, 300.0, 315.0, 330.0, 345.0, 0.0, 15.0, 30.0}


def test_the_goal_place_is_where_the_best_matches_were_taken_not_a_look_alike():
    from brain.learning.pose_belief import best_matches_place

    poses = np.array([[1000.0, 1000.0, 0.0], [1100.0, 1000.0, 0.1], [3500.0, 3000.0, 0.0], [1050.0, 1300.0, 0.0]])
    weights = np.array([1.0, 1.0, 0.9, 0.5])
    place = best_matches_place(poses, weights, np.array([250.0, 0.26]))
    # the look-alike 3 m away (third best) is left out, the fourth is not among the best three
    assert place[0] == 1050.0 and place[1] == 1000.0 and abs(place[2] - 0.05) < 1e-9

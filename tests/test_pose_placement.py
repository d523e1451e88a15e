"""The placement's loop closures (brain.learning.pose_placement) on the synthetic
two-lap loop: a look-alike's vote right after a known stretch is refused, a true
loop's vote is taken and spread back along the path."""

import numpy as np

from brain.learning import pose_placement
from brain.learning.map_quality import trajectory_error
from brain.learning.pose_map import MapSettings, build_pose_map, candidate_matches
from tests.synthetic_rooms import Appearance
from tests.test_pose_map import _map_input, _two_laps

WINDOW = 20


def _place(data, settings=MapSettings()):
    mi, mj, _ = candidate_matches(data, settings)
    turn = data.turns(mi, mj)
    partners = [{} for _ in range(len(data.segment))]
    for a, b, t in zip(mi, mj, turn):
        partners[a][b] = t
        partners[b][a] = -t
    return pose_placement.place_pictures(data, partners, mi, mj, turn, settings)


def test_a_look_alike_stretch_right_after_a_known_one_is_not_moved_onto_its_twin():
    data, truth = _map_input([_two_laps(turn_slip=0.02)], Appearance(seed=1))
    # On the second lap, one window's pictures look exactly like the first lap's
    # first 20, taken 3 m away facing the other way (a corridor's twin): all of
    # its matches are false, and they agree among themselves.
    twin = len(truth) // 2 + WINDOW
    data.appearances[twin:twin + WINDOW] = data.appearances[:WINDOW]
    assert np.hypot(*(truth[twin:twin + WINDOW, :2] - truth[:WINDOW, :2]).T).min() > 2000.0
    kept = build_pose_map(data)
    folded = build_pose_map(data, MapSettings(loop_drift_sigmas=float("inf")))  # any vote may move a window
    assert trajectory_error(folded.poses, truth).rmse_mm > 1000.0
    assert trajectory_error(kept.poses, truth).rmse_mm < 200.0
    assert np.hypot(*(kept.poses[twin:twin + WINDOW, :2] - truth[twin:twin + WINDOW, :2]).T).max() < 1000.0
    assert _place(data).loops_refused >= 1


def test_a_loop_closed_by_a_vote_is_spread_back_along_the_path(monkeypatch):
    data, truth = _map_input([_two_laps(turn_slip=0.15)], Appearance(seed=1))  # back at the start: far past the gate
    solved = _place(data)
    assert solved.loops_closed >= 1 and solved.placed.all()
    monkeypatch.setattr(pose_placement, "_solve_again", lambda *args: None)
    jumped = _place(data)
    assert jumped.loops_closed == solved.loops_closed
    assert trajectory_error(solved.poses, truth).rmse_mm < 0.7 * trajectory_error(jumped.poses, truth).rmse_mm


def test_with_no_vote_refused_the_guess_reads_even_the_matches_the_placement_puts_far_apart():
    data, truth = _map_input([_two_laps(turn_slip=0.25)], Appearance(seed=1))
    settings = MapSettings(loop_votes=10 ** 6)  # no vote closes the loop: the placement drifts metres off
    placement = _place(data, settings)
    assert placement.loops_refused == 0
    assert trajectory_error(placement.poses, truth).rmse_mm > 1000.0
    # the matches that close the loop lie metres apart on the placement; gated by it, they would be left out
    assert trajectory_error(build_pose_map(data, settings).poses, truth).rmse_mm < 300.0

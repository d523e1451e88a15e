"""The scoreboard's yardstick (the shortest action path on the world's free space) and
its rows."""

import math

import pytest

from brain.experiments import RunResult, pose_error
from brain.scoreboard import scoreboard, scoreboard_table, shortest_action_path
from sim.world import load_world


def replay(start, actions, step_mm=500.0, turn_deg=90.0):
    x, y, theta = start
    for action in actions:
        if action == "move":
            x += step_mm * math.cos(math.radians(theta))
            y += step_mm * math.sin(math.radians(theta))
        else:
            theta += turn_deg if action == "left" else -turn_deg
    return x, y, theta


@pytest.fixture(scope="module")
def world():
    return load_world("default")


def test_the_shortest_path_reaches_the_goal_without_touching_the_world(world):
    start, goal = world.places["scenario1-start-a"].pose, world.places["scenario1-goal"].pose
    path = shortest_action_path(world, start, goal)
    assert path is not None and set(path) <= {"move", "left", "right"}
    distance, heading = pose_error(replay(start, path), goal)
    assert distance <= 500.0 and heading <= 45.0
    # 2.5 m east and 2.5 m north of a start facing east: 4 or 5 moves each way, one turn
    assert 9 <= len(path) <= 11
    assert shortest_action_path(world, start, goal) == path  # the same search every time


def test_a_goal_in_front_of_the_start_takes_one_move(world):
    start = world.places["scenario1-start-a"].pose
    ahead = replay(start, ["move"])
    assert shortest_action_path(world, start, ahead, at_goal_mm=100.0) == ["move"]
    assert shortest_action_path(world, start, replay(start, ["left"]), at_goal_mm=100.0) == ["left"]
    assert shortest_action_path(world, start, start) == []


def test_no_path_to_a_pose_off_the_lattice_with_no_tolerance(world):
    start = world.places["scenario1-start-a"].pose
    off = (start[0] + 250.0, start[1] + 250.0, start[2])
    assert shortest_action_path(world, start, off, at_goal_mm=1.0, at_goal_deg=1.0) is None


def _run(method, start, success, reached, actions, time_s=10.0, final_error_mm=100.0):
    return RunResult("s1", start, "goal", method, 0, reached, success, actions, time_s, "", final_error_mm)


def test_rows_compare_methods_on_the_same_starts():
    results = [_run("pose-map", "a", True, True, 12), _run("pose-map", "b", False, True, 30, final_error_mm=600.0),
               _run("pose-map", "a", True, True, 20, 30.0), _run("random", "a", False, False, 100),
               _run("random", "b", False, False, 100), _run("random", "a", True, True, 60, final_error_mm=400.0)]
    rows = scoreboard(results, {("a", "goal"): 10, ("b", "goal"): 6}, {"pose-map": 3.0})
    pose, rand = rows
    assert (pose.method, pose.runs, pose.successes, pose.false_reached) == ("pose-map", 3, 2, 1)
    assert pose.median_actions == 16 and pose.median_time_s == 20.0 and pose.median_shortest == 10
    assert 0.2 < pose.interval[0] < 0.67 < pose.interval[1] <= 1.0
    assert (rand.successes, rand.false_reached, rand.median_actions, rand.wall_s) == (1, 0, 60, None)
    assert (pose.close_stops, rand.close_stops) == (2, 0)  # a false stop and a stop 400 mm off are not close
    table = scoreboard_table(rows)
    assert "| Pose map (vision + odometry) | 3 | 2 (67%," in table and "| 1 (33%) | 2 |" in table
    assert table.count("\n") == 3

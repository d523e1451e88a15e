"""The pose planner's lattice learns where training moves were stopped."""

import math

import numpy as np
import pytest

from brain.learning.pose_map import MapSettings
from brain.learning.pose_model import PoseModel
from brain.learning.pose_planner import FreeSpace, LatticePlanner, past_stops
from tests.synthetic_rooms import ACTIONS, MOTIONS, SETTINGS

MOVE = np.array(MOTIONS["move"])
EAST, NORTH = 0.0, math.pi / 2


def test_a_drive_is_stopped_where_a_training_move_the_same_way_was():
    stop = np.array([[1000.0, 0.0, EAST]])  # a training move east ended here: something lies ahead
    drives = np.array([
        [600.0, 0.0, EAST],  # east into it: stopped
        [950.0, 100.0, EAST + math.radians(20)],  # starting a little past it, nearly the same way: stopped
        [400.0, 0.0, EAST],  # east, but ending 100 mm short of it: free
        [600.0, 300.0, EAST],  # a lane beside it: free
        [1000.0, -400.0, NORTH],  # across its line, facing another way: free
        [1600.0, 0.0, EAST],  # beyond what stopped it: free
        [1400.0, 0.0, math.pi],  # towards it from the other side: free
    ])
    assert past_stops(drives, MOVE, stop).tolist() == [True, True, False, False, False, False, False]
    assert not past_stops(drives, np.array(MOTIONS["left"]), stop).any()  # a turn drives nowhere
    assert not past_stops(drives + [500.0, 0.0, 0.0], -MOVE, stop).any()  # nor does a drive backwards past it
    assert not past_stops(drives, MOVE, np.zeros((0, 3))).any()


def _corridor_planner(stops):
    """A straight corridor east along y = 0 that training robots drove both ways (whole steps only)."""
    xs = np.arange(0.0, 3001.0, 100.0)
    poses = np.vstack([np.column_stack([xs, np.zeros_like(xs), np.full_like(xs, h)]) for h in (EAST, math.pi)])
    motions = np.array([MOTIONS[a] for a in ACTIONS])
    return LatticePlanner(FreeSpace(poses, [], 100.0), motions, np.ones(3, dtype=bool), 16, stops=stops,
                          short_drives=False)


def test_a_drive_past_a_training_stop_costs_the_plan_more_actions():
    free = _corridor_planner(None)
    stopped = _corridor_planner(np.array([[2000.0, 0.0, EAST]]))
    at = free.states_of(np.array([[1650.0, 50.0, EAST], [2450.0, 50.0, math.pi]]))
    move = ACTIONS.index("move")
    assert (stopped.successor == free.successor).all()  # a stop is no wall: the way may be open
    goal = free.states_of(np.array([[2650.0, 50.0, EAST]]))
    for planner in (free, stopped):
        planner.aim_at(goal)
    assert free.values[at[0]] > 0
    # both drives east, to 150 mm past the stop and on from there, cost 2 actions more
    assert stopped.values[at[0]] == pytest.approx(free.values[at[0]] * 0.95 ** 4)
    assert stopped.q(at[1:])[0, move] == pytest.approx(free.q(at[1:])[0, move])  # west: as before


def test_the_model_stops_are_the_poses_after_blocked_forward_moves():
    n = 6
    poses = np.column_stack([np.arange(n) * 500.0, np.zeros(n), np.zeros(n)])
    taken = np.array([ACTIONS.index(a) for a in ("move", "left", "move", "move", "right", "move")])
    blocked = np.array([True, True, True, True, False, True])  # a turn; the last has no picture after it
    segments = np.array([0, 0, 0, 1, 1, 1])  # picture 3 opens another segment: 2 has none after it either
    model = PoseModel(SETTINGS, MapSettings(), poses, np.zeros((n, SETTINGS.descriptor_length), np.float32),
                      [f"p{i}" for i in range(n)], segments, taken, blocked, ACTIONS,
                      np.array([MOTIONS[a] for a in ACTIONS]), match_scales=(0.1, 0.1))
    assert model.stops().tolist() == [poses[1].tolist(), poses[4].tolist()]



def _blocked_drives(planner, starts):
    states = planner.states_of(np.array([[x, 50.0, EAST] for x in starts]))
    move = ACTIONS.index("move")
    return [bool(planner.successor[s, move] == s) for s in states]


def test_a_bump_blocks_the_drives_past_where_the_odometry_says_it_stopped():
    """Someone stepped in front of the robot at once (0 mm driven): the drives whose
    path comes up to 400 mm past that spot are blocked, the ones ending short of it or
    setting out beyond it are not. Guessed halfway along the move instead, the block
    would lie 250 mm too far ahead: the drive into the person stays open."""
    starts = [450.0, 650.0, 1050.0, 1550.0]
    told = _corridor_planner(None)
    told.block(int(told.states_of(np.array([[1050.0, 50.0, EAST]]))[0]), ACTIONS.index("move"), True,
               (1050.0, 50.0, EAST), 0.0)
    assert _blocked_drives(told, starts) == [False, True, True, False]
    guessed = _corridor_planner(None)
    guessed.block(int(guessed.states_of(np.array([[1050.0, 50.0, EAST]]))[0]), ACTIONS.index("move"), True)
    assert _blocked_drives(guessed, starts) == [False, False, True, True]
    far = _corridor_planner(None)  # the sonar stopped it 450 mm along: the drive from 1550 mm is blocked too
    far.block(int(far.states_of(np.array([[1050.0, 50.0, EAST]]))[0]), ACTIONS.index("move"), True,
              (1050.0, 50.0, EAST), 450.0)
    assert _blocked_drives(far, starts + [2050.0]) == [False, False, True, True, False]


def _room_planner(short_drives, reopen_after=0):
    """An open 3 x 3 m room that training robots drove all over, every way."""
    xs = np.arange(0.0, 3001.0, 100.0)
    poses = np.array([(x, y, h) for x in xs for y in xs for h in (EAST, NORTH, math.pi, -NORTH)])
    motions = np.array([MOTIONS[a] for a in ACTIONS])
    return LatticePlanner(FreeSpace(poses, [], 100.0), motions, np.ones(3, dtype=bool), 16,
                          reopen_after=reopen_after, short_drives=short_drives)


def test_the_last_drive_shortened_reaches_a_goal_the_whole_steps_miss():
    """Whole 500 mm drives along the axes reach every fifth cell in x and y from a pose, and a
    275 mm goal disc leaves some of those repeats out: from there no plan reaches the goal, every
    action valued 0. The last drive ended early, whole cells along, gets there from every pose,
    inside the disc."""
    goal = np.array([1500.0, 1500.0, NORTH])
    whole, short = _room_planner(False), _room_planner(True)
    for planner in (whole, short):
        planner.set_goal(goal, 275.0, math.radians(40.0))
    on_axes = np.isclose(np.cos(2.0 * whole.centres[:, 2]) ** 2, 1.0)  # headings along the room's walls
    assert (whole.values[on_axes] == 0).sum() > 0.05 * on_axes.sum()
    assert (short.values[on_axes] > 0).all()
    move = ACTIONS.index("move")
    corner = int(short.states_of(np.array([[1250.0, 1250.0, NORTH]]))[0])  # its whole step ends 354 mm off
    assert whole.values[whole.successor[corner, move]] == 0.0
    assert short.shortened(corner, move) == pytest.approx(200.0)  # to (1250, 1450): 255 mm from the goal
    before = int(short.states_of(np.array([[1450.0, 950.0, NORTH]]))[0])
    assert short.shortened(before, move) is None  # the whole step ends on the goal: no need
    assert short.shortened(corner, ACTIONS.index("left")) is None
    assert short.q(np.array([corner]))[0, move] == pytest.approx(95.0)


def test_a_robot_at_the_discs_edge_drives_to_its_centre_not_across():
    """A robot standing in the goal disc near its edge that has not stopped (the belief half in
    the disc) drives on to the centre, where the stop is surest, not to where it went before: the
    opposite edge, one whole step away (the disc is 550 mm across), and back. So does a drive from
    outside that the whole step takes to the disc's far edge."""
    planner = _room_planner(True)
    planner.set_goal(np.array([1500.0, 1500.0, NORTH]), 275.0, math.radians(40.0))
    move = ACTIONS.index("move")
    edge = int(planner.states_of(np.array([[1450.0, 1250.0, NORTH]]))[0])  # 255 mm south of the goal
    across = int(planner.successor[edge, move])  # the whole step: 255 mm north of it
    assert edge in planner._goals and across in planner._goals
    assert planner.shortened(edge, move) == pytest.approx(200.0)  # to (1450, 1450), 71 mm from the goal
    assert int(np.argmax(planner.q(np.array([edge]))[0])) == move
    centre = int(planner.states_of(np.array([[1450.0, 1450.0, NORTH]]))[0])
    assert planner.shortened(centre, move) is None  # every end lies farther from the goal
    outside = int(planner.states_of(np.array([[1450.0, 1150.0, NORTH]]))[0])  # its whole step ends 255 mm past
    assert outside not in planner._goals and planner.successor[outside, move] in planner._goals
    assert planner.shortened(outside, move) == pytest.approx(300.0)


def test_a_bump_blocks_the_shortened_drive_until_the_way_reopens():
    planner = _room_planner(True, reopen_after=2)
    planner.set_goal(np.array([1500.0, 1500.0, NORTH]), 275.0, math.radians(40.0))
    move = ACTIONS.index("move")
    corner = int(planner.states_of(np.array([[1250.0, 1250.0, NORTH]]))[0])
    planner.block(corner, move)
    assert planner.shortened(corner, move) is None and planner.values[corner] < 95.0
    planner.set_goal(np.array([1500.0, 1500.0, NORTH]), 275.0, math.radians(40.0))  # a new goal keeps the block
    assert planner.shortened(corner, move) is None
    for _ in range(3):
        planner.acted()
    assert planner.shortened(corner, move) == pytest.approx(200.0)

"""Clean training data: the wander escapes wedges, the frontier explorer covers,
and the coverage measure itself. The simulator runs here through the kinematic
test double (one thread, one virtual clock: the same run for the same seed)."""

import numpy as np
import pytest

from behaviors.avoid import AvoidObstacles
from behaviors.base import ActionResult, ActionSet, MotionRequest
from behaviors.escape import BodyShape, WedgeWatch, clear_actions, echo_points, sweep_is_clear
from behaviors.frontier import FrontierMap
from body.arcos.params import params_for
from memory import names
from memory.clock import VirtualClock
from memory.store import Memory
from sim.coverage import coverage, reachable_lattice
from sim.motion import NO_NOISE, SimBody
from sim.world import load_world
from tests.kinematic_robot import train_kinematic

DX = params_for("Pioneer", "p2dx")
SHAPE = BodyShape(DX.robot_length_front_mm, DX.robot_length_rear_mm, DX.robot_width_mm,
                  tuple(tuple(p) for p in DX.sonar_poses))


def wall_on_the_left(gap_mm):
    """Sonar ranges of a robot with a long wall ``gap_mm`` beside its centre, on
    its left (+y), and nothing else in hearing."""
    ranges = {}
    for n, (x, y, heading) in enumerate(SHAPE.sonar_poses):
        s = np.sin(np.radians(heading))
        ranges[n] = (gap_mm - y) / s if s > 0.3 else 5000.0
    return ranges


def test_a_turn_next_to_a_wall_swings_the_rear_corner_into_it():
    """The Pioneer 2-DX is not round (210 mm ahead, 301 behind, 212 each side):
    a wall 340 mm to the left stops the turn to the right (the rear-left corner
    sweeps 368 mm), not the turn to the left (the front-left corner: 299 mm)."""
    assert SHAPE.turn_reach_mm == pytest.approx(368.4, abs=0.1)
    points = echo_points(wall_on_the_left(340.0), SHAPE)
    assert not sweep_is_clear(points, SHAPE, rotation_deg=-90.0)
    assert sweep_is_clear(points, SHAPE, rotation_deg=90.0)
    assert sweep_is_clear(points, SHAPE, distance_mm=500.0)
    assert clear_actions(ActionSet.thesis().steps, wall_on_the_left(340.0), SHAPE) == ["move", "left"]
    assert clear_actions(ActionSet.thesis().steps, wall_on_the_left(2000.0), SHAPE) == ["move", "left", "right"]
    assert clear_actions(ActionSet.thesis().steps, None, SHAPE) == ["move", "left", "right"]


def test_the_wedge_watch_counts_runs_and_says_when_to_escape():
    watch = WedgeWatch(escape_after=2)
    for outcome in ("stalled", "done", "obstacle", "stalled", "stalled", "done"):
        watch.saw(outcome)
        if outcome == "stalled" and watch.blocked_run == 2:
            assert watch.wedged
    assert watch.longest_blocked_run == 3 and watch.blocked_run == 0 and not watch.wedged
    assert not WedgeWatch(escape_after=0).wedged


def test_the_back_off_is_not_driven_into_what_the_rear_sonars_hear():
    memory = Memory(VirtualClock())
    avoid = AvoidObstacles(memory, 250.0, 300.0, 10.0, front_sonars=DX.forward_sonars, shape=SHAPE)
    ahead_and_behind = {n: 5000.0 for n in range(16)}
    memory.put(names.ROBOT_SONAR, ahead_and_behind)
    assert avoid._backoff_mm() == 300.0
    memory.put(names.ROBOT_SONAR, {**ahead_and_behind, 11: 300.0, 12: 300.0})  # a wall 550 mm behind the centre
    assert avoid._backoff_mm() == pytest.approx(150.0) and avoid.shortened == 1
    memory.put(names.ROBOT_SONAR, {**ahead_and_behind, 11: 20.0, 12: 20.0})
    assert avoid._backoff_mm() == 0.0
    assert AvoidObstacles(memory, 250.0, 300.0, 10.0, DX.forward_sonars)._backoff_mm() == 300.0  # no shape: the thesis's Y


def test_after_a_back_off_stalled_the_next_one_waits_for_a_free_motion():
    """The front ring hears nothing behind: a stalled back-off is what tells."""
    memory = Memory(VirtualClock())
    memory.put(names.ROBOT_SONAR, {n: 5000.0 for n in range(8)})
    avoid = AvoidObstacles(memory, 250.0, 300.0, 10.0, front_sonars=DX.forward_sonars, shape=SHAPE)

    def result_of(request, outcome):
        result = ActionResult(request, outcome, 0.0, 0.0, 0.0, 1.0)
        memory.put(names.BODY_RESULT, result)
        avoid.on_result(result)

    result_of(MotionRequest("right", 0.0, -90.0, source="explore"), "stalled")
    avoid.update()
    assert avoid.request.distance_mm == -300.0
    result_of(avoid.request, "stalled")
    result_of(MotionRequest("left", 0.0, 90.0, source="explore"), "stalled")
    avoid.update()
    assert avoid.request is None and "something behind" in avoid.state
    result_of(MotionRequest("move", 500.0, source="explore"), "done")
    avoid.update()
    result_of(MotionRequest("left", 0.0, 90.0, source="explore"), "stalled")
    avoid.update()
    assert avoid.request.distance_mm == -300.0


def test_after_a_back_off_stalled_the_next_one_reverses_only_the_way_the_robot_came():
    """Facing as it did when a back-off stalled, the robot backs no further than it
    came since (less a margin); turned a right angle from it, the whole back-off."""
    memory = Memory(VirtualClock())
    memory.put(names.ROBOT_SONAR, {n: 5000.0 for n in range(8)})
    avoid = AvoidObstacles(memory, 250.0, 300.0, 10.0, front_sonars=DX.forward_sonars, shape=SHAPE)

    def result_of(request, outcome, pose):
        memory.put(names.ROBOT_POSE, pose)
        result = ActionResult(request, outcome, 0.0, 0.0, 0.0, 1.0)
        memory.put(names.BODY_RESULT, result)
        avoid.on_result(result)
        avoid.update()

    result_of(MotionRequest("move", 500.0, source="explore"), "obstacle", (1000.0, 0.0, 0.0))
    result_of(avoid.request, "stalled", (900.0, 0.0, 0.0))  # something behind, 100 mm back
    result_of(MotionRequest("move", 500.0, source="explore"), "obstacle", (1120.0, 0.0, 10.0))
    assert avoid.request.distance_mm == -150.0  # 220 mm came, less 50: 2 quarters of 300
    result_of(avoid.request, "done", (970.0, 0.0, 10.0))
    result_of(MotionRequest("left", 0.0, 90.0, source="explore"), "stalled", (970.0, 0.0, 50.0))
    assert avoid.request is None  # 20 mm from the stall, still facing that wall: left out
    result_of(MotionRequest("left", 0.0, 90.0, source="explore"), "stalled", (970.0, 0.0, 95.0))
    assert avoid.request.distance_mm == -300.0  # turned away from it: what is behind is not known


def test_the_thesis_wander_wedges_and_the_escape_gets_it_out():
    """Seed 5 reproduces the issue: the thesis's wander wedges (turns stalling on
    the rear corner, back-offs stalling too, for 100 actions and more); with the
    escape no run of blocked outcomes is longer than 5 over 300 actions, and that
    seed and seeds 0 and 3 (pockets by the boxes) escape at least once."""
    thesis, _, _ = train_kinematic(steps=300, seed=5, strategy="random", escape_after=0)
    assert thesis.wedge.longest_blocked_run >= 20 and thesis.wedge.escapes == 0
    for seed in (5, 0, 3):
        explore, brain, _ = train_kinematic(steps=300, seed=seed, strategy="random", escape_after=2)
        assert explore.done_steps == 300
        assert explore.wedge.longest_blocked_run <= 5
        assert explore.wedge.escapes >= 1
        runs, run = [], 0
        for result in brain.results:  # the counter agrees with what was logged
            run = run + 1 if result.outcome in ("stalled", "obstacle") else 0
            runs.append(run)
        assert max(runs) == explore.wedge.longest_blocked_run


def test_the_frontier_map_plans_towards_what_it_has_not_photographed():
    steps = ActionSet.thesis().steps
    lattice = FrontierMap(steps, 500.0, 90.0)
    for pose in [(0, 0, 0), (0, 0, 90), (0, 0, 180)]:
        lattice.saw(pose)
    assert lattice.lattice_pose((480.0, -30.0, 85.0)) == (1, 0, 1)
    action, goal = lattice.plan((0.0, 0.0, 180.0), steps)
    assert goal == (-1, 0, 2) and action == "move"
    lattice.block((0.0, 0.0, 180.0), "move")  # a wall there
    action, goal = lattice.plan((0.0, 0.0, 180.0), steps)
    assert action == "left" and goal == (0, 0, 3)
    assert lattice.plan((0.0, 0.0, 180.0), ["right"])[0] == "right"


def test_blocks_from_an_earlier_stay_in_the_cell_do_not_trap_the_plan():
    """Every action was blocked once at the lattice pose, standing at the cell's far
    edge; back in the cell later, 200 mm further back, the sonar finds all clear:
    the plan leaves the cell (it used to find no way out and fall back to random).
    A block met in the present stay still counts."""
    steps = ActionSet.thesis().steps
    lattice = FrontierMap(steps, 500.0, 90.0)
    lattice.saw((200.0, 0.0, 0.0))
    for name in steps:
        lattice.block((200.0, 0.0, 0.0), name)
    lattice.saw((-500.0, 0.0, 0.0))
    lattice.saw((0.0, 0.0, 0.0))
    planned = lattice.plan((0.0, 0.0, 0.0), list(steps))
    assert planned is not None and planned[0] in steps
    lattice.block((0.0, 0.0, 0.0), planned[0])
    again = lattice.plan((0.0, 0.0, 0.0), list(steps))
    assert again is not None and again[0] != planned[0]


def test_the_frontier_map_goes_where_it_never_looked_before_what_it_forgot():
    """Ahead lies a pose photographed long ago (forgotten), and beyond it one never
    photographed: the plan aims past the forgotten one (the nearest forgotten pose
    kept a robot circling one big room). A goal chosen ``give_up_after`` times more
    than the actions first planned to it (2 here), and still not photographed, is
    given up for the next."""
    steps = ActionSet.thesis().steps
    lattice = FrontierMap(steps, 500.0, 90.0, memory_pictures=4, give_up_after=3)
    for pose in [(500.0, 0.0, 0.0), (0.0, 0.0, -90.0), (0.0, 0.0, 90.0), (0.0, 0.0, 180.0), (0.0, 0.0, 0.0)]:
        lattice.saw(pose)
    goals = [lattice.plan((0.0, 0.0, 0.0), list(steps)) for _ in range(6)]
    assert goals[0] == ("move", (2, 0, 0)) and all(goal == goals[0] for goal in goals[1:5])
    assert goals[5][1] != (2, 0, 0) and goals[5][1] not in lattice.seen_ever
    assert lattice.covered_at is None


def test_the_frontier_map_says_it_has_covered_only_when_every_way_out_is_known_blocked():
    steps = ActionSet.thesis().steps
    boxed = FrontierMap(steps, 500.0, 90.0)
    for pose in [(500.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 90.0), (0.0, 0.0, 180.0), (0.0, 0.0, -90.0)]:
        boxed.saw(pose)
    assert boxed.plan((0.0, 0.0, -90.0), []) is None  # the sonar finds nothing clear here: no claim
    assert boxed.covered_at is None
    room = FrontierMap(steps, 500.0, 90.0)  # one cell, walls all round, learnt by bumping
    for heading in (0.0, 90.0, 180.0, -90.0):
        room.saw((0.0, 0.0, heading))
        room.block((0.0, 0.0, heading), "move")
    assert room.plan((0.0, 0.0, -90.0), ["left", "right"]) is None
    assert room.covered_at == 4


def test_coverage_counts_the_reachable_lattice_and_when_it_was_photographed():
    world = load_world("default")
    body = SimBody(world, noise=NO_NOISE)
    start = world.place("scenario1-start-a").pose
    lattice = reachable_lattice(lambda pose: body.collides(pose, 0.0), start)
    cells = {(round(x), round(y)) for x, y, _ in lattice.world_poses()}
    assert len(cells) == 47  # the 7 x 7 grid of the 4 x 4 m arena but the two boxes' points
    assert (2000, 2000) not in cells and (3000, 1000) not in cells and len(lattice.poses) == 180
    pictures = [(500, 500, 0), (510, 490, 10), (500, 500, 90), (3500, 3500, -90)]
    curve = coverage(lattice, pictures)
    assert curve.photographed == 3 and curve.first_seen.max() == 3
    assert curve.pictures_to_reach(2 / 180) == 3 and curve.pictures_to_reach(0.5) is None
    assert curve.share_after(1) == pytest.approx(1 / 180)


def test_the_frontier_explorer_covers_more_than_the_random_wander():
    """Over the same 400 seeded actions in the default arena, by the simulator's
    truth (which the explorer never reads: it plans on its own odometry): at least
    as much on each of three seeds, and by 0.15 of the reachable poses on average
    (one seed's gap ranges from 0 to 0.44: 0.72, 0.75 and 0.82 against 0.72, 0.31
    and 0.65)."""
    world = load_world("default")
    body = SimBody(world, noise=NO_NOISE)
    lattice = reachable_lattice(lambda pose: body.collides(pose, 0.0), world.place("scenario1-start-a").pose)
    shares = {"random": [], "frontier": []}
    for seed in (1, 2, 3):
        for strategy in shares:
            explore, _, truth = train_kinematic(steps=400, seed=seed, strategy=strategy, escape_after=2)
            shares[strategy].append(coverage(lattice, truth).share)
            assert explore.wedge.longest_blocked_run <= 4
    assert all(f >= r for f, r in zip(shares["frontier"], shares["random"])), shares
    assert np.mean(shares["frontier"]) > np.mean(shares["random"]) + 0.15, shares


def test_a_dead_end_in_the_office_storage_room_is_escaped():
    """Issue 9's overnight wedge: in the office's storage room (R6) the robot turned
    off a shelf, its back-off stalled on the shelf's corner, and a turn stalling
    part-way (80 deg) and a move into the dead end between the shelf, the wall
    ahead and the shelves beyond followed. The back-off stayed off (it had stalled,
    and nothing had ended freely since), every move was refused by the sonar and
    every turn stalled on the walls: 2,700 blocked actions. Now the back-off is
    tried again once the robot has moved from where it stalled, and the wander
    goes on."""
    dead_end_mm = (8340.0, 9903.0)
    explore, brain, truth = train_kinematic("office", (8757.6, 9905.1, 93.5), steps=100, seed=1,
                                            strategy="frontier", prelude=("right", "left", "move"))
    stalled_backoffs = [r for r in brain.results[:6] if (r.request.action, r.outcome) == ("obstacle", "stalled")]
    assert stalled_backoffs, "the prelude no longer stalls a back-off: the wedge is not set up"
    assert explore.done_steps == 100
    assert explore.wedge.longest_blocked_run <= 8
    away = [np.hypot(x - dead_end_mm[0], y - dead_end_mm[1]) for x, y, _ in truth[3:]]
    assert max(away) > 2000.0

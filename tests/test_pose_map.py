"""The pose map on a synthetic world (tests/synthetic_rooms.py): appearances are
smooth functions of the true pose, so every figure can be checked against truth."""

import functools
import math

import numpy as np
import pytest

from brain.learning.map_quality import trajectory_error
from brain.learning.pose_graph import compose, inverse, relative, wrap
from brain.learning.pose_map import MapInput, MapSettings, build_pose_map
from brain.learning.pose_segments import action_motions, dead_reckoning, segments_of
from brain.learning.pose_model import PoseModel
from brain.learning.place_recognition import same_spot_distance
from brain.learning.pose_navigator import PoseNavigator
from tests.synthetic_rooms import ACTIONS, MOTIONS, SETTINGS, Appearance, Walk, wander


def _map_input(walks, appearance, blind=()):
    truth = np.vstack([w.truth for w in walks])
    odometry = np.vstack([np.zeros_like(w.odometry) if k in blind else w.odometry for k, w in enumerate(walks)])
    dataset = np.concatenate([np.full(len(w.truth), k) for k, w in enumerate(walks)])
    seqs = np.concatenate([np.arange(len(w.truth)) for w in walks])
    actions = np.concatenate([w.actions for w in walks])
    blocked = np.concatenate([[o == "stalled" for o in w.outcomes] for w in walks])
    segment = segments_of(dataset, seqs)
    return MapInput(appearance(truth), odometry, segment, actions, blocked), truth


def test_segments_start_at_every_dataset_session_and_seq_jump():
    dataset = np.array([0, 0, 0, 0, 0, 0, 1, 1])
    seqs = np.array([1, 2, 3, 4, 6, 7, 1, 2])
    sessions = np.array([1, 1, 2, 2, 2, 2, 2, 2])
    assert segments_of(dataset, seqs, sessions).tolist() == [0, 0, 1, 1, 2, 2, 3, 3]
    assert segments_of(dataset, seqs).tolist() == [0, 0, 0, 0, 1, 1, 2, 2]


def test_one_wander_is_mapped_closer_to_the_truth_than_its_odometry():
    appearance = Appearance(seed=1)
    walk = wander(600, seed=2)
    data, truth = _map_input([walk], appearance)
    result = build_pose_map(data)
    odometry_error = trajectory_error(walk.odometry, truth)
    map_error = trajectory_error(result.poses, truth)
    assert result.placed.all()
    assert odometry_error.rmse_mm > 200.0
    assert map_error.rmse_mm < 0.7 * odometry_error.rmse_mm


def test_two_datasets_with_their_own_odometry_frames_are_joined_into_one():
    appearance = Appearance(seed=1)
    first = wander(400, seed=3, start=(500.0, 500.0, 0.0))
    second = wander(400, seed=4, start=(3500.0, 3000.0, math.pi))  # odometry starts at zero again
    data, truth = _map_input([first, second], appearance)
    result = build_pose_map(data)
    assert result.placed.all()
    error = trajectory_error(result.poses, truth)
    assert error.rmse_mm < 200.0 and error.within_step == 1.0
    # the second dataset's start lands where it truly is in the first's frame
    aligned = compose(_alignment(result.poses, truth), result.poses)
    start = len(first.truth)
    assert math.hypot(*(aligned[start, :2] - truth[start, :2])) < 300.0


def test_a_dataset_without_odometry_is_placed_by_its_actions_typical_motions():
    appearance = Appearance(seed=1)
    first = wander(500, seed=5)
    second = wander(300, seed=6, start=(2000.0, 2000.0, math.pi / 2))
    data, truth = _map_input([first, second], appearance, blind=(1,))
    has_odometry = data.segment == 0
    motions = action_motions(data.odometry, data.segment, data.actions, data.blocked, 3, has_odometry)
    np.testing.assert_allclose(motions[0], MOTIONS["move"], atol=1e-6)
    rows = np.flatnonzero(data.segment == 1)
    data.odometry[rows] = dead_reckoning(rows, data.actions, data.blocked, motions)
    result = build_pose_map(data)
    assert result.placed.all()
    assert trajectory_error(result.poses, truth).within_step > 0.97


def test_a_look_alike_pair_does_not_fold_the_map():
    appearance = Appearance(seed=1)
    # the view from (3000, 3000) facing east is a copy of the one from (1000, 1000) facing east
    appearance.look_alikes.append((np.array([1000.0, 1000.0, 0.0]), np.array([3000.0, 3000.0, 0.0])))
    walk = wander(800, seed=7)
    data, truth = _map_input([walk], appearance)
    result = build_pose_map(data)
    # the false matches between the two places do not pull them together: the map
    # is no worse than the odometry alone...
    assert trajectory_error(result.poses, truth).rmse_mm <= 1.1 * trajectory_error(walk.odometry, truth).rmse_mm
    # ...and every kept loop closure joins pictures that really were taken close together
    pairs = result.loop_closures
    apart = np.hypot(*(truth[pairs[:, 0], :2] - truth[pairs[:, 1], :2]).T)
    assert np.mean(apart < 500.0) > 0.99


def _model(walks, appearance):
    data, truth = _map_input(walks, appearance)
    result = build_pose_map(data)
    motions = action_motions(data.odometry, data.segment, data.actions, data.blocked, 3,
                             np.ones(len(data.segment), dtype=bool))
    split = SETTINGS.phog.descriptor_length
    scales = (same_spot_distance(data.appearances[:, :split], result.poses, 250.0, math.radians(15.0)),
              same_spot_distance(data.appearances[:, split:], result.poses, 250.0, math.radians(15.0)))
    model = PoseModel(SETTINGS, MapSettings(), result.poses, data.appearances,
                      [f"p{i}" for i in range(len(truth))], data.segment, data.actions, data.blocked,
                      ACTIONS, motions, match_scales=scales)
    return model, result, truth


@functools.lru_cache(maxsize=None)
def _wander_model() -> PoseModel:
    """The 800-step wander's model that the navigator tests below share (they only read it)."""
    return _model([wander(800, seed=9)], Appearance(seed=1))[0]


class _SyntheticRobot:
    """Drives a synthetic robot for the navigator: true pose, odometry, pictures."""

    def __init__(self, start, appearance, seed):
        self.true = np.array(start, dtype=np.float64)
        self.odometry = np.zeros(3)
        self.appearance = appearance
        self.rng = np.random.default_rng(seed)

    def picture(self):
        return self.appearance(self.true[None])[0]

    def odom_deg(self):
        return (self.odometry[0], self.odometry[1], math.degrees(self.odometry[2]))

    def do(self, name):
        motion = np.array(MOTIONS[name])
        ahead = compose(self.true, motion)
        if name == "move" and not (400 <= ahead[0] <= 3600 and 400 <= ahead[1] <= 3600):
            return "stalled"
        slip = [1 + self.rng.normal(0, 0.01), 0, 1 + self.rng.normal(0, 0.03)]
        self.true = compose(self.true, motion * slip)
        self.odometry = compose(self.odometry, motion)
        return "done"


def _drive(navigator, robot, max_actions=60):
    for taken in range(max_actions):
        navigator.observe_features(robot.picture(), robot.odom_deg())
        if navigator.at_goal:
            return taken
        choice = navigator.next_action()
        navigator.report(choice.name, robot.do(choice.name))
    return None


def test_the_navigator_reaches_a_goal_by_ground_truth_from_several_starts():
    appearance = Appearance(seed=1)
    model, result, truth = _model([wander(1500, seed=8)], appearance)
    to_map = inverse(_alignment(result.poses, truth))
    goal_true = np.array([3000.0, 3000.0, math.pi / 2])
    arrived = 0
    for run, start in enumerate([(500, 500, 0.0), (1000, 3500, -math.pi / 2), (2000, 500, math.pi / 2)]):
        # goal_match off: the synthetic appearances have other scales than pictures;
        # this checks the filter and the plan, judged by the synthetic truth
        navigator = PoseNavigator(model, rng=np.random.default_rng(run), epsilon=0.0, goal_match=None)
        navigator.set_goal_features(appearance(goal_true[None])[0])
        assert math.hypot(*(navigator.goal_pose[:2] - compose(to_map, goal_true)[:2])) < 400.0
        robot = _SyntheticRobot(start, appearance, seed=run)
        taken = _drive(navigator, robot)
        error = math.hypot(*(robot.true[:2] - goal_true[:2]))
        heading = abs(math.degrees(wrap(robot.true[2] - goal_true[2])))
        if taken is not None and error <= 500 and heading <= 45:
            arrived += 1
    assert arrived >= 2


def test_a_bump_blocks_that_action_in_the_plan_at_once():
    model = _wander_model()
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), epsilon=0.0)
    navigator.set_goal_pose(model.poses[400])
    navigator.observe_features(model.appearances[10])
    state = navigator.localization.state
    move = ACTIONS.index("move")
    before = navigator.planner_model.successor[state, move]
    navigator.report("move", "stalled")
    assert before != state
    assert navigator.planner_model.successor[state, move] == state


@pytest.mark.parametrize("block_around", [True, False])
def test_a_bump_blocks_the_drive_from_where_the_back_off_lands(block_around):
    """Someone stepped in front at once (0 mm driven, by odometry) and the robot backed off 300 mm: from
    there the same drive meets them too, so it is blocked as well (``block_around``); else it is tried."""
    model = _wander_model()
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), epsilon=0.0, block_around=block_around)
    navigator.set_goal_pose(model.poses[400])
    planner, move = navigator.planner_model, ACTIONS.index("move")
    for pose in model.poses:  # a picture's pose whose back-off lands where the plan may drive on
        back = int(planner.states_of(compose(pose, np.array([-300.0, 0.0, 0.0]))[None])[0])
        if back >= 0 and planner.successor[back, move] != back:
            break
    navigator.observe_true_pose(pose)
    navigator.report("move", "obstacle", 0.0)
    assert planner.successor[navigator.localization.state, move] == navigator.localization.state
    assert bool(planner.successor[back, move] == back) is block_around


@pytest.mark.parametrize("reopen_after", [0, 3])
def test_a_blocked_way_opens_again_after_reopen_after_actions(reopen_after):
    """Someone walking by blocks a way for a moment: with ``reopen_after`` the plan
    tries it again that many actions later; with 0 it stays blocked."""
    model = _wander_model()
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), epsilon=0.0, reopen_after=reopen_after)
    navigator.set_goal_pose(model.poses[400])
    navigator.observe_features(model.appearances[10])
    state, move = navigator.localization.state, ACTIONS.index("move")
    before = navigator.planner_model.successor[state, move]
    values = navigator.values
    navigator.report("move", "obstacle")
    for _ in range(2):
        navigator.report("left")
    assert navigator.planner_model.successor[state, move] == state
    navigator.report("left")
    reopened = bool(navigator.planner_model.successor[state, move] == before)
    assert reopened is (reopen_after == 3)
    if reopened:
        assert np.allclose(navigator.values, values)  # the plan solved again


def _alignment(estimated, truth):
    from brain.learning.map_quality import align_rigid

    return align_rigid(estimated, truth)


def test_a_goal_picture_from_nowhere_the_robot_has_been_is_refused():
    appearance = Appearance(seed=1)
    model, _, _ = _model([wander(300, seed=10)], appearance)
    navigator = PoseNavigator(model, rng=np.random.default_rng(0))
    with pytest.raises(Exception, match="matches no training picture"):
        navigator.set_goal_features(Appearance(seed=99)(np.array([[2000.0, 2000.0, 0.0]]))[0])


def test_a_look_alike_goal_picture_gives_both_places_as_goal_hypotheses():
    appearance = Appearance(seed=1)
    a, b = np.array([1500.0, 1000.0, 0.0]), np.array([2500.0, 3000.0, 0.0])
    appearance.look_alikes.append((a, b))
    model, result, truth = _model([wander(1500, seed=8)], appearance)
    to_map = inverse(_alignment(result.poses, truth))
    navigator = PoseNavigator(model, rng=np.random.default_rng(0))
    navigator.set_goal_features(appearance(a[None])[0])
    places = [compose(inverse(to_map), h) for h in navigator._hypotheses]
    near = lambda target: any(math.hypot(*(p[:2] - target[:2])) < 500.0 for p in places)
    assert len(places) >= 2 and near(a) and near(b)


def _two_laps(turn_slip: float) -> Walk:
    """Twice around a 6 x 3 m loop, the odometry counting each 90 deg turn
    ``turn_slip`` more: back at the start, it is far past the gate."""
    legs = (["move"] * 12 + ["left"] + ["move"] * 6 + ["left"]) * 2
    script = [ACTIONS.index(a) for a in legs * 2]
    true, odom = np.array([500.0, 500.0, 0.0]), np.zeros(3)
    truth, odometry = [], []
    for a in script:
        truth.append(true.copy())
        odometry.append(odom.copy())
        motion = np.array(MOTIONS[ACTIONS[a]])
        true = compose(true, motion)
        odom = compose(odom, motion * [1.0, 1.0, 1.0 + turn_slip])
    return Walk(np.array(truth), np.array(odometry), np.array(script), ["done"] * len(script))


def test_a_loop_closed_after_the_odometry_drifted_past_the_gate_bends_the_path_since():
    data, truth = _map_input([_two_laps(turn_slip=0.15)], Appearance(seed=1))
    second_lap = len(truth) // 2  # truly back at the first picture's pose
    drift = relative(data.odometry[0], data.odometry[second_lap])
    assert math.hypot(drift[0], drift[1]) > 2 * MapSettings().gate_mm
    never = build_pose_map(data, MapSettings(loop_votes=10 ** 6, global_guess=False))  # no vote may close a loop
    assert trajectory_error(never.poses, truth).rmse_mm > 1000.0
    # Closed by the placement's vote, by the global guess over every match, and by both (the default).
    for closed in (build_pose_map(data, MapSettings(global_guess=False)),
                   build_pose_map(data, MapSettings(loop_votes=10 ** 6)), build_pose_map(data)):
        assert trajectory_error(closed.poses, truth).rmse_mm < 0.1 * trajectory_error(never.poses, truth).rmse_mm
        aligned = compose(_alignment(closed.poses, truth), closed.poses)
        assert math.hypot(*(aligned[second_lap, :2] - truth[second_lap, :2])) < 150.0


def test_the_belief_action_values_weigh_each_particles_plan_by_its_weight():
    """QMDP: with the belief split over two lattice poses, every action's value
    is the weighed mean of theirs; particles outside free space count for nothing."""
    model = _wander_model()
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), qmdp=True)
    navigator.set_goal_pose(model.poses[400])
    planner = navigator.planner_model
    a, b = model.poses[10], model.poses[200]
    outside = np.array([1e7, 1e7, 0.0])
    q = planner.q(planner.states_of(np.stack([a, b])))
    both = planner.belief_q(np.stack([a, b, outside]), np.array([0.75, 0.25, 0.5]))
    finite = np.isfinite(q).all(axis=0)
    assert finite.any() and not np.allclose(q[0, finite], q[1, finite])
    assert np.allclose(both[finite], 0.75 * q[0, finite] + 0.25 * q[1, finite])
    assert np.all(np.isneginf(both[~planner.selectable]))
    assert np.all(np.isneginf(planner.belief_q(outside[None], np.ones(1))))


def test_a_turn_ends_on_the_lattice_axes_by_the_believed_heading():
    model = _wander_model()
    left, right, move = (ACTIONS.index(a) for a in ("left", "right", "move"))
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), epsilon=0.0)
    navigator.set_goal_pose(model.poses[400])
    navigator.observe_true_pose(np.array([1000.0, 1000.0, math.radians(100.0)]))  # 10 deg past the axis
    assert navigator._squared(left) == pytest.approx(80.0, abs=0.5)  # ends at 180, not 190
    assert navigator._squared(right) == pytest.approx(-100.0, abs=0.5)  # ends at 0, not 10
    assert navigator._squared(move) is None
    navigator.observe_true_pose(np.array([1000.0, 1000.0, math.radians(-140.0)]))  # ends 40 deg off -90: squared
    assert navigator._squared(left) == pytest.approx(50.0, abs=0.5)
    narrow = PoseNavigator(model, rng=np.random.default_rng(0), epsilon=0.0, square_turns=30.0)
    narrow.set_goal_pose(model.poses[400])
    narrow.observe_true_pose(np.array([1000.0, 1000.0, math.radians(-140.0)]))
    assert narrow._squared(left) is None  # within 30 deg only: too far to tell
    unsquared = PoseNavigator(model, rng=np.random.default_rng(0), epsilon=0.0, square_turns=0.0)
    unsquared.set_goal_pose(model.poses[400])
    unsquared.observe_true_pose(np.array([1000.0, 1000.0, math.radians(100.0)]))
    assert unsquared._squared(left) is None
    choice = navigator.next_action()
    assert choice.rotation_deg is None or choice.name in ("left", "right")


def test_a_belief_a_look_alike_pulled_to_the_goal_does_not_stop_the_robot():
    """Two thirds of the particles at the goal, spread over its headings (a far look-alike's picture drew
    them there at once), the densest third where the robot drove: the belief's estimate stands 2 m from
    the goal, and the robot goes on; once the estimate is there too, it stops."""
    from brain.learning.pose_belief import PoseEstimate

    model = _wander_model()
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), epsilon=0.0)
    goal = model.poses[400]
    navigator.set_goal_pose(goal)
    rng = np.random.default_rng(3)
    spread = goal + np.column_stack([rng.normal(0.0, 80.0, (266, 2)), rng.uniform(-0.6, 0.6, 266)])
    elsewhere = np.repeat((goal + [2000.0, 0.0, 0.0])[None], 134, axis=0)
    for poses in (np.vstack([spread, elsewhere]), spread):
        navigator.filter.poses, navigator.filter.weights = poses, np.full(len(poses), 1.0 / len(poses))
        here = navigator.filter.estimate(*navigator.place_sigma)
        navigator._estimate = PoseEstimate(tuple(here), 1.0, int(navigator.planner_model.states_of(here[None])[0]), 0.0)
        assert navigator.filter.mass_near(goal, *navigator.arrive) >= navigator.arrive_confidence
        assert navigator.at_goal is (len(poses) == len(spread))


def test_a_homing_move_ends_at_the_goal_discs_centre_not_a_step_past_it():
    """Arrived by the belief, the goal picture magnified (it was taken ahead): the robot moves on. From
    250 mm behind the goal place the whole step ended 250 mm past it (traced on the default arena: then
    turns to and fro at the disc's edge); the drive ends at the disc's centre instead."""
    model = _wander_model()
    navigator = PoseNavigator(model, rng=np.random.default_rng(0), epsilon=0.0)
    planner = navigator.planner_model
    goal = np.array([2050.0, 2050.0, 0.0])  # a lattice cell's centre, facing along an axis
    navigator.set_goal_pose(goal)
    behind = goal - [250.0, 0.0, 0.0]
    assert planner.free.is_free(np.array([behind, goal, goal + [250.0, 0.0, 0.0]])).all()
    navigator.observe_true_pose(behind)
    navigator._homing = True
    choice = navigator.next_action()
    assert choice.name == model.actions[navigator._forward] == "move"
    assert choice.distance_mm == pytest.approx(200.0) or choice.distance_mm == pytest.approx(300.0)
    assert planner.shortened(int(planner.states_of(goal[None])[0]), navigator._forward) is None  # there: no nearer end


def test_on_a_tie_between_driving_on_and_turning_the_robot_drives_on():
    """Routes of one length tie (north then east, or east then north); a turn taken on a tie
    commits to a route the next picture's belief, a cell over, may value a step worse, and the
    robot turned back (traced on the default arena: scenario 1 from start a, median actions 21 -> 13
    on the same day with this rule)."""
    model = _wander_model()
    picks = set()
    for seed in range(8):
        navigator = PoseNavigator(model, rng=np.random.default_rng(seed), epsilon=0.0)
        navigator.set_goal_pose(model.poses[400])
        navigator.observe_true_pose(np.array([1000.0, 1000.0, 0.0]))
        navigator._belief_q_row = lambda: np.full(len(ACTIONS), 50.0)  # move, left and right alike
        picks.add(navigator.next_action().name)
    assert picks == {"move"}

"""The navigator on synthetic worlds that are neither the Pioneer nor the simulator:
a grid with compass actions, seen as noisy feature vectors or as pictures of
another size."""

import cv2
import numpy as np
import pytest

from brain.learning.errors import LearningError
from brain.model_store import Model, load_model, save_model
from brain.learning.navigator import Navigator, StateBelief
from brain.learning.phog import PhogSettings, phog_descriptor
from brain.learning.states import StateQuantizer
from brain.learning.transitions import TransitionCounts

COMPASS = {"north": (0, 1), "south": (0, -1), "east": (1, 0), "west": (-1, 0)}


class GridWorld:
    """side x side cells; a compass move goes one cell (walls stop it) and slips to
    a random other move with probability ``slip``."""

    def __init__(self, side, slip=0.1):
        self.side, self.slip = side, slip

    def cell(self, x, y):
        return y * self.side + x

    def step(self, cell, action, rng):
        if rng.random() < self.slip:
            action = list(COMPASS)[rng.integers(4)]
        dx, dy = COMPASS[action]
        x, y = cell % self.side, cell // self.side
        x, y = min(max(x + dx, 0), self.side - 1), min(max(y + dy, 0), self.side - 1)
        return self.cell(x, y)


def explore(world, quantizer, observe, steps, rng, actions=tuple(COMPASS)):
    """A random walk using ``actions``, localized by nearest centre as ``brain
    process`` would; the model knows all compass actions."""
    cell = 0
    states, taken = [], []
    for _ in range(steps):
        states.append(int(quantizer.assign(observe(cell, rng)[None, :])[0]))
        action = actions[rng.integers(len(actions))]
        taken.append(action)
        cell = world.step(cell, action, rng)
    return TransitionCounts.from_episodes(quantizer.n_states, list(COMPASS), [(states, taken)])


def feature_world(side=5, dimension=12, noise=0.05, seed=0):
    rng = np.random.default_rng(seed)
    centres = rng.random((side * side, dimension)).astype(np.float32)

    def observe(cell, rng):
        return (centres[cell] + rng.normal(0, noise, dimension)).astype(np.float32)

    quantizer = StateQuantizer(centres, radii=np.full(side * side, noise * np.sqrt(dimension)))
    return GridWorld(side), quantizer, observe


def drive(navigator, world, observe, start, rng, max_steps):
    cell = start
    for step in range(max_steps):
        navigator.observe_features(observe(cell, rng))
        if navigator.at_goal:
            return step, cell
        choice = navigator.next_action()
        cell = world.step(cell, choice.name, rng)
        navigator.report(choice.name, "done")
    return None, cell


@pytest.mark.parametrize("planner", ["value-iteration", "policy-iteration", "prioritized-sweeping"])
def test_the_navigator_reaches_the_goal_with_compass_actions(planner):
    world, quantizer, observe = feature_world()
    rng = np.random.default_rng(1)
    counts = explore(world, quantizer, observe, 3000, rng)
    model = Model(settings=PhogSettings(), quantizer=quantizer, counts=counts)
    navigator = Navigator(model, epsilon=0.1, planner=planner, rng=np.random.default_rng(2))
    goal = world.cell(4, 4)
    assert navigator.set_goal_features(observe(goal, rng)) == [goal]
    before = counts.total_transitions()
    lengths = []
    for trial in range(5):
        navigator.forget_position()
        steps, cell = drive(navigator, world, observe, world.cell(0, 0), rng, max_steps=60)
        assert steps is not None and cell == goal
        lengths.append(steps)
    # 8 moves is the shortest way; slips and exploration cost a few more
    assert np.mean(lengths) < 16
    assert counts.total_transitions() == before + sum(lengths)


def test_learning_while_driving_opens_a_route_the_model_never_saw():
    world = GridWorld(4, slip=0.0)
    _, quantizer, observe = feature_world(side=4, seed=3)
    rng = np.random.default_rng(4)
    # the training walk never went east: the goal to the east is unreachable in the model
    counts = explore(world, quantizer, observe, 800, rng, actions=("north", "south", "west"))
    assert not counts.known()[:, 2].any()
    model = Model(settings=PhogSettings(), quantizer=quantizer, counts=counts)
    navigator = Navigator(model, epsilon=0.0, rng=np.random.default_rng(5))
    goal = world.cell(3, 0)
    navigator.set_goal_state(goal)
    assert navigator.values[world.cell(2, 0)] == 0.0
    navigator.observe_features(observe(world.cell(2, 0), rng))
    # no known action leads anywhere useful: it picks one; keep trying east by hand
    navigator.report("east", "done")
    navigator.observe_features(observe(goal, rng))
    assert navigator.at_goal
    assert navigator.values[world.cell(2, 0)] == pytest.approx(90.0, abs=0.5)
    navigator.set_goal_state(goal)  # a full replan agrees with the swept values
    assert navigator.values[world.cell(2, 0)] == pytest.approx(90.0, abs=0.5)


def test_the_bayes_filter_tells_look_alike_places_apart_from_history():
    # a corridor of 10 places where places 2 and 7 look exactly the same
    rng = np.random.default_rng(6)
    centres = rng.random((10, 8)).astype(np.float32)
    centres[7] = centres[2]
    quantizer = StateQuantizer(centres, radii=np.full(10, 0.05))
    counts = TransitionCounts(10, ["forward", "back"])
    for s in range(9):
        counts.add(s, "forward", s + 1, count=20)
        counts.add(s + 1, "back", s, count=20)
    navigator = Navigator(Model(settings=PhogSettings(), quantizer=quantizer, counts=counts),
                          learn=False, rng=np.random.default_rng(7))
    for place in range(10):
        seen = navigator.observe_features(centres[place] + rng.normal(0, 0.01, 8))
        assert seen.state == place
        navigator.report("forward")
    # the nearest centre alone cannot tell: it names 2 for place 7
    assert quantizer.localize(centres[7]).state == 2
    # walking back from the end reaches 7 again, seen as 7, not 2
    navigator.forget_position()
    for place in (9, 8, 7):
        seen = navigator.observe_features(centres[place])
        navigator.report("back")
    assert seen.state == 7 and seen.confidence > 0.9


def test_an_action_the_model_never_saw_makes_the_belief_forget():
    world, quantizer, observe = feature_world(side=3)
    rng = np.random.default_rng(13)
    counts = explore(world, quantizer, observe, 300, rng)
    navigator = Navigator(Model(settings=PhogSettings(), quantizer=quantizer, counts=counts),
                          rng=rng)
    navigator.observe_features(observe(0, rng))
    navigator.report("east")
    navigator.observe_features(observe(1, rng))
    assert navigator.belief.probabilities[1] > 0.99
    before = counts.total_transitions()
    navigator.report("escape", "done")
    # a view halfway between places 1 and 4: only the history could tell them apart
    seen = navigator.observe_features((quantizer.centres[1] + quantizer.centres[4]) / 2)
    # the belief is what a robot just switched on would believe after that view
    fresh = StateBelief(9, navigator.belief.scale, navigator.belief.floor)
    fresh.correct(seen.distances)
    assert navigator.belief.probabilities == pytest.approx(fresh.probabilities)
    one, four = navigator.belief.probabilities[[1, 4]]
    assert one == pytest.approx(four, abs=0.01) and one > 0.3
    assert counts.total_transitions() == before


def test_belief_recovers_from_a_wrong_prior():
    belief = StateBelief(3, scale=0.1, floor=0.02)
    belief.probabilities = np.array([1.0, 0.0, 0.0])
    for _ in range(3):
        belief.correct(np.array([1.0, 0.0, 1.0]))
    assert belief.most_probable == 1


def picture_of(cell, rng, size=(72, 96)):
    """Another camera: 96 x 72 grey-ish pictures, a pattern of bars per place."""
    pattern = np.random.default_rng(100 + cell)
    image = np.full(size + (3,), 40, dtype=np.uint8)
    for _ in range(6):
        x0, y0 = pattern.integers(0, size[1] - 20), pattern.integers(0, size[0] - 20)
        angle = pattern.uniform(0, np.pi)
        x1, y1 = int(x0 + 30 * np.cos(angle)), int(y0 + 30 * np.sin(angle))
        cv2.line(image, (int(x0), int(y0)), (x1, y1), (220, 220, 220), 3)
    noise = rng.integers(-6, 7, image.shape)
    return np.clip(image.astype(int) + noise, 0, 255).astype(np.uint8)


def test_pictures_from_another_camera_and_a_saved_model(tmp_path):
    world = GridWorld(3, slip=0.0)
    rng = np.random.default_rng(8)
    settings = PhogSettings()
    samples = np.array([[phog_descriptor(picture_of(c, rng), settings) for _ in range(3)]
                        for c in range(9)])
    spread = np.sqrt(((samples - samples.mean(axis=1, keepdims=True)) ** 2).sum(-1).mean())
    quantizer = StateQuantizer(samples.mean(axis=1), radii=np.full(9, spread))

    def observe(cell, rng):
        return phog_descriptor(picture_of(cell, rng), settings)

    counts = explore(world, quantizer, observe, 400, rng)
    save_model(tmp_path, Model(settings=settings, quantizer=quantizer, counts=counts))
    navigator = Navigator(load_model(tmp_path, expected_settings=settings), epsilon=0.0,
                          rng=np.random.default_rng(9))
    navigator.set_goal_picture(picture_of(8, rng))
    assert navigator.goal_states == [8]
    cell = 0
    for _ in range(12):
        navigator.observe(picture_of(cell, rng), odom_pose=(0.0, 0.0, 90.0))
        if navigator.at_goal:
            break
        choice = navigator.next_action()
        assert choice.name in COMPASS and choice.greedy
        cell = world.step(cell, choice.name, rng)
        navigator.report(choice.name, "done")
    assert navigator.at_goal and cell == 8


def test_the_random_planner_never_claims_a_greedy_choice():
    world, quantizer, observe = feature_world(side=3)
    rng = np.random.default_rng(12)
    counts = explore(world, quantizer, observe, 300, rng)
    navigator = Navigator(Model(settings=PhogSettings(), quantizer=quantizer, counts=counts),
                          planner="random", epsilon=0.0, rng=rng)
    navigator.set_goal_state(8)
    navigator.observe_features(observe(0, rng))
    choices = [navigator.next_action() for _ in range(60)]
    assert not any(choice.greedy for choice in choices)
    assert {choice.name for choice in choices} == set(COMPASS)


def test_misuse_is_a_learning_error():
    world, quantizer, observe = feature_world(side=2)
    counts = explore(world, quantizer, observe, 50, np.random.default_rng(10))
    navigator = Navigator(Model(settings=PhogSettings(), quantizer=quantizer, counts=counts))
    with pytest.raises(LearningError, match="observe"):
        navigator.next_action()
    navigator.observe_features(observe(0, np.random.default_rng(11)))
    with pytest.raises(LearningError, match="set a goal"):
        navigator.next_action()
    with pytest.raises(LearningError, match="goal states"):
        navigator.set_goal_state(99)


def two_state_model():
    quantizer = StateQuantizer(np.array([[0.0, 0.0], [10.0, 0.0]], np.float32), radii=np.array([1.0, 1.0]))
    counts = TransitionCounts(2, ["stay", "go"])
    for _ in range(5):
        counts.add(0, "stay", 0)
        counts.add(0, "go", 1)
        counts.add(1, "go", 0)
        counts.add(1, "stay", 1)
    return Model(settings=PhogSettings(), quantizer=quantizer, counts=counts)


def test_the_goal_state_alone_is_not_the_goal_when_the_picture_is_far_from_it():
    navigator = Navigator(two_state_model(), epsilon=0.0, rng=np.random.default_rng(0), goal_match=2.0)
    navigator.set_goal_features(np.array([0.9, 0.0], np.float32))
    navigator.observe_features(np.array([-1.5, 0.0], np.float32))  # the goal's state, 2.4 radii off
    assert navigator.localization.state == 0 and not navigator.at_goal
    # searching inside the goal state prefers the action that keeps it there
    assert navigator.next_action().name == "stay"
    navigator.report("stay")
    navigator.observe_features(np.array([0.5, 0.0], np.float32))
    assert navigator.at_goal


def test_belief_weighted_action_selection_stays_within_known_actions():
    navigator = Navigator(two_state_model(), epsilon=0.0, rng=np.random.default_rng(0))
    navigator.set_goal_state(0)
    navigator.observe_features(np.array([10.0, 0.0], np.float32))
    choice = navigator.next_action()
    assert choice.name == "go" and choice.state == 1
    with pytest.raises(LearningError, match="action_selection"):
        Navigator(two_state_model(), action_selection="vote")


def test_repeat_unchanged_plans_on_where_an_action_leads_once_the_state_changes():
    model = two_state_model()
    model.counts.add(1, "stay", 0)  # "stay" from 1 sometimes reaches 0
    navigator = Navigator(model, epsilon=0.0, rng=np.random.default_rng(0), repeat_unchanged=True)
    navigator.set_goal_state(0)
    planned = navigator._planning_transitions()
    n = model.n_states
    stay = model.counts.action_index("stay")
    assert planned[stay * n + 1].toarray()[0].tolist() == [1.0, 0.0]  # self-loop dropped, renormalised
    assert planned[stay * n + 0].toarray()[0].tolist() == [1.0, 0.0]  # never left: self-loop kept
    navigator.observe_features(np.array([10.0, 0.0], np.float32))
    navigator.report("go")
    navigator.observe_features(np.array([0.0, 0.0], np.float32))  # learning drops the cached plan model
    assert navigator._T_plan is None or navigator._T_plan is not planned

import numpy as np
import pytest

from brain.learning.errors import LearningError
from brain.learning.transitions import TransitionCounts

ACTIONS = ["forward", "left", "right", "obstacle"]


def hand_made_log():
    # states of consecutive pictures and the action taken after each picture
    states = [0, 1, 1, 2, 0, 1, 2]
    actions = ["forward", "forward", "left", "obstacle", "forward", "left", "right"]
    return states, actions


def test_probabilities_from_a_hand_made_log():
    states, actions = hand_made_log()
    counts = TransitionCounts.from_episodes(3, ACTIONS, [(states, actions)])
    # steps: 0-f->1, 1-f->1, 1-l->2, 2-o->0, 0-f->1, 1-l->2; the last action has no outcome
    assert counts.total_transitions() == 6
    T_forward, T_left, T_right, T_obstacle = (t.toarray() for t in counts.probabilities())
    assert T_forward[0].tolist() == [0, 1, 0]
    assert T_forward[1].tolist() == [0, 1, 0]
    assert T_left[1].tolist() == [0, 0, 1]
    assert T_obstacle[2].tolist() == [1, 0, 0]
    assert not T_right.any()
    visits = counts.visits()
    assert visits[0, 0] == 2 and visits[1, 1] == 2 and visits[2, 3] == 1
    assert counts.known()[2].tolist() == [False, False, False, True]


def test_stochastic_outcomes_are_maximum_likelihood_fractions():
    counts = TransitionCounts(3, ["go"])
    for next_state, times in ((0, 1), (1, 3), (2, 4)):
        for _ in range(times):
            counts.add(0, "go", next_state, reward=2.0)
    counts.add(0, "go", 2, reward=-6.0)
    T = counts.probabilities()[0].toarray()
    assert T[0] == pytest.approx([1 / 9, 3 / 9, 5 / 9])
    assert counts.rewards()[0, 0] == pytest.approx((8 * 2.0 - 6.0) / 9)
    assert counts.rewards()[1, 0] == 0.0


def test_stacked_layout_is_action_major():
    counts = TransitionCounts(2, ["a", "b"])
    counts.add(0, "a", 1)
    counts.add(1, "b", 0)
    stacked = counts.stacked_probabilities().toarray()
    assert stacked.shape == (4, 2)
    assert stacked.tolist() == [[0, 1], [0, 0], [0, 0], [1, 0]]


def test_updates_with_new_experience_change_the_estimate():
    states, actions = hand_made_log()
    counts = TransitionCounts.from_episodes(3, ACTIONS, [(states, actions)])
    counts.add(1, "forward", 2)
    counts.add(1, "forward", 2)
    cols, probs = counts.next_state_probabilities(1, "forward")
    assert cols.tolist() == [1, 2] and probs == pytest.approx([1 / 3, 2 / 3])
    assert counts.probabilities()[0][1].toarray().ravel() == pytest.approx([0, 1 / 3, 2 / 3])


def test_episodes_never_join():
    counts = TransitionCounts.from_episodes(2, ["x"], [([0], ["x"]), ([1, 1], ["x", "x"])])
    assert counts.total_transitions() == 1
    assert counts.probabilities()[0].toarray().tolist() == [[0, 0], [0, 1]]


def test_any_action_names_and_round_trip():
    counts = TransitionCounts.from_episodes(
        4, ["north", "south", "east", "west"],
        [([0, 1, 3, 2], ["east", "north", "west"], [0.0, 1.0, -1.0])])
    counts.add(2, "south", 0)  # still pending when saved
    again = TransitionCounts.from_arrays(counts.to_arrays())
    assert again.actions == ["north", "south", "east", "west"]
    assert (again.stacked_counts() != counts.stacked_counts()).nnz == 0
    assert np.array_equal(again.rewards(), counts.rewards())


def test_bad_input_is_a_learning_error():
    counts = TransitionCounts(2, ["a"])
    with pytest.raises(LearningError, match="unknown action 'b'"):
        counts.add(0, "b", 1)
    with pytest.raises(LearningError, match="state 5"):
        counts.add(5, "a", 1)
    with pytest.raises(LearningError, match="distinct"):
        TransitionCounts(2, ["a", "a"])
    arrays = counts.to_arrays()
    arrays["visits"] = np.ones((2, 1))
    with pytest.raises(LearningError, match="disagree"):
        TransitionCounts.from_arrays(arrays)
    del arrays["visits"]
    with pytest.raises(LearningError, match="visits"):
        TransitionCounts.from_arrays(arrays)

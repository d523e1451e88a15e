import numpy as np
import pytest
import scipy.sparse as sp

from brain.learning.errors import LearningError
from brain.learning.policy import choose_action, epsilon_greedy
from brain.learning.policy_iteration import policy_iteration
from brain.learning.prioritized_sweeping import PrioritizedSweeper
from brain.learning.q_learning import QLearner
from brain.learning.transitions import TransitionCounts
from brain.learning.value_iteration import NO_ACTION, value_iteration

LEFT, RIGHT = 0, 1


def chain(n_states=4, success=1.0):
    """A corridor: 'right' moves one cell right with probability ``success`` (else
    stays), 'left' moves one cell left; state 0 never tried 'left'."""
    counts = TransitionCounts(n_states, ["left", "right"])
    for s in range(n_states - 1):
        counts.add(s, "right", s + 1, count=success * 10)
        if success < 1:
            counts.add(s, "right", s, count=(1 - success) * 10)
    for s in range(1, n_states):
        counts.add(s, "left", s - 1)
    return counts


def random_model(n_states, n_actions, seed, successors=5):
    rng = np.random.default_rng(seed)
    rows = np.repeat(np.arange(n_states * n_actions), successors)
    cols = rng.integers(0, n_states, rows.size)
    T = sp.csr_matrix((rng.random(rows.size), (rows, cols)), shape=(n_states * n_actions, n_states))
    T.sum_duplicates()
    T = sp.csr_matrix(sp.diags(1 / np.asarray(T.sum(axis=1)).ravel()) @ T)
    R = rng.uniform(-1, 0, (n_states, n_actions))
    return T, R


def test_value_iteration_solves_the_deterministic_chain_by_hand():
    counts = chain()
    plan = value_iteration(counts.stacked_probabilities(), counts.rewards(), 2, [3],
                           goal_value=100.0, discount=0.9, threshold=1e-9)
    assert plan.converged
    assert plan.values == pytest.approx([72.9, 81.0, 90.0, 100.0])
    assert plan.policy[:3].tolist() == [RIGHT, RIGHT, RIGHT]
    assert plan.q[0, LEFT] == -np.inf  # never tried, never chosen


def test_value_and_policy_iteration_agree_on_a_stochastic_chain():
    counts = chain(success=0.8)
    # V(2) = 0.9 (0.8 * 100 + 0.2 V(2))
    v2 = 72 / (1 - 0.18)
    v1 = 0.9 * 0.8 * v2 / (1 - 0.18)
    for plan in (value_iteration(counts.stacked_probabilities(), None, 2, [3], threshold=1e-10),
                 policy_iteration(counts.stacked_probabilities(), None, 2, [3])):
        assert plan.values[[1, 2, 3]] == pytest.approx([v1, v2, 100.0])
        assert plan.policy[:3].tolist() == [RIGHT, RIGHT, RIGHT]


def test_planners_agree_on_a_random_model_with_step_costs():
    T, R = random_model(200, 3, seed=1)
    goals = [5, 17]
    vi = value_iteration(T, R, 3, goals, threshold=1e-9)
    pi = policy_iteration(T, R, 3, goals)
    assert vi.converged and pi.converged
    assert vi.values == pytest.approx(pi.values, abs=1e-6)
    assert np.array_equal(vi.policy, pi.policy)
    assert pi.iterations < vi.iterations


def test_states_without_known_actions_keep_zero_and_no_policy():
    counts = TransitionCounts(3, ["go"])
    counts.add(0, "go", 1)
    plan = value_iteration(counts.stacked_probabilities(), None, 1, [1])
    assert plan.values.tolist() == [90.0, 100.0, 0.0]
    assert plan.policy[2] == NO_ACTION


def test_action_mask_forbids_an_action_the_robot_cannot_choose():
    counts = chain()
    counts.add(1, "left", 3, count=100)  # a lucky shortcut, but only when suffered
    mask = np.ones((4, 2), dtype=bool)
    mask[:, LEFT] = False
    plan = value_iteration(counts.stacked_probabilities(), None, 2, [3], action_mask=mask)
    assert plan.policy[1] == RIGHT


def test_bad_planner_input():
    counts = chain()
    with pytest.raises(LearningError, match="discount"):
        value_iteration(counts.stacked_probabilities(), None, 2, [3], discount=1.0)
    with pytest.raises(LearningError, match="goal"):
        value_iteration(counts.stacked_probabilities(), None, 2, [])
    with pytest.raises(LearningError, match="shape"):
        value_iteration(counts.stacked_probabilities(), None, 3, [3])


@pytest.mark.parametrize("exact", [True, False], ids=["small-backups", "figure-4"])
def test_prioritized_sweeping_converges_to_value_iteration(exact):
    T, R = random_model(300, 4, seed=2)
    vi = value_iteration(T, R, 4, [0], threshold=1e-8)
    sweeper = PrioritizedSweeper(T, R, 4, [0], max_updates=10**7, min_priority=1e-8,
                                 exact_priorities=exact)
    sweeper.sweep_all()
    assert sweeper.pending == 0
    assert sweeper.values == pytest.approx(vi.values, abs=1e-5)
    # the goal (state 0) is absorbing: its action is meaningless
    assert np.array_equal(sweeper.result().policy[1:], vi.policy[1:])


@pytest.mark.parametrize("exact", [True, False], ids=["small-backups", "figure-4"])
def test_one_changed_count_update_matches_a_full_replan(exact):
    rng = np.random.default_rng(3)
    n_states, n_actions = 400, 4
    counts = TransitionCounts(n_states, [f"a{i}" for i in range(n_actions)])
    s = rng.integers(0, n_states, 6000)
    counts.add_many(s, rng.integers(0, n_actions, s.size),
                    (s + rng.integers(-3, 4, s.size)) % n_states)
    goals = [7]
    before = value_iteration(counts.stacked_probabilities(), None, n_actions, goals,
                             threshold=1e-9)
    sweeper = PrioritizedSweeper(counts.stacked_probabilities(), None, n_actions, goals,
                                 max_updates=10**6, min_priority=1e-9,
                                 initial_values=before.values, exact_priorities=exact)
    # a big change: state 300, action a0 now mostly leads straight to the goal
    counts.add(300, "a0", 7, count=50)
    cols, probs = counts.next_state_probabilities(300, "a0")
    updates = sweeper.update_transition(300, 0, cols, probs)
    after = value_iteration(counts.stacked_probabilities(), None, n_actions, goals,
                            threshold=1e-9)
    assert np.abs(after.values - before.values).max() > 1.0
    assert sweeper.values == pytest.approx(after.values, abs=1e-6)
    assert 0 < updates < 50 * n_states
    # a pair never tried before becomes known
    counts.add(8, "a1", 7)
    cols, probs = counts.next_state_probabilities(8, "a1")
    sweeper.update_transition(8, 1, cols, probs)
    after = value_iteration(counts.stacked_probabilities(), None, n_actions, goals,
                            threshold=1e-9)
    assert sweeper.values == pytest.approx(after.values, abs=1e-6)


@pytest.mark.parametrize("exact", [True, False], ids=["small-backups", "figure-4"])
def test_u_max_bounds_the_work_of_one_sweep_and_the_rest_carries_over(exact):
    T, R = random_model(300, 4, seed=4)
    sweeper = PrioritizedSweeper(T, R, 4, [0], max_updates=25, min_priority=1e-8,
                                 exact_priorities=exact)
    assert sweeper.sweep_all() == 25
    assert sweeper.pending > 0
    while sweeper.sweep():
        pass
    vi = value_iteration(T, R, 4, [0], threshold=1e-8)
    assert sweeper.values == pytest.approx(vi.values, abs=1e-5)


def test_exact_priorities_need_fewer_backups_for_the_same_answer():
    T, R = random_model(500, 4, seed=9)
    backups = {}
    for exact in (True, False):
        sweeper = PrioritizedSweeper(T, R, 4, [3], max_updates=10**7, min_priority=1e-6,
                                     exact_priorities=exact)
        backups[exact] = sweeper.sweep_all()
        vi = value_iteration(T, R, 4, [3], threshold=1e-9)
        assert sweeper.values == pytest.approx(vi.values, abs=1e-4)
    assert backups[True] < backups[False]


def test_q_learning_converges_on_a_small_chain():
    n_states = 5

    def step(state, action, rng):
        return (min(state + 1, n_states - 1) if action == RIGHT else max(state - 1, 0)), 0.0

    learner = QLearner(n_states, 2, goal_states=[4], learning_rate=0.5, discount=0.9)
    lengths = learner.train_online(step, 0, episodes=300, max_steps=200, epsilon=0.3,
                                   rng=np.random.default_rng(5))
    assert learner.values == pytest.approx([65.61, 72.9, 81, 90, 100], abs=0.5)
    assert np.argmax(learner.q[:4], axis=1).tolist() == [RIGHT] * 4
    assert np.mean(lengths[-50:]) < np.mean(lengths[:5])


def test_q_learning_from_logged_steps_matches_value_iteration():
    counts = chain(n_states=5)
    states = [0, 1, 2, 3, 1, 2, 3, 4]
    actions = [RIGHT, RIGHT, RIGHT, LEFT, LEFT, LEFT, RIGHT, LEFT]
    next_states = [1, 2, 3, 2, 0, 1, 4, 3]
    learner = QLearner(5, 2, goal_states=[4], learning_rate=0.5)
    error = learner.train_logged(states, actions, np.zeros(8), next_states, epochs=400,
                                 rng=np.random.default_rng(6))
    plan = value_iteration(counts.stacked_probabilities(), None, 2, [4], threshold=1e-9)
    assert error < 1e-6
    assert learner.values[:4] == pytest.approx(plan.values[:4], abs=1e-4)


def test_epsilon_greedy_frequencies():
    rng = np.random.default_rng(7)
    q_row = np.array([1.0, 5.0, -np.inf, 5.0])
    picks = np.array([epsilon_greedy(q_row, 0.2, rng) for _ in range(30000)])
    frequencies = np.bincount(picks, minlength=4) / picks.size
    explore = 0.2 / 3
    assert frequencies == pytest.approx([explore, 0.4 + explore, 0.0, 0.4 + explore], abs=0.01)


def test_choose_action_flags_exploration_and_rejects_unknown_rows():
    rng = np.random.default_rng(8)
    assert choose_action(np.array([0.0, 3.0]), 0.0, rng).greedy
    assert not choose_action(np.array([0.0, 3.0]), 1.0, rng).greedy
    with pytest.raises(LearningError, match="no known action"):
        choose_action(np.array([-np.inf, -np.inf]), 0.1, rng)

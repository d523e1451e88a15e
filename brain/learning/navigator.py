"""The navigation API: from pictures to action names, learning while it drives.

``Navigator`` is what the navigate behaviour -- or any other program with a camera
and a set of named actions -- talks to (thesis 4.3.2, "Testing Behavior")::

    navigator = Navigator(model)                  # see brain.model_store.load_model
    navigator.set_goal_picture(goal_image)        # or set_goal_states([...])
    while True:
        navigator.observe(camera_image)           # where am I?
        if navigator.at_goal:
            break
        choice = navigator.next_action()          # ActionChoice(name, state, ...)
        outcome = robot.do(choice.name)           # the caller's business
        navigator.report(choice.name, outcome)    # what was actually done

Nothing here knows the Pioneer, the simulator or the thesis's three actions: the
action names come from the model, pictures from any camera (PHOG cells are relative
to the picture size), and a caller without pictures can pass feature vectors.

Where am I: a nearest-centre answer alone is fooled by look-alike scenes (thesis
2.4). ``StateBelief`` is a discrete Bayes filter over the states: the belief is
carried through the learned transition model by the reported action and multiplied
by an observation likelihood from the distances to every state's centre; the most
probable state wins. A look-alike elsewhere in the map is unlikely after the
robot's recent history, so it is not chosen. The filter lives in ``state_belief``.

Learning while driving: each report of (action, outcome) followed by the next
observation adds one count C(previous state, action, new state), and prioritized
sweeping brings the plan up to date in a few backups instead of a full replan.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from brain.learning.errors import LearningError
from brain.learning.model import Model
from brain.learning.phog import phog_descriptor
from brain.learning.policy import choose_action
from brain.learning.policy_iteration import policy_iteration
from brain.learning.prioritized_sweeping import PrioritizedSweeper
from brain.learning.state_belief import StateBelief, typical_radius
from brain.learning.states import Localization
from brain.learning.value_iteration import PlanResult, value_iteration

__all__ = ["ACTION_SELECTIONS", "PLANNERS", "ActionChoice", "Navigator", "StateBelief"]

# How a goal is first planned; learned steps are then always folded in by
# prioritized sweeping. "random" is the thesis's baseline: random actions.
PLANNERS = ("value-iteration", "policy-iteration", "prioritized-sweeping", "random")

# How the action is read off the plan: "most-probable" takes the Q-values of the most
# probable state (the thesis); "belief" weighs every state's Q-values by how probable
# the state is (QMDP, Littman, Cassandra & Kaelbling 1995): under look-alike scenes it
# prefers actions that are good wherever the robot may be.
ACTION_SELECTIONS = ("belief", "most-probable")
_BELIEF_MASS = 0.99  # QMDP over the most probable states holding this much belief
_UNKNOWN_ACTION = -1  # reported action the model has no column for


@dataclass(frozen=True)
class ActionChoice:
    """What to do next: the action's name, the state it was chosen in, how probable
    that state is (the belief, 0..1), and whether it is the plan's best action
    (False: an exploration draw, or no action of this state is known yet)."""

    name: str
    state: int
    confidence: float
    greedy: bool


class Navigator:
    """Localize, plan to a goal and choose actions on a learned ``Model``.

    ``epsilon``: exploration rate of the epsilon-greedy choice (0.1 in the thesis's
    experiments). ``goal_value``, ``discount`` and ``threshold`` [value units] set
    value iteration (thesis 4.3); ``min_priority`` (lambda) and ``max_updates``
    (U_max) the prioritized sweeping after each learned step. ``planner`` (one of
    PLANNERS) makes the first plan of a goal. ``learn`` False keeps the model
    unchanged. ``rng`` draws the exploration; pass a seeded generator for
    repeatable runs.
    """

    def __init__(self, model: Model, epsilon: float = 0.1, planner: str = "value-iteration",
                 rng: np.random.Generator | None = None, goal_value: float = 100.0,
                 discount: float = 0.9, threshold: float = 1e-3, min_priority: float = 1e-2,
                 max_updates: int = 1000, learn: bool = True,
                 observation_scale: float | None = None, belief_floor: float = 0.02,
                 action_selection: str = "belief", goal_match: float | None = 2.0,
                 repeat_unchanged: bool = False) -> None:
        if action_selection not in ACTION_SELECTIONS:
            raise LearningError(f"action_selection must be one of {', '.join(ACTION_SELECTIONS)}, "
                                f"not {action_selection!r}")
        self.action_selection = action_selection
        self.repeat_unchanged = repeat_unchanged
        if goal_match is not None and not goal_match > 0:
            raise LearningError(f"goal_match must be positive (or None), got {goal_match}")
        self.goal_match = goal_match
        self._goal_features: np.ndarray | None = None
        self._last_features: np.ndarray | None = None
        if not 0.0 <= epsilon <= 1.0:
            raise LearningError(f"epsilon must lie in [0, 1], got {epsilon}")
        if planner not in PLANNERS:
            raise LearningError(f"planner must be one of {', '.join(PLANNERS)}, not {planner!r}")
        if not model.selectable_actions:
            raise LearningError("the model has no action the robot may choose "
                                f"(all of {', '.join(model.actions)} are enforced)")
        self.model = model
        self.epsilon = float(epsilon)
        self.planner = planner
        self.rng = rng if rng is not None else np.random.default_rng()
        self.goal_value = float(goal_value)
        self.discount = float(discount)
        self.threshold = float(threshold)
        self.min_priority = float(min_priority)
        self.max_updates = int(max_updates)
        self.learn = learn
        counts = model.counts
        self._selectable = np.zeros((counts.n_states, counts.n_actions), dtype=bool)
        for name in model.selectable_actions:
            self._selectable[:, counts.action_index(name)] = True
        scale = observation_scale if observation_scale is not None else typical_radius(model)
        self.belief = StateBelief(counts.n_states, scale, belief_floor)
        self._goals: np.ndarray | None = None
        self._sweeper: PrioritizedSweeper | None = None
        self._T: sp.csr_matrix | None = None
        self._T_plan: sp.csr_matrix | None = None  # _T without self-loops, for repeat_unchanged
        self._localization: Localization | None = None
        self._reported: int | None = None  # action index since the last observation
        self._state_before_action: int | None = None
        self.last_outcome: str | None = None

    # ------------------------------------------------------------------ goal
    def set_goal_picture(self, image: np.ndarray, tolerance: float = 0.0) -> list[int]:
        """Aim at the state of a goal picture; returns the goal states.

        ``tolerance`` also marks every state at most that fraction farther from the
        picture than the nearest one (0.1: 10 % farther) -- several goal clusters,
        as thesis 5.4 suggests, so that a goal seen from a few centimetres off
        still counts as reached."""
        return self.set_goal_features(self.describe(image), tolerance)

    def set_goal_features(self, features: np.ndarray, tolerance: float = 0.0) -> list[int]:
        """``set_goal_picture`` for a feature vector instead of a picture."""
        if tolerance < 0:
            raise LearningError(f"goal tolerance must be >= 0, got {tolerance}")
        distances = self.model.quantizer.localize(np.asarray(features)).distances.astype(float)
        goals = np.flatnonzero(distances <= distances.min() * (1.0 + tolerance))
        chosen = self.set_goal_states(goals.tolist())
        self._goal_features = self.model.quantizer.embed(features)
        return chosen

    def set_goal_state(self, state: int) -> list[int]:
        return self.set_goal_states([state])

    def set_goal_states(self, states) -> list[int]:
        """Aim at one or more states and plan with the navigator's planner."""
        goals = np.unique(np.asarray(list(states), dtype=np.int64))
        if goals.size == 0 or goals.min() < 0 or goals.max() >= self.model.n_states:
            raise LearningError(f"goal states must be among 0..{self.model.n_states - 1}, "
                                f"got {np.asarray(list(states)).tolist()}")
        self._goals = goals
        self._goal_features = None  # a goal given as states has no picture to match
        T = self._planning_transitions()
        rewards = self.model.counts.rewards()
        n_actions = self.model.counts.n_actions
        initial_values = None
        if self.planner == "value-iteration":
            # Converged well below lambda, or the sweeper would see the residual of
            # value iteration as work to do after the first learned step.
            threshold = (min(self.threshold, 0.1 * self.min_priority) if self.min_priority > 0
                         else self.threshold)
            initial_values = value_iteration(T, rewards, n_actions, goals, self.goal_value,
                                             self.discount, threshold,
                                             action_mask=self._selectable).values
        elif self.planner == "policy-iteration":
            initial_values = policy_iteration(T, rewards, n_actions, goals, self.goal_value,
                                              self.discount, action_mask=self._selectable).values
        self._sweeper = PrioritizedSweeper(T, rewards, n_actions, goals, self.goal_value,
                                           self.discount, max_updates=self.max_updates,
                                           min_priority=self.min_priority,
                                           action_mask=self._selectable,
                                           initial_values=initial_values)
        if self.planner == "prioritized-sweeping":
            self._sweeper.sweep_all(max_updates=sys.maxsize)
        return goals.tolist()

    @property
    def goal_states(self) -> list[int]:
        return [] if self._goals is None else self._goals.tolist()

    @property
    def values(self) -> np.ndarray:
        """V of every state for the current goal (after the learned updates)."""
        return self._require_sweeper().values

    def plan(self) -> PlanResult:
        """The current goal's values, Q and greedy policy."""
        return self._require_sweeper().result()

    # ------------------------------------------------------------------ observing
    def describe(self, image: np.ndarray) -> np.ndarray:
        """The model's feature vector of a picture (any size, BGR or grey uint8)."""
        return phog_descriptor(image, self.model.settings)

    def observe(self, image: np.ndarray, odom_pose=None) -> Localization:
        """Localize on a new picture. ``odom_pose`` (x_mm, y_mm, theta_deg) is
        accepted for callers that have it; states carry no metric position, so the
        filter does not use it."""
        return self.observe_features(self.describe(image))

    def observe_features(self, features: np.ndarray) -> Localization:
        """Localize on a feature vector: nearest centres, then the Bayes filter."""
        self._last_features = np.asarray(features, dtype=np.float32)
        seen = self.model.quantizer.localize(self._last_features)
        if self._reported == _UNKNOWN_ACTION:
            self.belief.reset()
        elif self._reported is not None:
            n = self.model.n_states
            self.belief.predict(self._transitions()[self._reported * n:(self._reported + 1) * n])
        self.belief.correct(seen.distances)
        state = self.belief.most_probable
        if self._reported not in (None, _UNKNOWN_ACTION) and self.learn:
            self._learn_step(self._state_before_action, self._reported, state)
        self._reported = None
        self._localization = Localization(state=state, distance=float(seen.distances[state]),
                                          distances=seen.distances,
                                          confidence=float(self.belief.probabilities[state]))
        return self._localization

    @property
    def localization(self) -> Localization | None:
        return self._localization

    @property
    def at_goal(self) -> bool:
        """True once the most probable state is a goal state and, when the goal came
        as a picture, the current picture is itself close to it: within
        ``goal_match`` training radii of the goal state. A state is a whole stretch
        of look-alike views (the same wall seen from one or two steps farther), so
        the state alone stops the robot short of the goal (thesis 5.4)."""
        if self._localization is None or self._goals is None:
            return False
        if self._localization.state not in set(self._goals.tolist()):
            return False
        if self._goal_features is None or self.goal_match is None or self.model.quantizer.radii is None:
            return True
        here = self.model.quantizer.embed(self._last_features)
        radius = float(max(self.model.quantizer.radii[g] for g in self._goals))
        return float(np.linalg.norm(here - self._goal_features)) <= self.goal_match * radius

    # ------------------------------------------------------------------ acting
    def next_action(self) -> ActionChoice:
        """The epsilon-greedy action for the most probable state; a state where no
        choosable action was ever tried gets a random one (greedy False)."""
        if self._localization is None:
            raise LearningError("observe a picture before asking for an action")
        sweeper = self._require_sweeper()
        state = self._localization.state
        q_row = np.where(self._selectable[state], sweeper.q_row(state), -np.inf)
        if self._goals is not None and state in set(self._goals.tolist()):
            q_row = self._search_goal_state_q_row(sweeper, state)
        elif self.action_selection == "belief":
            q_row = self._belief_q_row(sweeper, q_row)
        if self.planner != "random" and np.isfinite(q_row).any():
            pick = choose_action(q_row, self.epsilon, self.rng)
            index, greedy = pick.index, pick.greedy
        else:
            index, greedy = int(self.rng.choice(np.flatnonzero(self._selectable[state]))), False
        return ActionChoice(name=self.model.counts.actions[index], state=state,
                            confidence=self._localization.confidence, greedy=greedy)

    def report(self, action: str, outcome: str = "done", distance_mm: float | None = None) -> None:
        """The action that was actually executed since the last observation (the
        chosen one, or an enforced one such as an obstacle escape) and how it
        ended (``distance_mm``, how far it drove by odometry, is not used: the
        states have no metric pose); the next ``observe`` learns from it. An
        action the model has never seen (say an escape manoeuvre missing from
        the training data) cannot be learnt: the belief forgets where the robot
        was instead."""
        if self._localization is None:
            raise LearningError("observe a picture before reporting an action")
        names = self.model.counts.actions
        self._reported = names.index(action) if action in names else _UNKNOWN_ACTION
        self._state_before_action = self._localization.state
        self.last_outcome = str(outcome)

    def forget_position(self) -> None:
        """The robot was moved by hand: start localizing from scratch."""
        self.belief.reset()
        self._localization = None
        self._reported = None

    # ------------------------------------------------------------------ internals
    def _search_goal_state_q_row(self, sweeper: PrioritizedSweeper, state: int) -> np.ndarray:
        """In the goal's state but not yet at the goal picture: the plan holds the
        goal state absorbing, so its own Q-values say nothing. Score each action by
        where it leads instead (R + discount * E[V(next)]): actions that stay among
        the goal's look-alike views, or come straight back to them, win."""
        n = self.model.n_states
        T = self._planning_transitions()
        values = sweeper.values
        rewards = self.model.counts.rewards()
        row = np.full(self.model.counts.n_actions, -np.inf)
        for action in np.flatnonzero(self._selectable[state]):
            successors = T[action * n + state]
            if successors.nnz:
                expected = float(successors.data @ values[successors.indices])
                row[action] = float(rewards[state, action]) + self.discount * expected
        return row

    def _belief_q_row(self, sweeper: PrioritizedSweeper, most_probable_row: np.ndarray) -> np.ndarray:
        """Belief-weighted Q-values over the actions known in the most probable
        state; in a state where an action was never tried it counts at that state's
        worst known value."""
        probabilities = self.belief.probabilities
        order = np.argsort(probabilities)[::-1]
        cumulative = np.cumsum(probabilities[order])
        top = order[: int(np.searchsorted(cumulative, _BELIEF_MASS)) + 1]
        known = np.isfinite(most_probable_row)
        total = np.zeros(len(most_probable_row))
        weight = 0.0
        for s in top:
            row = np.where(self._selectable[s], sweeper.q_row(int(s)), -np.inf)
            finite = np.isfinite(row)
            if not finite.any():
                continue
            total += probabilities[s] * np.where(finite, row, row[finite].min())
            weight += probabilities[s]
        if weight == 0.0:
            return most_probable_row
        return np.where(known, total / weight, -np.inf)

    def _require_sweeper(self) -> PrioritizedSweeper:
        if self._sweeper is None:
            raise LearningError("set a goal (picture or state) before navigating")
        return self._sweeper

    def _transitions(self) -> sp.csr_matrix:
        if self._T is None:
            self._T = self.model.counts.stacked_probabilities()
        return self._T

    def _planning_transitions(self) -> sp.csr_matrix:
        """The model the plan is made on. With ``repeat_unchanged``, an action that
        left the state unchanged counts as not done yet: a 500 mm move towards a
        far wall often keeps the same view (the same state), and the policy, still
        in that state, repeats the move. So the plan is made on where the action
        leads once the state does change (self-loops dropped, the row
        renormalised); a pair that never left its state keeps its self-loop."""
        T = self._transitions()
        if not self.repeat_unchanged:
            return T
        if self._T_plan is not None:
            return self._T_plan
        n = self.model.n_states
        coo = T.tocoo()
        stay = coo.col == (coo.row % n)
        moved_mass = np.bincount(coo.row[~stay], weights=coo.data[~stay], minlength=T.shape[0])
        keep = ~stay | (moved_mass[coo.row] == 0)
        data = coo.data[keep]
        rows = coo.row[keep]
        scale = np.where(moved_mass[rows] > 0, moved_mass[rows], 1.0)
        planned = sp.csr_matrix((data / scale, (rows, coo.col[keep])), shape=T.shape)
        planned.sort_indices()
        self._T_plan = planned
        return planned

    def _learn_step(self, state: int, action: int, next_state: int) -> None:
        counts = self.model.counts
        counts.add(state, action, next_state)
        self._T = None
        self._T_plan = None
        if self._sweeper is not None:
            next_states, probabilities = counts.next_state_probabilities(state, action)
            if self.repeat_unchanged and np.any(next_states != state):
                moved = next_states != state
                next_states, probabilities = next_states[moved], probabilities[moved] / probabilities[moved].sum()
            self._sweeper.update_transition(state, action, next_states, probabilities,
                                            reward=counts.mean_reward(state, action))

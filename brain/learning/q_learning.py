"""Tabular Q-learning (Watkins 1989; thesis 2.2.2, figure 2).

The model-free baseline: no transition counts, just

    Q(s, a) += eta * (r + discount * max_a' Q(s', a') - Q(s, a))

after every step, trained by replaying logged steps or online against any
environment given as a ``step(state, action, rng) -> (next_state, reward)``
function. To be comparable with the model-based planners, reaching a goal state
ends the episode and is worth ``goal_value`` discounted once -- the same values
``value_iteration`` gives to goal-absorbing models with zero step reward.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.policy import epsilon_greedy

StepFunction = Callable[[int, int, np.random.Generator], tuple[int, float]]


class QLearner:
    """A Q table with a fixed learning rate ``eta`` and discount."""

    def __init__(self, n_states: int, n_actions: int, goal_states=(), goal_value: float = 100.0,
                 learning_rate: float = 0.1, discount: float = 0.9,
                 initial_q: float = 0.0) -> None:
        if n_states <= 0 or n_actions <= 0:
            raise LearningError(f"Q-learning needs states and actions, got {n_states} x {n_actions}")
        if not 0.0 < learning_rate <= 1.0:
            raise LearningError(f"learning rate must lie in (0, 1], got {learning_rate}")
        if not 0.0 <= discount < 1.0:
            raise LearningError(f"discount must lie in [0, 1), got {discount}")
        self.learning_rate = float(learning_rate)
        self.discount = float(discount)
        self.goal_value = float(goal_value)
        self.q = np.full((n_states, n_actions), float(initial_q))
        self.is_goal = np.zeros(n_states, dtype=bool)
        self.is_goal[np.asarray(list(goal_states), dtype=np.int64)] = True

    @property
    def values(self) -> np.ndarray:
        """V(s) = max_a Q(s, a); goal states hold the goal value."""
        values = self.q.max(axis=1)
        values[self.is_goal] = self.goal_value
        return values

    def update(self, state: int, action: int, reward: float, next_state: int) -> float:
        """One temporal-difference step; returns the TD error before the update."""
        if self.is_goal[next_state]:
            target = reward + self.discount * self.goal_value
        else:
            target = reward + self.discount * float(self.q[next_state].max())
        error = target - self.q[state, action]
        self.q[state, action] += self.learning_rate * error
        return float(error)

    def train_logged(self, states, actions, rewards, next_states, epochs: int,
                     rng: np.random.Generator) -> float:
        """Replay logged steps ``epochs`` times in shuffled order; returns the largest
        absolute TD error of the last epoch (near 0 once converged)."""
        states, actions, next_states = (np.asarray(x, dtype=np.int64)
                                        for x in (states, actions, next_states))
        rewards = np.asarray(rewards, dtype=np.float64)
        if not (len(states) == len(actions) == len(rewards) == len(next_states)):
            raise LearningError("logged steps need equally long states, actions, rewards, next states")
        largest = 0.0
        for _ in range(epochs):
            largest = 0.0
            for i in rng.permutation(len(states)):
                largest = max(largest, abs(self.update(states[i], actions[i], rewards[i],
                                                       next_states[i])))
        return largest

    def train_online(self, step: StepFunction, start_state: int, episodes: int,
                     max_steps: int, epsilon: float, rng: np.random.Generator) -> list[int]:
        """Run episodes from ``start_state`` acting epsilon-greedily; returns the
        number of steps each episode took (``max_steps`` if the goal was not reached)."""
        if max_steps < 1:
            raise LearningError(f"max_steps must be at least 1, got {max_steps}")
        lengths = []
        for _ in range(episodes):
            state = start_state
            for n in range(1, max_steps + 1):
                action = epsilon_greedy(self.q[state], epsilon, rng)
                next_state, reward = step(state, action, rng)
                self.update(state, action, reward, next_state)
                state = next_state
                if self.is_goal[state]:
                    break
            lengths.append(n)
        return lengths

"""Epsilon-greedy action selection (thesis 2.2.2 and 4.3).

With probability ``epsilon`` the robot tries a random action, otherwise the best
one; the randomness gets it out of loops and dead ends that clustering errors put
into the model (the thesis uses 0.25 in chapter 4 and 0.1 in the experiments).
Only known actions -- finite Q -- are candidates, and ties among the best are
broken at random so that equal choices are not biased to the first action name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brain.learning.errors import LearningError


@dataclass(frozen=True)
class ActionPick:
    index: int
    greedy: bool  # True: the best action; False: the exploration draw


def choose_action(q_row: np.ndarray, epsilon: float, rng: np.random.Generator) -> ActionPick:
    """Pick among the finite entries of ``q_row``; LearningError if there are none."""
    if not 0.0 <= epsilon <= 1.0:
        raise LearningError(f"epsilon must lie in [0, 1], got {epsilon}")
    q_row = np.asarray(q_row, dtype=np.float64)
    known = np.flatnonzero(np.isfinite(q_row))
    if known.size == 0:
        raise LearningError("no known action to choose from in this state")
    if rng.random() < epsilon:
        return ActionPick(int(rng.choice(known)), greedy=False)
    best_value = q_row[known].max()
    best = known[q_row[known] == best_value]
    return ActionPick(int(best[0] if best.size == 1 else rng.choice(best)), greedy=True)


def epsilon_greedy(q_row: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """Index of the chosen action (see ``choose_action``)."""
    return choose_action(q_row, epsilon, rng).index

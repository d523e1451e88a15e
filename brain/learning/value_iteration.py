"""Goal-directed value iteration over a learned sparse model (thesis 2.1.3, 2.3.2, 4.3).

The goal states are absorbing and keep the goal value (100 in the thesis); every
other state takes the best one-step look-ahead

    Q(s, a) = R(s, a) + discount * sum_s' T(s, a, s') V(s')
    V(s)    = max over known a of Q(s, a)

until no value changes by ``threshold`` or more between two sweeps. A state-action
pair never tried has Q = -inf, so a greedy policy never picks it; a state with no
known action at all keeps value 0 and policy -1.

T is stacked action-major, shape (A*S, S), row ``a*S + s``: one sparse
matrix-vector product per sweep computes every Q at once and a reshape to (A, S)
gives the max over actions without copying.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from brain.learning.errors import LearningError

NO_ACTION = -1


@dataclass(frozen=True)
class PlanResult:
    """A solved goal: values V (S,), action values Q (S, A) with -inf for unknown
    pairs, greedy policy (S,) with NO_ACTION where no action is known, and how many
    sweeps (or policy improvements) it took."""

    values: np.ndarray
    q: np.ndarray
    policy: np.ndarray
    iterations: int
    converged: bool


def known_pairs(T_stacked: sp.csr_matrix, n_actions: int) -> np.ndarray:
    """Which (state, action) pairs have a transition estimate: bool (S, A)."""
    n_states = T_stacked.shape[1]
    filled = np.diff(T_stacked.indptr) > 0
    return filled.reshape(n_actions, n_states).T.copy()


def check_problem(T_stacked: sp.spmatrix, R: np.ndarray | None, n_actions: int,
                  goal_states, discount: float, action_mask: np.ndarray | None
                  ) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray, np.ndarray]:
    """Validate planner inputs once; return (T csr, R (S, A), goals, mask (S, A))."""
    T_stacked = sp.csr_matrix(T_stacked)
    rows, n_states = T_stacked.shape
    if n_actions <= 0 or rows != n_actions * n_states:
        raise LearningError(
            f"stacked transition matrix has shape {T_stacked.shape}; expected "
            f"({n_actions} actions x {n_states} states, {n_states})")
    if not 0.0 < discount < 1.0:
        raise LearningError(f"discount must lie in (0, 1), got {discount}")
    R = np.zeros((n_states, n_actions)) if R is None else np.asarray(R, dtype=np.float64)
    if R.shape != (n_states, n_actions):
        raise LearningError(f"rewards have shape {R.shape}, expected {(n_states, n_actions)}")
    goals = np.unique(np.asarray(list(goal_states), dtype=np.int64))
    if goals.size == 0:
        raise LearningError("planning needs at least one goal state")
    if goals.min() < 0 or goals.max() >= n_states:
        raise LearningError(f"goal states {goals.tolist()} out of range 0..{n_states - 1}")
    mask = known_pairs(T_stacked, n_actions)
    if action_mask is not None:
        action_mask = np.asarray(action_mask, dtype=bool)
        if action_mask.shape != mask.shape:
            raise LearningError(f"action mask has shape {action_mask.shape}, expected {mask.shape}")
        mask &= action_mask
    return T_stacked, R, goals, mask


def greedy_policy(q: np.ndarray) -> np.ndarray:
    """Best action per state (lowest index on ties), NO_ACTION where all are -inf."""
    policy = np.argmax(q, axis=1)
    policy[~np.isfinite(q).any(axis=1)] = NO_ACTION
    return policy


def value_iteration(T_stacked: sp.spmatrix, R: np.ndarray | None, n_actions: int,
                    goal_states, goal_value: float = 100.0, discount: float = 0.9,
                    threshold: float = 1e-3, max_iterations: int = 10_000,
                    action_mask: np.ndarray | None = None,
                    initial_values: np.ndarray | None = None) -> PlanResult:
    """Solve for the goal; ``threshold`` is delta of thesis 2.1.3 [value units].

    ``action_mask`` (S, A) bool can forbid pairs on top of the never tried ones
    (e.g. an action the robot can suffer but not choose). ``initial_values`` warm
    starts a replan after the model changed a little.
    """
    T, R, goals, mask = check_problem(T_stacked, R, n_actions, goal_states, discount,
                                      action_mask)
    if max_iterations < 1:
        raise LearningError(f"max_iterations must be at least 1, got {max_iterations}")
    n_states = T.shape[1]
    # Pairs the caller forbids although they were tried lose their rows, once per
    # plan, so that every sweep is one product, one reduction and a check.
    T_plan = T
    if action_mask is not None:
        forbidden_rows = ~mask.T.ravel() & (np.diff(T.indptr) > 0)
        if forbidden_rows.any():
            T_plan = T.copy()
            T_plan.data[np.repeat(forbidden_rows, np.diff(T.indptr))] = 0.0
    reward_as = np.where(mask.T, R.T, -np.inf)
    dead = ~mask.any(axis=1)
    dead[goals] = False
    dead_states = np.flatnonzero(dead)

    values = np.zeros(n_states) if initial_values is None else np.array(initial_values, float)
    if values.shape != (n_states,):
        raise LearningError(f"initial values have shape {values.shape}, expected ({n_states},)")
    values[goals] = goal_value
    values[dead_states] = 0.0
    # With no rewards and no negative values an unknown pair's empty row gives Q = 0,
    # which never beats a known pair (Q >= 0) and is the right value of a dead
    # state: the sweep can skip the reward and the -inf mask.
    rewardless = not R[mask].any() and goal_value >= 0 and values.min() >= 0
    # Started from zero such a model's values only grow, so the change needs no abs.
    monotone = rewardless and initial_values is None
    delta = np.empty_like(values)

    iterations = 0
    converged = False
    while iterations < max_iterations:
        iterations += 1
        q_as = (T_plan @ (values * discount)).reshape(n_actions, n_states)
        if not rewardless:
            q_as += reward_as
        new_values = q_as.max(axis=0)
        new_values[goals] = goal_value
        if not rewardless:
            new_values[dead_states] = 0.0
        np.subtract(new_values, values, out=delta)
        if not monotone:
            np.abs(delta, out=delta)
        values = new_values
        if delta.max() < threshold:
            converged = True
            break

    if rewardless:
        q_as = q_as + reward_as
    # The last sweep's Q, consistent with the returned values to within threshold.
    q = q_as.T.copy()
    return PlanResult(values=values, q=q, policy=greedy_policy(q),
                      iterations=iterations, converged=converged)

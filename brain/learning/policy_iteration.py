"""Goal-directed policy iteration with exact policy evaluation (thesis 2.1.2).

Evaluation solves the linear system V = R_pi + discount * T_pi V once per policy
with a sparse direct solver; improvement takes the greedy action of the resulting
Q. Goal states are absorbing with the goal value and states with no known action
keep value 0, exactly as in ``value_iteration``, so both planners agree. Policy
iteration needs few improvements, each costing a sparse factorisation: it suits
models of up to some ten thousand states and serves as the exact reference.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from brain.learning.errors import LearningError
from brain.learning.value_iteration import NO_ACTION, PlanResult, check_problem, greedy_policy


def policy_iteration(T_stacked: sp.spmatrix, R: np.ndarray | None, n_actions: int,
                     goal_states, goal_value: float = 100.0, discount: float = 0.9,
                     max_iterations: int = 1000, action_mask: np.ndarray | None = None,
                     initial_policy: np.ndarray | None = None) -> PlanResult:
    """Solve for the goal; stops when an improvement leaves the policy unchanged."""
    T, R, goals, mask = check_problem(T_stacked, R, n_actions, goal_states, discount,
                                      action_mask)
    if max_iterations < 1:
        raise LearningError(f"max_iterations must be at least 1, got {max_iterations}")
    n_states = T.shape[1]
    fixed = ~mask.any(axis=1)
    fixed[goals] = True
    fixed_values = np.zeros(n_states)
    fixed_values[goals] = goal_value
    reward_sa = np.where(mask, R, -np.inf)

    if initial_policy is None:
        policy = np.argmax(mask, axis=1)
    else:
        policy = np.asarray(initial_policy, dtype=np.int64).copy()
        if policy.shape != (n_states,):
            raise LearningError(f"initial policy has shape {policy.shape}, expected ({n_states},)")
        unknown = ~mask[np.arange(n_states), np.clip(policy, 0, n_actions - 1)]
        policy[unknown] = np.argmax(mask[unknown], axis=1)
    policy[fixed] = NO_ACTION

    states = np.arange(n_states)
    # Gains below rounding noise of the solver are ties.
    tie_tolerance = 1e-9 * max(1.0, abs(goal_value))
    iterations = 0
    converged = False
    while iterations < max_iterations:
        iterations += 1
        values = _evaluate(T, R, policy, fixed, fixed_values, discount)
        q = reward_sa + discount * (T @ values).reshape(n_actions, n_states).T
        improved = np.argmax(q, axis=1)
        # Keep the current action on ties so the loop ends instead of cycling.
        free = ~fixed
        keep = free & (q[states, np.maximum(policy, 0)] >= q[states, improved] - tie_tolerance)
        improved[keep] = policy[keep]
        improved[fixed] = NO_ACTION
        if np.array_equal(improved, policy):
            converged = True
            break
        policy = improved

    q = reward_sa + discount * (T @ values).reshape(n_actions, n_states).T
    return PlanResult(values=values, q=q, policy=greedy_policy(q),
                      iterations=iterations, converged=converged)


def _evaluate(T: sp.csr_matrix, R: np.ndarray, policy: np.ndarray, fixed: np.ndarray,
              fixed_values: np.ndarray, discount: float) -> np.ndarray:
    """V of a policy: (I - discount T_pi) V = R_pi on free states, V = fixed elsewhere."""
    n_states = T.shape[1]
    free = np.flatnonzero(~fixed)
    values = fixed_values.copy()
    if free.size == 0:
        return values
    rows = policy[free] * n_states + free
    T_pi = T[rows]  # (free, S)
    rhs = R[free, policy[free]] + discount * (T_pi @ fixed_values)
    T_free = T_pi[:, free]
    system = sp.identity(free.size, format="csc") - discount * T_free.tocsc()
    solved = spla.spsolve(system, rhs)
    values[free] = np.atleast_1d(solved)
    return values

"""Prioritized sweeping (Moore & Atkeson 1993; thesis 2.3.3, figure 4).

After the model changes a little -- one more step counted while the robot drives --
most state values stay as they were. Instead of sweeping every state again, the
``PrioritizedSweeper`` backs up the changed state first and then only those
predecessors whose values could move by more than ``min_priority`` (lambda),
most promising first, at most ``max_updates`` (U_max) backups per call; whatever is
left in the queue carries over to the next call.

Backup of state i, as in figure 4 (the probabilities of a row sum to one):

    Q(i, a) = R(i, a) + discount * sum_j T(i, a, j) V(j)      for every known a
    D = |V(i) - max_a Q(i, a)|,  V(i) = max_a Q(i, a)

and every predecessor pair (j, a) with T(j, a, i) * D above both j's current
priority and lambda is promoted in a heap. Goal states are absorbing and keep the
goal value; states without a known action keep 0, as in ``value_iteration``.

``exact_priorities`` (the default) sharpens figure 4's priority: Q is linear in V,
so when V(i) moves by dV every predecessor's Q(j, a) moves by exactly
discount * T(j, a, i) * dV. Keeping Q current that way ("small backups", van Seijen
& Sutton 2013) gives each predecessor's true value change |max_a Q(j, a) - V(j)|
as its priority, instead of the bound T * D; a predecessor whose best action is not
affected is then never queued. Same queue, U_max and lambda. On the random models
of ``scripts/bench_planning.py`` with lambda = 0.01 it needs up to three times
fewer backups than figure 4 for the same error; with a much smaller lambda it
also finishes work figure 4 leaves undone (smaller error, more backups).
``exact_priorities=False`` runs figure 4 as printed.

lambda is in value units: the default 0.01 is 1e-4 of the thesis's goal value 100.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
import scipy.sparse as sp

from brain.learning.errors import LearningError
from brain.learning.value_iteration import PlanResult, check_problem, greedy_policy


class PrioritizedSweeper:
    """Holds V and Q for one goal and keeps them current as transitions change."""

    def __init__(self, T_stacked: sp.spmatrix, R: np.ndarray | None, n_actions: int,
                 goal_states, goal_value: float = 100.0, discount: float = 0.9,
                 max_updates: int = 1000, min_priority: float = 1e-2,
                 action_mask: np.ndarray | None = None,
                 initial_values: np.ndarray | None = None,
                 exact_priorities: bool = True) -> None:
        T, R, goals, mask = check_problem(T_stacked, R, n_actions, goal_states, discount,
                                          action_mask)
        if max_updates < 1:
            raise LearningError(f"max_updates (U_max) must be at least 1, got {max_updates}")
        if min_priority < 0:
            raise LearningError(f"min_priority (lambda) must be >= 0, got {min_priority}")
        self.n_states = T.shape[1]
        self.n_actions = n_actions
        self.discount = float(discount)
        self.goal_value = float(goal_value)
        self.max_updates = int(max_updates)
        self.min_priority = float(min_priority)
        self.exact_priorities = bool(exact_priorities)
        self.total_updates = 0

        self._allowed = np.ones_like(mask) if action_mask is None else np.asarray(action_mask, bool).copy()
        self._mask = mask
        self._is_goal = np.zeros(self.n_states, dtype=bool)
        self._is_goal[goals] = True
        self._reward = R.copy()
        self._indptr, self._indices, self._data = T.indptr, T.indices, T.data
        # A state-major copy (row s*A + a) puts all actions of a state side by side:
        # one backup is then one gather and one bincount.
        n_states = self.n_states
        state_major = T[(np.arange(n_actions)[None, :] * n_states
                         + np.arange(n_states)[:, None]).ravel()]
        self._sm_ptr, self._sm_next, self._sm_probs = (state_major.indptr, state_major.indices,
                                                       state_major.data)
        self._sm_action = np.repeat(np.tile(np.arange(n_actions), n_states),
                                    np.diff(state_major.indptr))
        # Predecessor lists: column i of T lists every (j, a) that can lead to i; only
        # pairs that may be chosen matter, and never a goal's (its value is fixed).
        allowed_rows = self._mask.T.ravel()
        csc = T.tocsc()
        keep = allowed_rows[csc.indices] & ~self._is_goal[csc.indices % n_states]
        pred_rows = csc.indices[keep]
        self._pred_ptr = np.concatenate(
            [[0], np.cumsum(np.bincount(np.repeat(np.arange(n_states), np.diff(csc.indptr))[keep],
                                        minlength=n_states))])
        self._pred_rows = pred_rows
        self._pred_states = pred_rows % n_states
        self._pred_actions = pred_rows // n_states
        self._pred_probs = csc.data[keep]
        self._pred_probs = self._pred_probs.copy()  # patched in place as rows change
        # Rows replaced since construction: row -> (next states, probabilities); the
        # concatenated rows of states with a replaced row, for their backups; and the
        # links the base predecessor lists had no slot for (next state -> row -> p).
        self._override: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._state_rows: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._extra_preds: dict[int, dict[int, float]] = {}

        if initial_values is None:
            values = np.zeros(self.n_states)
        else:
            values = np.array(initial_values, dtype=np.float64)
            if values.shape != (self.n_states,):
                raise LearningError(
                    f"initial values have shape {values.shape}, expected ({self.n_states},)")
        values[self._is_goal] = self.goal_value
        self._has_action = mask.any(axis=1)
        values[~self._has_action & ~self._is_goal] = 0.0
        self._values = values
        q_as = (T @ values).reshape(n_actions, self.n_states) * self.discount + R.T
        self._q = np.where(mask, q_as.T, -np.inf)
        self._priority = np.zeros(self.n_states)
        self._heap: list[tuple[float, int]] = []

    # ------------------------------------------------------------------ results
    @property
    def values(self) -> np.ndarray:
        return self._values.copy()

    @property
    def q(self) -> np.ndarray:
        return self._q.copy()

    @property
    def pending(self) -> int:
        """States queued with a priority above lambda, not yet backed up."""
        return int(np.count_nonzero(self._priority > self.min_priority))

    def q_row(self, state: int) -> np.ndarray:
        return self._q[state].copy()

    def result(self) -> PlanResult:
        return PlanResult(values=self.values, q=self.q, policy=greedy_policy(self._q),
                          iterations=self.total_updates, converged=not self._has_work())

    # ------------------------------------------------------------------ changes
    def update_transition(self, state: int, action: int, next_states, probabilities,
                          reward: float | None = None, max_updates: int | None = None) -> int:
        """Replace the model row of (state, action) and sweep; return backups done.

        ``probabilities`` must sum to one (or be empty: the pair becomes unknown)."""
        if not 0 <= state < self.n_states or not 0 <= action < self.n_actions:
            raise LearningError(f"pair ({state}, {action}) is out of range")
        cols = np.asarray(next_states, dtype=np.int64)
        probs = np.asarray(probabilities, dtype=np.float64)
        if cols.shape != probs.shape or (cols.size and not math.isclose(probs.sum(), 1.0,
                                                                         rel_tol=1e-9)):
            raise LearningError("a transition row needs matching next states and "
                                "probabilities summing to one")
        row = action * self.n_states + state
        old_cols, _ = self._row(row)
        self._override[row] = (cols, probs)
        self._state_rows[state] = self._concatenated_rows(state)
        if self._allowed[state, action] and not self._is_goal[state]:
            new = dict(zip(cols.tolist(), probs.tolist()))
            for c in set(old_cols.tolist()) | set(new):
                self._set_link(row, c, new.get(c, 0.0))
        if reward is not None:
            self._reward[state, action] = reward
        self._mask[state, action] = bool(cols.size) and self._allowed[state, action]
        if not self._mask[state, action]:
            self._q[state, action] = -np.inf
        self._has_action[state] = self._mask[state].any()
        if self.exact_priorities:
            self._refresh_q(state)
        self.promote(state)
        return self.sweep(max_updates)

    def promote(self, state: int) -> None:
        """Put a state on top of the queue (its model or value changed)."""
        self._priority[state] = math.inf
        heapq.heappush(self._heap, (-math.inf, int(state)))

    def sweep_all(self, max_updates: int | None = None) -> int:
        """Queue every state and sweep: solves the goal from any starting values."""
        if not self.exact_priorities:
            for state in range(self.n_states):
                self.promote(state)
            return self.sweep(max_updates)
        for state in range(self.n_states):
            self._refresh_q(state)
        self._requeue(np.arange(self.n_states))
        return self.sweep(max_updates)

    def sweep(self, max_updates: int | None = None) -> int:
        """Back up queued states, highest priority first; return backups done."""
        limit = self.max_updates if max_updates is None else max_updates
        heap, priority = self._heap, self._priority
        updates = 0
        while heap and updates < limit:
            negative_priority, state = heapq.heappop(heap)
            if priority[state] == 0.0 or -negative_priority != priority[state]:
                continue  # a superseded heap entry
            if self.exact_priorities:
                priority[state] = 0.0
                self._settle(state)
            else:
                change = self._backup(state)
                priority[state] = 0.0
                self._promote_predecessors(state, change)
            updates += 1
        self.total_updates += updates
        return updates

    # ------------------------------------------------------------------ internals
    def _has_work(self) -> bool:
        return any(self._priority[s] != 0.0 and -p == self._priority[s] for p, s in self._heap)

    def _row(self, row: int) -> tuple[np.ndarray, np.ndarray]:
        replaced = self._override.get(row)
        if replaced is not None:
            return replaced
        lo, hi = self._indptr[row], self._indptr[row + 1]
        return self._indices[lo:hi], self._data[lo:hi]

    def _concatenated_rows(self, state: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(action of each entry, next states, probabilities) over a state's rows."""
        rows = [self._row(a * self.n_states + state) for a in range(self.n_actions)]
        actions = np.repeat(np.arange(self.n_actions), [len(cols) for cols, _ in rows])
        return (actions, np.concatenate([cols for cols, _ in rows]).astype(np.int64),
                np.concatenate([probs for _, probs in rows]).astype(np.float64))

    def _set_link(self, row: int, next_state: int, probability: float) -> None:
        """Make T(row -> next_state) = probability in the predecessor lists."""
        lo, hi = self._pred_ptr[next_state], self._pred_ptr[next_state + 1]
        slot = np.flatnonzero(self._pred_rows[lo:hi] == row)
        if slot.size:
            self._pred_probs[lo + slot[0]] = probability
            return
        extra = self._extra_preds.setdefault(next_state, {})
        if probability > 0:
            extra[row] = probability
        else:
            extra.pop(row, None)

    def _backup(self, state: int) -> float:
        """Figure 4's full backup of one state; returns |change of V|."""
        self._refresh_q(state)
        new_value = self._best_value(state)
        change = abs(new_value - self._values[state])
        self._values[state] = new_value
        return change

    def _best_value(self, state: int) -> float:
        if self._is_goal[state]:
            return self.goal_value
        if self._has_action[state]:
            return float(self._q[state].max())
        return 0.0

    def _refresh_q(self, state: int) -> None:
        """Q(state, .) from the model rows and the current V."""
        values, q, mask = self._values, self._q, self._mask
        replaced = self._state_rows.get(state)
        if replaced is None:
            lo = self._sm_ptr[state * self.n_actions]
            hi = self._sm_ptr[(state + 1) * self.n_actions]
            actions, next_states, probs = (self._sm_action[lo:hi], self._sm_next[lo:hi],
                                           self._sm_probs[lo:hi])
        else:
            actions, next_states, probs = replaced
        expected = np.bincount(actions, probs * values[next_states], minlength=self.n_actions)
        q[state] = np.where(mask[state], self._reward[state] + self.discount * expected, -np.inf)

    def _predecessors(self, state: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(states j, actions a, T(j, a, state)) of every choosable pair leading here."""
        lo, hi = self._pred_ptr[state], self._pred_ptr[state + 1]
        pred_states, pred_actions = self._pred_states[lo:hi], self._pred_actions[lo:hi]
        probs = self._pred_probs[lo:hi]
        extra = self._extra_preds.get(state)
        if extra:
            rows = np.fromiter(extra.keys(), np.int64, len(extra))
            pred_states = np.concatenate([pred_states, rows % self.n_states])
            pred_actions = np.concatenate([pred_actions, rows // self.n_states])
            probs = np.concatenate([probs, np.fromiter(extra.values(), np.float64, len(extra))])
        return pred_states, pred_actions, probs

    def _settle(self, state: int) -> None:
        """Small backup: V(state) = max Q, then move the predecessors' Q by exactly
        that change and requeue them by their own exact change."""
        new_value = self._best_value(state)
        change = new_value - self._values[state]
        self._values[state] = new_value
        if change == 0.0:
            return
        pred_states, pred_actions, probs = self._predecessors(state)
        if not pred_states.size:
            return
        self._q[pred_states, pred_actions] += self.discount * change * probs
        # Predecessors are never goals and have a known action: max Q is their value.
        self._requeue(pred_states, self._q[pred_states].max(axis=1))

    def _requeue(self, states: np.ndarray, best: np.ndarray | None = None) -> None:
        """Give ``states`` their exact priority |max Q - V| and queue those above
        lambda; ``best`` is their max Q if the caller knows it."""
        if best is None:
            q = self._q[states]
            best = np.where(self._has_action[states], q.max(axis=1), 0.0)
            best = np.where(self._is_goal[states], self.goal_value, best)
        exact = np.abs(best - self._values[states])
        priority, heap = self._priority, self._heap
        changed = exact != priority[states]
        for state, value in zip(states[changed].tolist(), exact[changed].tolist()):
            priority[state] = value
            if value > self.min_priority:
                heapq.heappush(heap, (-value, state))

    def _promote_predecessors(self, state: int, change: float) -> None:
        if change == 0.0:
            return
        priority, heap = self._priority, self._heap
        pred_states, _, probs = self._predecessors(state)
        if not pred_states.size:
            return
        pushes = probs * change
        useful = pushes > priority[pred_states]
        for pred, push in zip(pred_states[useful].tolist(), pushes[useful].tolist()):
            if push > priority[pred]:
                priority[pred] = push
                if push > self.min_priority:
                    heapq.heappush(heap, (-push, pred))

"""The maximum-likelihood world model of thesis 2.3.1, learned by counting.

For every experienced step (state i, action a, next state j, reward r) we keep

* ``C_ij^a``: how often action ``a`` in state ``i`` led to state ``j``,
* ``C_i^a``:  how often action ``a`` was executed in state ``i``,
* ``R_i^a``:  the sum of the rewards received doing so,

and estimate ``T(i, a, j) = C_ij^a / C_i^a`` and ``R(i, a) = R_i^a / C_i^a``.
A state-action pair that was never tried has no estimate at all (its row of T is
empty); planners must treat it as unknown, never as "stays put".

Counts are sparse: a navigation model has a few hundred to a few hundred thousand
states but each state-action pair leads to only a handful of next states. They are
kept as one CSR matrix of shape (A*S, S) stacked action-major (row ``a*S + i``), the
layout value iteration wants, plus a small buffer of not yet merged additions so that
adding one step is cheap.

Action names are data: any list of distinct strings.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np
import scipy.sparse as sp

from brain.learning.errors import LearningError

# Additions kept unmerged before they are folded into the CSR matrix; bounds the
# cost of ``next_state_counts`` for a long-running robot.
_PENDING_LIMIT = 4096


class TransitionCounts:
    """Sparse counts C(s, a, s'), visits C(s, a) and reward sums R(s, a)."""

    def __init__(self, n_states: int, actions: Sequence[str]) -> None:
        actions = [str(a) for a in actions]
        if n_states <= 0:
            raise LearningError(f"a transition model needs at least one state, got {n_states}")
        if not actions:
            raise LearningError("a transition model needs at least one action name")
        if len(set(actions)) != len(actions):
            raise LearningError(f"action names must be distinct, got {actions}")
        self.n_states = int(n_states)
        self.actions = actions
        self._action_index = {name: i for i, name in enumerate(actions)}
        shape = (self.n_actions * self.n_states, self.n_states)
        self._counts = sp.csr_matrix(shape, dtype=np.float64)
        self._pending_rows: list[int] = []
        self._pending_cols: list[int] = []
        self._pending_counts: list[float] = []
        self._visits = np.zeros((self.n_states, self.n_actions), dtype=np.float64)
        self._reward_sums = np.zeros((self.n_states, self.n_actions), dtype=np.float64)

    @property
    def n_actions(self) -> int:
        return len(self.actions)

    def action_index(self, action: int | str) -> int:
        """Index of an action given by name or index; LearningError if unknown."""
        if isinstance(action, (int, np.integer)):
            if not 0 <= action < self.n_actions:
                raise LearningError(f"action index {action} out of range 0..{self.n_actions - 1}")
            return int(action)
        try:
            return self._action_index[action]
        except KeyError:
            raise LearningError(
                f"unknown action {action!r}; the model knows {', '.join(self.actions)}"
            ) from None

    # ------------------------------------------------------------------ learning
    def add(self, state: int, action: int | str, next_state: int, reward: float = 0.0,
            count: float = 1.0) -> None:
        """Record ``count`` experiences of (state, action) -> next_state."""
        a = self.action_index(action)
        self._check_state(state)
        self._check_state(next_state)
        if count <= 0:
            raise LearningError(f"an experience count must be positive, got {count}")
        self._pending_rows.append(a * self.n_states + int(state))
        self._pending_cols.append(int(next_state))
        self._pending_counts.append(float(count))
        self._visits[state, a] += count
        self._reward_sums[state, a] += reward * count
        if len(self._pending_rows) > _PENDING_LIMIT:
            self._merge_pending()

    def add_many(self, states: np.ndarray, actions: np.ndarray, next_states: np.ndarray,
                 rewards: np.ndarray | None = None, counts: np.ndarray | None = None) -> None:
        """Record many experiences at once; ``actions`` are indices (see action_index),
        ``counts`` how many times each one happened (default once), ``rewards`` the
        reward of one occurrence."""
        states = np.asarray(states, dtype=np.int64).ravel()
        actions = np.asarray(actions, dtype=np.int64).ravel()
        next_states = np.asarray(next_states, dtype=np.int64).ravel()
        if not (len(states) == len(actions) == len(next_states)):
            raise LearningError("states, actions and next states must have the same length")
        if len(states) == 0:
            return
        for name, values, upper in (("state", states, self.n_states),
                                    ("action", actions, self.n_actions),
                                    ("next state", next_states, self.n_states)):
            if values.min() < 0 or values.max() >= upper:
                raise LearningError(f"{name} index out of range 0..{upper - 1}")
        rewards = np.zeros(len(states)) if rewards is None else np.asarray(rewards, float).ravel()
        counts = np.ones(len(states)) if counts is None else np.asarray(counts, float).ravel()
        if len(rewards) != len(states) or len(counts) != len(states):
            raise LearningError("rewards and counts must have one entry per experience")
        if counts.size and counts.min() <= 0:
            raise LearningError("experience counts must be positive")
        self._merge_pending()
        added = sp.csr_matrix(
            (counts, (actions * self.n_states + states, next_states)),
            shape=self._counts.shape,
        )
        self._counts = _canonical(self._counts + added)
        np.add.at(self._visits, (states, actions), counts)
        np.add.at(self._reward_sums, (states, actions), rewards * counts)

    @classmethod
    def from_episodes(cls, n_states: int, actions: Sequence[str],
                      episodes: Iterable[tuple[Sequence[int], Sequence[int | str]]]
                      ) -> "TransitionCounts":
        """Count the steps of episodes given as (states, actions) sequences.

        Step ``t`` of an episode is (states[t], actions[t], states[t + 1]); an action
        after the last state (the log's final row, whose outcome picture was never
        taken) has no next state and is left out. Steps never cross episodes.
        An optional third element holds the reward of each step.
        """
        counts = cls(n_states, actions)
        all_s, all_a, all_s2, all_r = [], [], [], []
        for episode in episodes:
            ep_states, ep_actions = episode[0], episode[1]
            ep_rewards = episode[2] if len(episode) > 2 else None
            steps = min(len(ep_states) - 1, len(ep_actions))
            if steps <= 0:
                continue
            all_s.append(np.asarray(ep_states[:steps], dtype=np.int64))
            all_s2.append(np.asarray(ep_states[1:steps + 1], dtype=np.int64))
            all_a.append(np.array([counts.action_index(a) for a in ep_actions[:steps]],
                                  dtype=np.int64))
            all_r.append(np.zeros(steps) if ep_rewards is None
                         else np.asarray(ep_rewards[:steps], dtype=float))
        if all_s:
            counts.add_many(np.concatenate(all_s), np.concatenate(all_a),
                            np.concatenate(all_s2), np.concatenate(all_r))
        return counts

    # ------------------------------------------------------------------ reading
    def stacked_counts(self) -> sp.csr_matrix:
        """C(s, a, s') as a CSR matrix of shape (A*S, S), row ``a*S + s``."""
        self._merge_pending()
        return self._counts

    def visits(self) -> np.ndarray:
        """C(s, a), shape (S, A)."""
        return self._visits.copy()

    def known(self) -> np.ndarray:
        """Which state-action pairs were ever tried, bool (S, A)."""
        return self._visits > 0

    def total_transitions(self) -> float:
        return float(self._visits.sum())

    def stacked_probabilities(self) -> sp.csr_matrix:
        """T(s, a, s') = C(s, a, s') / C(s, a) stacked action-major, shape (A*S, S).

        Rows of never tried pairs are empty (sum 0)."""
        counts = self.stacked_counts()
        row_visits = self._visits.T.ravel()  # row a*S + s
        scale = np.divide(1.0, row_visits, out=np.zeros_like(row_visits),
                          where=row_visits > 0)
        probabilities = counts.copy()
        probabilities.data *= np.repeat(scale, np.diff(counts.indptr))
        return probabilities

    def probabilities(self) -> list[sp.csr_matrix]:
        """One (S, S) CSR matrix T_a per action, in ``actions`` order."""
        stacked = self.stacked_probabilities()
        s = self.n_states
        return [stacked[a * s:(a + 1) * s] for a in range(self.n_actions)]

    def rewards(self) -> np.ndarray:
        """R(s, a) = R_s^a / C_s^a, shape (S, A); 0 for never tried pairs."""
        return np.divide(self._reward_sums, self._visits,
                         out=np.zeros_like(self._reward_sums), where=self._visits > 0)

    def next_state_counts(self, state: int, action: int | str) -> tuple[np.ndarray, np.ndarray]:
        """(next states, counts) of one state-action pair, without merging buffers."""
        a = self.action_index(action)
        self._check_state(state)
        row = a * self.n_states + int(state)
        lo, hi = self._counts.indptr[row], self._counts.indptr[row + 1]
        merged = dict(zip(self._counts.indices[lo:hi].tolist(),
                          self._counts.data[lo:hi].tolist()))
        for r, c, n in zip(self._pending_rows, self._pending_cols, self._pending_counts):
            if r == row:
                merged[c] = merged.get(c, 0.0) + n
        cols = np.array(sorted(merged), dtype=np.int64)
        return cols, np.array([merged[c] for c in cols], dtype=np.float64)

    def next_state_probabilities(self, state: int, action: int | str
                                 ) -> tuple[np.ndarray, np.ndarray]:
        """(next states, T(state, action, .)) of one pair; empty if never tried."""
        cols, counts = self.next_state_counts(state, action)
        total = counts.sum()
        return cols, (counts / total if total > 0 else counts)

    def mean_reward(self, state: int, action: int | str) -> float:
        a = self.action_index(action)
        visits = self._visits[state, a]
        return float(self._reward_sums[state, a] / visits) if visits > 0 else 0.0

    # ------------------------------------------------------------------ storage
    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays (no pickling needed) that ``from_arrays`` turns back."""
        coo = self.stacked_counts().tocoo()
        return {
            "n_states": np.array(self.n_states, dtype=np.int64),
            "actions": np.array(self.actions, dtype=str),
            "count_rows": coo.row.astype(np.int64),
            "count_cols": coo.col.astype(np.int64),
            "count_values": coo.data.astype(np.float64),
            "visits": self._visits.copy(),
            "reward_sums": self._reward_sums.copy(),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "TransitionCounts":
        try:
            counts = cls(int(arrays["n_states"]), [str(a) for a in arrays["actions"]])
            shape = counts._counts.shape
            counts._counts = _canonical(sp.csr_matrix(
                (arrays["count_values"], (arrays["count_rows"], arrays["count_cols"])),
                shape=shape))
            visits = np.asarray(arrays["visits"], dtype=np.float64)
            reward_sums = np.asarray(arrays["reward_sums"], dtype=np.float64)
        except KeyError as missing:
            raise LearningError(f"transition counts lack the array {missing}") from None
        except (ValueError, TypeError) as exc:
            raise LearningError(f"transition counts are malformed: {exc}") from None
        expected = (counts.n_states, counts.n_actions)
        if visits.shape != expected or reward_sums.shape != expected:
            raise LearningError(
                f"transition counts have visit arrays of shape {visits.shape}, expected {expected}")
        row_sums = np.asarray(counts._counts.sum(axis=1)).ravel()
        if not np.allclose(row_sums, visits.T.ravel()):
            raise LearningError("transition counts disagree with their visit counts")
        counts._visits = visits
        counts._reward_sums = reward_sums
        return counts

    # ------------------------------------------------------------------ internals
    def _check_state(self, state: int) -> None:
        if not 0 <= state < self.n_states:
            raise LearningError(f"state {state} out of range 0..{self.n_states - 1}")

    def _merge_pending(self) -> None:
        if not self._pending_rows:
            return
        added = sp.csr_matrix(
            (self._pending_counts, (self._pending_rows, self._pending_cols)),
            shape=self._counts.shape)
        self._counts = _canonical(self._counts + added)
        self._pending_rows.clear()
        self._pending_cols.clear()
        self._pending_counts.clear()


def _canonical(matrix: sp.spmatrix) -> sp.csr_matrix:
    """CSR with sorted column indices and no duplicate entries."""
    matrix = sp.csr_matrix(matrix)
    matrix.sum_duplicates()
    return matrix

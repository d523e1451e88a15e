"""Where am I, on the thesis's cluster states: ``StateBelief``, a discrete Bayes
filter over the states (carried through the learned transitions by each action,
weighed by a picture's distances to every state's centre), and
``typical_radius``, the observation scale it is built with. Pure: arrays in,
arrays out; ``navigator`` drives it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from brain.learning.errors import LearningError
from brain.learning.model import Model


class StateBelief:
    """A discrete Bayes filter over the model's states.

    Prediction moves the belief through T of the executed action (mass of states
    where that action was never tried spreads evenly: the model does not know where
    it goes); a small ``floor`` of even probability keeps every state possible, so
    a wrong belief recovers. Correction weighs each state by
    ``exp(-(d_s^2 - d_min^2) / (2 scale^2))``, d_s the distance of the observation to
    state s's centre and ``scale`` the typical training distance to a centre.
    """

    def __init__(self, n_states: int, scale: float, floor: float = 0.02) -> None:
        if not scale > 0:
            raise LearningError(f"observation scale must be positive, got {scale}")
        if not 0.0 < floor < 1.0:
            raise LearningError(f"belief floor must lie in (0, 1), got {floor}")
        self.n_states = n_states
        self.scale = float(scale)
        self.floor = float(floor)
        self.probabilities = np.full(n_states, 1.0 / n_states)

    def reset(self) -> None:
        """Forget where the robot is (it was carried away, or just switched on)."""
        self.probabilities = np.full(self.n_states, 1.0 / self.n_states)

    def predict(self, T_action: sp.csr_matrix) -> None:
        """Carry the belief through one action's (S, S) transition matrix."""
        belief = self.probabilities
        moved = T_action.T @ belief
        unknown = np.diff(T_action.indptr) == 0
        moved += belief[unknown].sum() / self.n_states
        self.probabilities = self._with_floor(moved)

    def correct(self, distances: np.ndarray) -> None:
        """Weigh the belief by an observation's distances to every centre."""
        squared = np.asarray(distances, dtype=np.float64) ** 2
        log_likelihood = -(squared - squared.min()) / (2.0 * self.scale ** 2)
        posterior = self._with_floor(self.probabilities) * np.exp(log_likelihood)
        self.probabilities = posterior / posterior.sum()

    @property
    def most_probable(self) -> int:
        return int(np.argmax(self.probabilities))

    def _with_floor(self, belief: np.ndarray) -> np.ndarray:
        total = belief.sum()
        belief = belief / total if total > 0 else np.full(self.n_states, 1.0 / self.n_states)
        return (1.0 - self.floor) * belief + self.floor / self.n_states


def typical_radius(model: Model) -> float:
    """The median training radius of the states, or, for a quantizer without radii,
    half the median distance between neighbouring centres."""
    radii = model.quantizer.radii
    if radii is not None and np.any(radii > 0):
        return float(np.median(radii[radii > 0]))
    centres = model.quantizer.centres.astype(np.float64)
    if len(centres) < 2:
        return 1.0
    squared = (np.sum(centres ** 2, axis=1)[:, None] + np.sum(centres ** 2, axis=1)[None, :]
               - 2 * centres @ centres.T)
    np.fill_diagonal(squared, np.inf)
    nearest = np.sqrt(np.maximum(squared.min(axis=1), 0.0))
    return max(float(np.median(nearest)) / 2.0, 1e-12)

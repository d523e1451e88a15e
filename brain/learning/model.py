"""What a navigator learns from a dataset: the states, their transition counts and how
both were made. Pure data; ``brain.model_store`` writes it to a model folder and
reads it back."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from brain.learning.errors import LearningError
from brain.learning.phog import PhogSettings
from brain.learning.states import StateQuantizer
from brain.learning.transitions import TransitionCounts


@dataclass
class Model:
    """A learned world: states (quantizer), their transition counts, and how both
    were made.

    ``enforced_actions`` are actions the robot suffers but never chooses (the
    thesis's "obstacle" escape): they are counted in the model and ignored by action
    selection.
    """

    settings: PhogSettings
    quantizer: StateQuantizer
    counts: TransitionCounts
    clustering: dict[str, Any] = field(default_factory=dict)
    enforced_actions: tuple[str, ...] = ()
    provenance: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.enforced_actions = tuple(self.enforced_actions)
        unknown = [a for a in self.enforced_actions if a not in self.counts.actions]
        if unknown:
            raise LearningError(f"enforced action(s) {', '.join(unknown)} are not model actions "
                                f"({', '.join(self.counts.actions)})")
        if self.quantizer.n_states != self.counts.n_states:
            raise LearningError(f"the quantizer has {self.quantizer.n_states} states but the "
                                f"transition counts {self.counts.n_states}")

    @property
    def actions(self) -> list[str]:
        return list(self.counts.actions)

    @property
    def n_states(self) -> int:
        return self.counts.n_states

    @property
    def selectable_actions(self) -> list[str]:
        return [a for a in self.counts.actions if a not in self.enforced_actions]

"""What ``brain process`` learns for pose navigation, in one object.

The pose map: every placed training picture's pose, appearance, segment, the
action taken after it and whether that action ended blocked; the action names;
and each action's typical motion (for planning, and for predicting where an
action leads when no odometry comes with it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.place_recognition import AppearanceSettings
from brain.learning.pose_map import MapSettings


def drives_ahead(motion: np.ndarray, within_deg: float = 10.0) -> bool:
    """Whether a typical motion (dx [mm], dy [mm], turn [rad]) drives forward, turning less than
    ``within_deg``: the navigator's forward action, and the drives the planner may shorten."""
    return bool(np.all(np.isfinite(motion)) and motion[0] > 0.0 and abs(motion[2]) <= math.radians(within_deg))


@dataclass
class PoseModel:
    appearance: AppearanceSettings
    map_settings: MapSettings
    poses: np.ndarray  # (M, 3) [mm, mm, rad] of the placed pictures, map frame
    appearances: np.ndarray  # (M, D) float32
    pictures: list[str]  # (M,) "dataset folder/picture" of each, for people
    segments: np.ndarray  # (M,) segment of each picture: consecutive pictures of one segment are one action apart
    taken: np.ndarray  # (M,) index of the action taken after each picture
    blocked: np.ndarray  # (M,) that action ended stalled or against an obstacle
    actions: list[str]
    motions: np.ndarray  # (A, 3) each action's typical motion [mm, mm, rad], NaN if unknown
    match_scales: tuple[float, float]  # typical PHOG and thumbnail distances between pictures of one spot
    enforced_actions: tuple[str, ...] = ()
    provenance: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.poses)
        if any(len(x) != n for x in (self.appearances, self.pictures, self.segments, self.taken, self.blocked)):
            raise LearningError("a pose model needs one pose, appearance, picture name, segment and action per picture")
        if len(self.poses) == 0:
            raise LearningError("a pose model needs at least one placed picture")
        self.actions = list(self.actions)
        if self.motions.shape != (len(self.actions), 3):
            raise LearningError("a pose model needs one typical motion per action")
        if len(self.taken) and (self.taken.min() < 0 or self.taken.max() >= len(self.actions)):
            raise LearningError("a pose model's pictures name actions it does not have")
        unknown = [a for a in self.enforced_actions if a not in self.actions]
        if unknown:
            raise LearningError(f"enforced action(s) {', '.join(unknown)} are not model actions")
        self.enforced_actions = tuple(self.enforced_actions)
        self.match_scales = tuple(float(v) for v in self.match_scales)
        if len(self.match_scales) != 2 or min(self.match_scales) <= 0:
            raise LearningError("a pose model needs two positive match scales (PHOG, thumbnail)")

    @property
    def selectable_actions(self) -> list[str]:
        return [a for a in self.actions if a not in self.enforced_actions]

    @property
    def forward_action(self) -> int | None:
        """The selectable action that drives farthest straight ahead (None: none does)."""
        ahead = [(m[0], i) for i, (a, m) in enumerate(zip(self.actions, self.motions))
                 if a not in self.enforced_actions and drives_ahead(m)]
        return max(ahead)[1] if ahead else None

    def paths(self) -> tuple[np.ndarray, np.ndarray]:
        """(starts, ends) of the training moves that went where they were sent:
        the robot's centre passed along each."""
        follows = np.flatnonzero((self.segments[1:] == self.segments[:-1]) & ~self.blocked[:-1])
        return self.poses[follows], self.poses[follows + 1]

    def stops(self) -> np.ndarray:
        """(S, 3) map poses where a training move forward was stopped (stalled, or the
        sonar heard something near): the picture taken next, before the back-off."""
        forward = np.array([np.all(np.isfinite(m)) and m[0] > 100.0 and abs(m[2]) < 0.35 for m in self.motions])
        stopped = np.flatnonzero((self.segments[1:] == self.segments[:-1]) & self.blocked[:-1]
                                 & forward[self.taken[:-1]])
        return self.poses[stopped + 1]

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"poses": self.poses, "appearances": self.appearances.astype(np.float32),
                "segments": self.segments, "taken": self.taken, "blocked": self.blocked,
                "motions": self.motions, "pictures": np.array(self.pictures, dtype=np.str_)}

    def description(self) -> dict[str, Any]:
        return {"appearance": self.appearance.to_dict(), "map_settings": self.map_settings.to_dict(),
                "match_scales": list(self.match_scales), "actions": self.actions,
                "enforced_actions": list(self.enforced_actions), "provenance": self.provenance}

    @classmethod
    def from_parts(cls, description: dict[str, Any], arrays: dict[str, np.ndarray]) -> "PoseModel":
        return cls(appearance=AppearanceSettings.from_dict(description["appearance"]),
                   map_settings=MapSettings.from_dict(description["map_settings"]),
                   poses=np.asarray(arrays["poses"], dtype=np.float64),
                   appearances=np.asarray(arrays["appearances"], dtype=np.float32),
                   pictures=[str(p) for p in arrays["pictures"]],
                   segments=np.asarray(arrays["segments"], dtype=np.int64),
                   taken=np.asarray(arrays["taken"], dtype=np.int64),
                   blocked=np.asarray(arrays["blocked"], dtype=bool),
                   actions=[str(a) for a in description["actions"]], motions=np.asarray(arrays["motions"], dtype=np.float64),
                   match_scales=tuple(float(v) for v in description["match_scales"]),
                   enforced_actions=tuple(description.get("enforced_actions", [])),
                   provenance=dict(description.get("provenance", {})))

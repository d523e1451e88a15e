"""What the fake Pioneer asks of the world it drives in.

The fake robot (``body.fakerobot``) integrates the commanded wheel motion into its
odometry exactly as the firmware would. Where the robot *really* goes, whether it
bumps into something and what its sonars hear belong to the world: an empty plane by
default, the simulated arena (``sim``) when one is plugged in. The brain never sees
this object; only the fake robot and the simulated camera do.
"""

from __future__ import annotations

from typing import Protocol, Sequence

SONAR_MAX_RANGE_MM = 5000.0


class BodyWorld(Protocol):
    def advance(self, wheel_distance_mm: float, wheel_rotation_rad: float) -> bool:
        """Move the true pose by one physics step of wheel motion (in the robot's
        frame: forward distance, counter-clockwise rotation), adding the world's
        actuation noise. Return False, leaving the true pose unchanged, if the robot's
        footprint would collide: the wheels stall."""

    def sonar_ranges_mm(self, sonar_poses: Sequence[tuple[float, float, float]]) -> list[float]:
        """Range [mm] each sonar hears from the true pose; sonar poses are
        (x_mm, y_mm, heading_deg) in the robot frame, as in ARIA's parameter files."""


class EmptyWorld:
    """An endless empty floor: no noise, no obstacles, sonars hear nothing."""

    def advance(self, wheel_distance_mm: float, wheel_rotation_rad: float) -> bool:
        return True

    def sonar_ranges_mm(self, sonar_poses: Sequence[tuple[float, float, float]]) -> list[float]:
        return [SONAR_MAX_RANGE_MM] * len(sonar_poses)

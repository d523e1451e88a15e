"""The fake firmware's translation and rotation servos: setpoints in, wheel motion
out, one physics sub-step at a time, under the limits a client sets."""

from __future__ import annotations

import math
from dataclasses import dataclass

from body.arcos.angles import normalize_deg

PHYSICS_STEP_S = 0.010  # [s] the firmware's physics sub-step: motion is integrated in these steps

_STOPPED_MM_S = 0.5  # [mm/s] below this the drive counts as standing
_STOPPED_DEG_S = 0.05  # [deg/s]
_ARRIVED_MM = 0.05  # [mm] a MOVE closer than this to its goal is finished
_ARRIVED_DEG = 0.005  # [deg] a heading closer than this to its setpoint is reached


@dataclass
class DriveLimits:
    """The motion limits a client may change with SETV/SETA/SETRV/SETRA. The
    defaults are plausible indoor settings of a Pioneer 2, not values read from a
    real robot's FLASH: a robot's own come with its CONFIG packet."""

    trans_vel_max_mm_s: float = 400.0  # [mm/s] SETV
    trans_accel_mm_s2: float = 300.0  # [mm/s^2] SETA with a positive argument
    trans_decel_mm_s2: float = 300.0  # [mm/s^2] SETA with a negative argument
    rot_vel_max_deg_s: float = 100.0  # [deg/s] SETRV
    rot_accel_deg_s2: float = 100.0  # [deg/s^2] SETRA with a positive argument
    rot_decel_deg_s2: float = 100.0  # [deg/s^2] SETRA with a negative argument


def _approach(value: float, goal: float, max_step: float) -> float:
    if goal > value:
        return min(goal, value + max_step)
    return max(goal, value - max_step)


def _ramp_rate(current: float, desired: float, accel: float, decel: float) -> float:
    """Speeding up in the same direction uses the acceleration limit, anything else
    (slowing down, reversing) the deceleration limit, as the firmware's profiles."""
    speeding_up = abs(desired) > abs(current) and current * desired >= 0
    return accel if speeding_up else decel


def _ramp(current: float, desired: float, accel: float, decel: float, dt_s: float) -> float:
    """The speed one sub-step of ``dt_s`` after ``current`` on the way to ``desired``."""
    if current == desired:
        return desired  # what _approach returns: cruising needs no ramp
    return _approach(current, desired, _ramp_rate(current, desired, accel, decel) * dt_s)


class FirmwareDrive:
    """The firmware's translation and rotation servos: setpoints in, one sub-step of
    wheel motion out. Translation follows either a velocity (VEL) or a distance
    (MOVE); rotation either a velocity (RVEL/ROTATE) or a heading (HEAD/DHEAD/DCHEAD).
    Both ramp under their acceleration limits and, for position goals, brake so as to
    arrive with zero speed (v = sqrt(2 a d))."""

    def __init__(self, limits: DriveLimits) -> None:
        self.limits = limits
        self.trans_vel_mm_s = 0.0  # [mm/s] current forward speed
        self.rot_vel_deg_s = 0.0  # [deg/s] current counter-clockwise speed
        self._trans_goal_vel_mm_s = 0.0  # [mm/s] VEL setpoint
        self._trans_remaining_mm: float | None = None  # MOVE distance still to go
        self._rot_goal_vel_deg_s = 0.0  # [deg/s] RVEL setpoint
        self._heading_goal_deg: float | None = None  # HEAD setpoint, odometry frame

    @property
    def heading_goal_deg(self) -> float | None:
        return self._heading_goal_deg

    @property
    def moving(self) -> bool:
        return (
            abs(self.trans_vel_mm_s) > _STOPPED_MM_S
            or abs(self.rot_vel_deg_s) > _STOPPED_DEG_S
            or self._trans_remaining_mm is not None
            or self._heading_goal_deg is not None
            or self._trans_goal_vel_mm_s != 0.0
            or self._rot_goal_vel_deg_s != 0.0
        )

    def set_velocity(self, vel_mm_s: float) -> None:
        self._trans_remaining_mm = None
        self._trans_goal_vel_mm_s = float(vel_mm_s)

    def move(self, distance_mm: float) -> None:
        self._trans_remaining_mm = float(distance_mm)

    def set_rot_velocity(self, vel_deg_s: float) -> None:
        self._heading_goal_deg = None
        self._rot_goal_vel_deg_s = float(vel_deg_s)

    def set_heading(self, heading_deg: float) -> None:
        self._heading_goal_deg = normalize_deg(heading_deg)

    def stop(self) -> None:
        """STOP: decelerate both servos to a standstill, motors stay enabled."""
        self._trans_remaining_mm = None
        self._trans_goal_vel_mm_s = 0.0
        self._heading_goal_deg = None
        self._rot_goal_vel_deg_s = 0.0

    def halt(self) -> None:
        """E_STOP, a stall, CLOSE: standstill at once, ignoring the deceleration."""
        self.stop()
        self.trans_vel_mm_s = 0.0
        self.rot_vel_deg_s = 0.0

    def step(self, dt_s: float, heading_deg: float, may_move: bool) -> tuple[float, float]:
        """Advance the servos by ``dt_s``; return the wheel motion of the step:
        (forward distance [mm], counter-clockwise rotation [deg]). ``may_move`` False
        (motors disabled, watchdog tripped) brakes towards standstill and keeps the
        setpoints, so motion resumes when the reason goes away."""
        lim = self.limits
        remaining = self._trans_remaining_mm
        if not may_move:
            desired = 0.0
        elif remaining is not None:
            desired = math.copysign(
                min(lim.trans_vel_max_mm_s, math.sqrt(2.0 * lim.trans_decel_mm_s2 * abs(remaining))), remaining
            )
        else:
            desired = max(-lim.trans_vel_max_mm_s, min(lim.trans_vel_max_mm_s, self._trans_goal_vel_mm_s))
        self.trans_vel_mm_s = _ramp(self.trans_vel_mm_s, desired, lim.trans_accel_mm_s2, lim.trans_decel_mm_s2, dt_s)
        distance = self.trans_vel_mm_s * dt_s
        if remaining is not None:
            if distance * remaining > 0 and abs(distance) >= abs(remaining):
                distance = remaining
            self._trans_remaining_mm = remaining - distance
            if abs(self._trans_remaining_mm) < _ARRIVED_MM:
                self._trans_remaining_mm = None
                self._trans_goal_vel_mm_s = 0.0
                self.trans_vel_mm_s = 0.0

        heading_goal = self._heading_goal_deg
        error = None if heading_goal is None else normalize_deg(heading_goal - heading_deg)
        if not may_move:
            desired_rot = 0.0
        elif error is not None:
            desired_rot = math.copysign(
                min(lim.rot_vel_max_deg_s, math.sqrt(2.0 * lim.rot_decel_deg_s2 * abs(error))), error
            )
        else:
            desired_rot = max(-lim.rot_vel_max_deg_s, min(lim.rot_vel_max_deg_s, self._rot_goal_vel_deg_s))
        self.rot_vel_deg_s = _ramp(self.rot_vel_deg_s, desired_rot, lim.rot_accel_deg_s2, lim.rot_decel_deg_s2, dt_s)
        rotation = self.rot_vel_deg_s * dt_s
        if error is not None:
            if rotation * error > 0 and abs(rotation) >= abs(error):
                rotation = error
            if abs(error - rotation) < _ARRIVED_DEG:
                self._heading_goal_deg = None
                self._rot_goal_vel_deg_s = 0.0
                self.rot_vel_deg_s = 0.0
        return distance, rotation

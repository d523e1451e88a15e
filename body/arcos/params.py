"""Per-model robot parameters: the conversion factors that turn ARCOS units into mm,
degrees and mm/s, the robot's footprint and its sonar ring.

Values are those of ARIA's built-in robot types (``ArRobotTypes.cpp``) and its
``params/<subclass>.p`` files; MobileSim's robot models are defined to agree with
them. Keys are the subclass the robot names in its SYNC2 reply, matched
case-insensitively as ARIA does. ARIA's ``ArRobotP2DXe`` type registers itself as
``p2de``; ``p2dxe`` is accepted as the same robot.

A robot of an unknown model still works: ``params_for`` warns and falls back to ARIA's
generic defaults (distance, velocity and range in mm, 4096 angle units a turn), and
any override from the configuration wins over the table.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, fields, replace
from typing import Any, Callable, Mapping

from body.arcos.angles import normalize_deg
from body.errors import BodyError

SonarPose = tuple[float, float, float]  # (x_mm, y_mm, heading_deg) in the robot frame

FRONT_RING_SONARS = 8  # a Pioneer's first sonar array: numbers 0 (left, 90 deg) to 7 (right, -90 deg)
FORWARD_HALF_ANGLE_DEG = 30.0  # [deg] a sonar this close to straight ahead looks into a forward move's path
ANGLE_UNITS_PER_TURN = 4096
ARIA_ANGLE_CONV_FACTOR = 0.001534  # ARIA's default [rad per angle unit], ~ 2 pi / 4096


@dataclass(frozen=True)
class RobotParams:
    """What the brain must know of one robot model to read its SIPs and drive it."""

    robot_class: str
    subclass: str
    angle_conv_factor: float  # [rad per SIP angle unit]
    dist_conv_factor: float  # [mm per SIP position unit]
    vel_conv_factor: float  # [mm/s per SIP wheel-velocity unit]
    range_conv_factor: float  # [mm per SIP sonar-range unit]
    diff_conv_factor: float  # rotation [rad/s] = (right - left) [mm/s] / 2 * this [1/mm]
    vel2_divisor_mm_s: float  # one VEL2 wheel unit [mm/s]
    robot_radius_mm: float
    robot_width_mm: float
    robot_length_mm: float
    robot_length_front_mm: float  # centre of rotation to the front bumper
    robot_length_rear_mm: float  # centre of rotation to the rear bumper
    max_velocity_mm_s: float | None  # absolute translational limit; None = not given
    max_rot_velocity_deg_s: float | None  # absolute rotational limit; None = not given
    switch_to_baud_rate: int  # baud to switch the serial link to after connecting; 0 = stay
    has_move_command: bool
    sonar_poses: tuple[SonarPose, ...]  # indexed by sonar number

    @property
    def front_ring(self) -> tuple[SonarPose, ...]:
        """The front array's poses, sonar 0 (left) to 7 (right): the sonars the
        firmware fires and the ones drawn and shown to people."""
        return self.sonar_poses[:FRONT_RING_SONARS]

    @property
    def forward_sonars(self) -> tuple[int, ...]:
        """Numbers of the front sonars pointing within 30 deg of straight ahead (2-5
        on a Pioneer 2): an echo there is in the path of a forward move, one from a
        side sonar is a wall alongside."""
        return tuple(
            n for n, (_x, _y, heading) in enumerate(self.front_ring)
            if abs(normalize_deg(heading)) <= FORWARD_HALF_ANGLE_DEG
        )


# ARIA's parameter-file keys for the fields above, for overrides written either way.
_ARIA_KEYS = {
    "Class": "robot_class",
    "Subclass": "subclass",
    "AngleConvFactor": "angle_conv_factor",
    "DistConvFactor": "dist_conv_factor",
    "VelConvFactor": "vel_conv_factor",
    "RangeConvFactor": "range_conv_factor",
    "DiffConvFactor": "diff_conv_factor",
    "Vel2Divisor": "vel2_divisor_mm_s",
    "RobotRadius": "robot_radius_mm",
    "RobotWidth": "robot_width_mm",
    "RobotLength": "robot_length_mm",
    "RobotLengthFront": "robot_length_front_mm",
    "RobotLengthRear": "robot_length_rear_mm",
    "MaxVelocity": "max_velocity_mm_s",
    "MaxRVelocity": "max_rot_velocity_deg_s",
    "SwitchToBaudRate": "switch_to_baud_rate",
    "HasMoveCommand": "has_move_command",
    "SonarUnit": "sonar_poses",
}

# Pioneer 2/3 DX family: 8 front + 8 rear sonar (ARIA p2dx.p SonarUnit 0..15).
_DX_SONARS: tuple[SonarPose, ...] = (
    (69, 136, 90), (114, 119, 50), (148, 78, 30), (166, 27, 10),
    (166, -27, -10), (148, -78, -30), (114, -119, -50), (69, -136, -90),
    (-157, -136, -90), (-203, -119, -130), (-237, -78, -150), (-255, -27, -170),
    (-255, 27, 170), (-237, 78, 150), (-203, 119, 130), (-157, 136, 90),
)  # fmt: skip

# Pioneer 2/3 AT family: 8 front + 8 rear sonar (ARIA p2at.p SonarUnit 0..15).
_AT_SONARS: tuple[SonarPose, ...] = (
    (147, 136, 90), (193, 119, 50), (227, 79, 30), (245, 27, 10),
    (245, -27, -10), (227, -79, -30), (193, -119, -50), (147, -136, -90),
    (-144, -136, -90), (-189, -119, -130), (-223, -79, -150), (-241, -27, -170),
    (-241, 27, 170), (-223, 79, 150), (-189, 119, 130), (-144, 136, 90),
)  # fmt: skip

GENERIC_PARAMS = RobotParams(
    robot_class="Pioneer",
    subclass="",
    angle_conv_factor=ARIA_ANGLE_CONV_FACTOR,
    dist_conv_factor=1.0,
    vel_conv_factor=1.0,
    range_conv_factor=1.0,
    diff_conv_factor=0.0056,
    vel2_divisor_mm_s=20.0,
    robot_radius_mm=250.0,
    robot_width_mm=400.0,
    robot_length_mm=500.0,
    robot_length_front_mm=250.0,
    robot_length_rear_mm=250.0,
    max_velocity_mm_s=None,
    max_rot_velocity_deg_s=None,
    switch_to_baud_rate=38400,
    has_move_command=True,
    sonar_poses=(),
)

_DX = replace(
    GENERIC_PARAMS,
    diff_conv_factor=0.0056,
    robot_radius_mm=250.0,
    robot_width_mm=425.0,
    robot_length_mm=511.0,
    robot_length_front_mm=210.0,
    robot_length_rear_mm=301.0,
    max_velocity_mm_s=2200.0,
    max_rot_velocity_deg_s=500.0,
    sonar_poses=_DX_SONARS,
)
_AT = replace(
    GENERIC_PARAMS,
    diff_conv_factor=0.0034,
    robot_radius_mm=500.0,
    robot_width_mm=505.0,
    robot_length_mm=626.0,
    robot_length_front_mm=313.0,
    robot_length_rear_mm=313.0,
    max_velocity_mm_s=1200.0,
    max_rot_velocity_deg_s=300.0,
    sonar_poses=_AT_SONARS,
)

MODELS: dict[str, RobotParams] = {
    "p2dx": replace(_DX, subclass="p2dx", dist_conv_factor=0.84, range_conv_factor=0.268),
    "p2de": replace(_DX, subclass="p2de", dist_conv_factor=0.969, range_conv_factor=0.268),
    "p2dxe": replace(_DX, subclass="p2dxe", dist_conv_factor=0.969, range_conv_factor=0.268),
    "p3dx": replace(_DX, subclass="p3dx", dist_conv_factor=0.485, range_conv_factor=1.0),
    "p3dx-sh": replace(_DX, subclass="p3dx-sh", dist_conv_factor=1.0, range_conv_factor=1.0),
    "p2at": replace(_AT, subclass="p2at", dist_conv_factor=1.32, range_conv_factor=0.268),
    "p3at": replace(_AT, subclass="p3at", dist_conv_factor=0.465, range_conv_factor=1.0),
    "p3at-sh": replace(_AT, subclass="p3at-sh", dist_conv_factor=1.0, range_conv_factor=1.0),
}

_FIELD_NAMES = {f.name for f in fields(RobotParams)}
_TEXT_FIELDS = {"robot_class", "subclass"}
_OPTIONAL_FIELDS = {"max_velocity_mm_s", "max_rot_velocity_deg_s"}


def _checked_value(name: str, value: Any) -> Any:
    if name in _TEXT_FIELDS:
        if not isinstance(value, str):
            raise BodyError(f"robot parameter {name}: {value!r} is not text")
        return value
    if name == "has_move_command":
        if not isinstance(value, bool):
            raise BodyError(f"robot parameter {name}: {value!r} is not true/false")
        return value
    if name == "sonar_poses":
        try:
            poses = tuple((float(x), float(y), float(th)) for x, y, th in value)
        except (TypeError, ValueError):
            raise BodyError(
                f"robot parameter sonar_poses: {value!r} is not a list of [x_mm, y_mm, heading_deg]"
            ) from None
        return poses
    if value is None and name in _OPTIONAL_FIELDS:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BodyError(f"robot parameter {name}: {value!r} is not a finite number")
    if name == "switch_to_baud_rate":
        return int(value)
    if value <= 0 and name.endswith("_factor"):
        raise BodyError(f"robot parameter {name}: {value!r} must be positive")
    return float(value)


def params_for(
    robot_class: str,
    subclass: str,
    overrides: Mapping[str, Any] | None = None,
    warn: Callable[[str], None] | None = None,
) -> RobotParams:
    """The parameters of the robot that named itself ``robot_class``/``subclass`` in
    its SYNC2 reply. ``overrides`` (our field names or ARIA's parameter-file keys)
    win over the table; an unknown model is reported through ``warn``."""
    warn = warn or logging.getLogger(__name__).warning
    base = MODELS.get(subclass.strip().lower())
    if base is None:
        known = ", ".join(sorted(MODELS))
        warn(
            f"robot model {robot_class!r}/{subclass!r} is unknown (known: {known}); "
            "using generic conversion factors and the configured overrides"
        )
        base = replace(GENERIC_PARAMS, subclass=subclass)
    changes: dict[str, Any] = {"robot_class": robot_class}
    for key, value in (overrides or {}).items():
        name = _ARIA_KEYS.get(key, key)
        if name not in _FIELD_NAMES:
            raise BodyError(
                f"robot parameter override {key!r} is unknown; use one of {', '.join(sorted(_FIELD_NAMES))}"
            )
        changes[name] = _checked_value(name, value)
    return replace(base, **changes)

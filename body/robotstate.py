"""What the client makes of the robot's SIPs: immutable ``RobotState`` snapshots and
the link's ``LinkState``, and the pose algebra that keeps the pose continuous
across reconnects (the robot may reset its odometry on OPEN)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Mapping, Sequence

from body.arcos.angles import normalize_deg
from body.arcos.params import RobotParams
from body.arcos.sip import OdometryTracker, SonarMerger, SonarReading, decode_sip
from body.errors import PacketError

Pose = tuple[float, float, float]  # (x_mm, y_mm, theta_deg)


class LinkStatus(Enum):
    """The connection's life, after Supervisor's process states."""

    CONNECTING = "connecting"
    CONNECTED = "connected"
    BACKOFF = "backoff"  # lost; waiting before the next reconnect attempt
    FATAL = "fatal"  # lost and given up: the retry limit is reached
    CLOSED = "closed"


@dataclass(frozen=True)
class LinkState:
    status: LinkStatus
    reason: str  # why the link is in this status, for humans
    since_s: float  # [s, clock] when it entered this status
    sessions: int  # successful connections so far (1 after connect)


@dataclass(frozen=True)
class RobotState:
    """Everything one SIP said, timestamped with the client's clock on arrival."""

    time_s: float  # [s, clock] when the SIP arrived
    sip_count: int  # SIPs received since the client connected, all sessions
    session: int  # which connection delivered it (1 = the first)
    x_mm: float  # odometric pose, (0, 0, 0) at connect, continuous across reconnects
    y_mm: float
    theta_deg: float  # counter-clockwise, in (-180, 180]
    vel_mm_s: float  # forward velocity
    rot_vel_deg_s: float  # counter-clockwise rotational velocity
    left_vel_mm_s: float
    right_vel_mm_s: float
    battery_v: float
    left_stalled: bool
    right_stalled: bool
    front_bumpers: int  # one bit per segment, 1 = pressed
    rear_bumpers: int
    motors_enabled: bool
    moving: bool  # the SIP type says the robot is moving
    estop_pressed: bool
    sonar: Mapping[int, SonarReading] = field(default_factory=dict)  # number -> latest

    @property
    def pose(self) -> Pose:
        return (self.x_mm, self.y_mm, self.theta_deg)

    @property
    def stalled(self) -> bool:
        return self.left_stalled or self.right_stalled

    def sonar_ranges_mm(self, numbers: Sequence[int], max_age_s: float) -> dict[int, float]:
        """Ranges [mm] of the given sonars heard within ``max_age_s`` [s] of this SIP."""
        return {
            n: r.range_mm
            for n, r in self.sonar.items()
            if n in numbers and self.time_s - r.timestamp_s <= max_age_s
        }


def compose(a: Pose, b: Pose) -> Pose:
    """Pose ``b`` given in the frame of pose ``a``, expressed in a's parent frame."""
    th = math.radians(a[2])
    return (
        a[0] + b[0] * math.cos(th) - b[1] * math.sin(th),
        a[1] + b[0] * math.sin(th) + b[1] * math.cos(th),
        normalize_deg(a[2] + b[2]),
    )


def relative(origin: Pose, p: Pose) -> Pose:
    """Pose ``p`` seen from ``origin`` (the inverse of ``compose``)."""
    th = math.radians(origin[2])
    dx, dy = p[0] - origin[0], p[1] - origin[1]
    return (
        dx * math.cos(th) + dy * math.sin(th),
        -dx * math.sin(th) + dy * math.cos(th),
        normalize_deg(p[2] - origin[2]),
    )


class SipStates:
    """Turns each session's SIPs into ``RobotState``s: decoded with the session's
    parameters, the pose (0, 0, 0) at the first SIP and continued across sessions
    from the last pose heard, the sonar readings merged over SIPs."""

    def __init__(self) -> None:
        self.sip_count = 0  # SIPs turned into states, all sessions
        self._params: RobotParams | None = None
        self._odometry: OdometryTracker | None = None
        self._session_origin: Pose | None = None
        self._pose_offset: Pose = (0.0, 0.0, 0.0)
        self._sonar = SonarMerger()

    def begin_session(self, params: RobotParams) -> None:
        """A new session's SIPs follow, in ``params``' units, from the robot's own origin."""
        self._params = params
        self._odometry = OdometryTracker(params)
        self._session_origin = None

    def continue_from(self, pose: Pose) -> None:
        """The link was lost at ``pose``: the next session's poses continue from it."""
        self._pose_offset = pose

    def state_from(self, payload: bytes, time_s: float, session: int) -> RobotState | None:
        """The state one SIP payload reports, or None for one that does not decode."""
        params, tracker = self._params, self._odometry
        assert params is not None and tracker is not None
        try:
            sip = decode_sip(payload, params)
        except PacketError:
            return None
        raw = tracker.update(sip)
        if self._session_origin is None:
            self._session_origin = raw
        x, y, th = compose(self._pose_offset, relative(self._session_origin, raw))
        self._sonar.update(sip, time_s)
        self.sip_count += 1
        rot_vel = sip.rot_vel_deg_s
        if rot_vel is None:
            rot_vel = math.degrees((sip.right_vel_mm_s - sip.left_vel_mm_s) / 2.0 * params.diff_conv_factor)
        return RobotState(
            time_s=time_s,
            sip_count=self.sip_count,
            session=session,
            x_mm=x,
            y_mm=y,
            theta_deg=th,
            vel_mm_s=sip.vel_mm_s,
            rot_vel_deg_s=rot_vel,
            left_vel_mm_s=sip.left_vel_mm_s,
            right_vel_mm_s=sip.right_vel_mm_s,
            battery_v=sip.battery_exact_v if sip.battery_exact_v is not None else sip.battery_v,
            left_stalled=sip.left_stalled,
            right_stalled=sip.right_stalled,
            front_bumpers=sip.front_bumpers,
            rear_bumpers=sip.rear_bumpers,
            motors_enabled=sip.motors_enabled,
            moving=sip.moving,
            estop_pressed=sip.estop_pressed,
            sonar=self._sonar.readings(),
        )

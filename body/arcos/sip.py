"""Server information packets: what the robot reports, decoded to typed values.

The standard motor SIP (type 0x32 stopped, 0x33 moving) is laid out as ARIA's
``ArRobot::processMotorPacket`` reads it; all multi-byte fields little-endian::

    type  x:u16  y:u16  th:i16  lvel:i16  rvel:i16  battery:u8  stall_bumpers:u16
    control:i16  flags:u16  compass:u8  sonar_count:u8  sonar_count x (index:u8 range:u16)
    [grip_state:u8 anport:u8 analog:u8 digin:u8 digout:u8] [battery_x10:u16]
    [charge_state:u8] [rot_vel_x10:i16] [fault_flags:u16]  ...

x and y are 15-bit counters (bit 15 is masked off) that wrap around; only their
differences mean anything, which ``OdometryTracker`` accumulates. The bracketed tail
fields are sent by newer firmware and MobileSim; each is decoded when present.

The module also holds the server side (``encode_sip``) so the fake robot and the
client agree byte for byte; the SYNC2 reply and CONFIG are in ``body.arcos.identity``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from body.arcos.angles import normalize_deg
from body.arcos.fields import Layout, PayloadReader, fit_field
from body.arcos.packet import encode_packet
from body.arcos.params import RobotParams
from body.errors import PacketError

SIP_STOPPED = 0x32
SIP_MOVING = 0x33

POSITION_MODULUS = 0x8000  # x and y are 15-bit counters

FLAG_MOTORS_ENABLED = 0x0001
FLAG_SONAR_ARRAYS = 0x001E  # bits 1-4: one per sonar array
FLAG_ESTOP = 0x0020

STALL_LEFT = 0x0001
STALL_RIGHT = 0x0100


def is_sip(payload: bytes) -> bool:
    """Any 0x3S packet counts as a SIP for the link watchdog (as in ARIA)."""
    return bool(payload) and payload[0] & 0xF0 == 0x30


@dataclass(frozen=True)
class SipPacket:
    """One standard motor SIP. Positions stay in raw 15-bit units (feed them to an
    ``OdometryTracker``); everything else is converted with the robot's parameters."""

    sip_type: int  # 0x32 stopped, 0x33 moving
    x_units: int  # 15-bit wrapping position counter [robot units]
    y_units: int
    theta_deg: float  # odometric heading, counter-clockwise, in (-180, 180] [deg]
    left_vel_mm_s: float
    right_vel_mm_s: float
    battery_v: float  # [V], 0.1 V resolution
    stall_bumpers: int  # raw: bit 0 left stall, 1-7 front bumpers, 8 right stall, 9-15 rear
    control_heading_deg: float  # the firmware's heading setpoint [deg]
    flags: int  # raw: bit 0 motors enabled, 1-4 sonar arrays, 5 e-stop
    compass_deg: float  # [deg], 2-degree resolution; 0 without a compass
    sonar: tuple[tuple[int, float], ...]  # (sonar number, range [mm]) fresh in this cycle
    grip_state: int | None = None
    analog_port: int | None = None
    analog: int | None = None
    digital_in: int | None = None
    digital_out: int | None = None
    battery_exact_v: float | None = None  # [V] from battery_x10
    charge_state: int | None = None
    rot_vel_deg_s: float | None = None  # firmware-computed rotational velocity [deg/s]
    fault_flags: int | None = None
    extra: bytes = b""  # fields past fault_flags, undecoded

    @property
    def moving(self) -> bool:
        return self.sip_type & 0x0F == SIP_MOVING & 0x0F

    @property
    def motors_enabled(self) -> bool:
        return bool(self.flags & FLAG_MOTORS_ENABLED)

    @property
    def sonar_enabled(self) -> bool:
        return bool(self.flags & FLAG_SONAR_ARRAYS)

    @property
    def estop_pressed(self) -> bool:
        return bool(self.flags & FLAG_ESTOP)

    @property
    def left_stalled(self) -> bool:
        return bool(self.stall_bumpers & STALL_LEFT)

    @property
    def right_stalled(self) -> bool:
        return bool(self.stall_bumpers & STALL_RIGHT)

    @property
    def stalled(self) -> bool:
        return self.left_stalled or self.right_stalled

    @property
    def front_bumpers(self) -> int:
        """One bit per front bumper segment, 1 = pressed."""
        return (self.stall_bumpers >> 1) & 0x7F

    @property
    def rear_bumpers(self) -> int:
        return (self.stall_bumpers >> 9) & 0x7F

    @property
    def vel_mm_s(self) -> float:
        return (self.left_vel_mm_s + self.right_vel_mm_s) / 2.0


_HEAD = Layout(("type", "B"), ("x", "H"), ("y", "H"), ("th", "h"), ("l_vel", "h"), ("r_vel", "h"), ("battery", "B"),
               ("stall_bumpers", "H"), ("control", "h"), ("flags", "H"), ("compass", "B"), ("sonar_count", "B"))
_SONAR_READING = Layout(("sonar_number", "B"), ("sonar_range", "H"))
# The tail after the sonar readings, in the groups newer firmware adds one after the
# other, named as SipPacket's fields (battery and rotational velocity still x10).
_TAIL_GROUPS = (
    (("grip_state", "B"), ("analog_port", "B"), ("analog", "B"), ("digital_in", "B"), ("digital_out", "B")),
    (("battery_exact_v", "H"),),
    (("charge_state", "B"),),
    (("rot_vel_deg_s", "h"),),
    (("fault_flags", "H"),),
)
_TAIL = tuple(Layout(*group) for group in _TAIL_GROUPS)
_FULL_TAIL = Layout(*(field for group in _TAIL_GROUPS for field in group))


def decode_sip(payload: bytes, params: RobotParams) -> SipPacket:
    """Decode a motor SIP payload (type byte first); PacketError if it is not one."""
    payload = bytes(payload)
    if not payload or payload[0] not in (SIP_STOPPED, SIP_MOVING):
        first = f"0x{payload[0]:02X}" if payload else "nothing"
        raise PacketError(f"ARCOS SIP: type byte {first} is not 0x32 or 0x33")
    read = PayloadReader(payload, f"ARCOS SIP type 0x{payload[0]:02X}")
    (sip_type, x_units, y_units, th_units, left_units, right_units, battery, stall_bumpers, control_units, flags,
     compass, sonar_count) = read.fields(_HEAD)
    range_conv = params.range_conv_factor
    sonar = []
    for _ in range(sonar_count):
        number, range_units = read.fields(_SONAR_READING)
        sonar.append((number, range_units * range_conv))

    def degrees(units: int) -> float:
        return normalize_deg(math.degrees(units * params.angle_conv_factor))

    tail: dict[str, object] = {}
    for group in (_FULL_TAIL,) if read.remaining >= _FULL_TAIL.size else _TAIL:
        if read.remaining < group.size:
            break
        tail.update(zip(group.names, read.fields(group)))
    for tenths in ("battery_exact_v", "rot_vel_deg_s"):
        if tenths in tail:
            tail[tenths] /= 10.0  # type: ignore[operator]
    tail["extra"] = read.rest()
    return SipPacket(
        sip_type=sip_type,
        x_units=x_units & 0x7FFF,
        y_units=y_units & 0x7FFF,
        theta_deg=degrees(th_units),
        left_vel_mm_s=left_units * params.vel_conv_factor,
        right_vel_mm_s=right_units * params.vel_conv_factor,
        battery_v=battery / 10.0,
        stall_bumpers=stall_bumpers,
        control_heading_deg=degrees(control_units),
        flags=flags,
        compass_deg=2.0 * compass,
        sonar=tuple(sonar),
        **tail,  # type: ignore[arg-type]
    )


def encode_sip(
    params: RobotParams,
    *,
    x_mm: float,
    y_mm: float,
    theta_deg: float,
    battery_v: float,
    left_vel_mm_s: float = 0.0,
    right_vel_mm_s: float = 0.0,
    motors_enabled: bool = False,
    sonar_arrays: int = 0,
    estop_pressed: bool = False,
    left_stalled: bool = False,
    right_stalled: bool = False,
    front_bumpers: int = 0,
    rear_bumpers: int = 0,
    control_heading_deg: float | None = None,
    compass_deg: float = 0.0,
    sonar: Sequence[tuple[int, float]] = (),
    moving: bool | None = None,
    rot_vel_deg_s: float | None = None,
    with_tail: bool = True,
) -> bytes:
    """Build the complete framed motor SIP a Pioneer would send for this state.

    Positions wrap into the 15-bit counters; ``moving`` defaults to "a wheel turns";
    ``control_heading_deg`` to the current heading; ``sonar_arrays`` sets flag bits
    1-4 (1 = first array). ``rot_vel_deg_s`` defaults to the value ARIA derives from
    the wheel speeds. ``with_tail`` adds the fields newer firmware sends after the
    sonar readings (I/O, exact battery, charge state, rotational velocity, faults).
    """
    if moving is None:
        moving = left_vel_mm_s != 0 or right_vel_mm_s != 0
    if not 0 <= sonar_arrays <= 0x0F:
        raise PacketError(f"ARCOS SIP: sonar_arrays {sonar_arrays} is not a 4-bit mask")
    if len(sonar) > 255:
        raise PacketError(f"ARCOS SIP: {len(sonar)} sonar readings, at most 255 fit")

    def angle_units(angle_deg: float) -> int:
        return round(math.radians(normalize_deg(angle_deg)) / params.angle_conv_factor)

    flags = (FLAG_MOTORS_ENABLED if motors_enabled else 0) | (sonar_arrays << 1) | (FLAG_ESTOP if estop_pressed else 0)
    stall_bumpers = (
        (STALL_LEFT if left_stalled else 0)
        | ((front_bumpers & 0x7F) << 1)
        | (STALL_RIGHT if right_stalled else 0)
        | ((rear_bumpers & 0x7F) << 9)
    )
    heading_setpoint = theta_deg if control_heading_deg is None else control_heading_deg
    out = _HEAD.pack(
        SIP_MOVING if moving else SIP_STOPPED,
        round(x_mm / params.dist_conv_factor) % POSITION_MODULUS,
        round(y_mm / params.dist_conv_factor) % POSITION_MODULUS,
        angle_units(theta_deg),
        fit_field(left_vel_mm_s / params.vel_conv_factor, -32768, 32767, "left velocity"),
        fit_field(right_vel_mm_s / params.vel_conv_factor, -32768, 32767, "right velocity"),
        fit_field(battery_v * 10.0, 0, 255, "battery x10"),
        stall_bumpers,
        angle_units(heading_setpoint),
        flags,
        round((compass_deg % 360.0) / 2.0) % 180,
        len(sonar),
    )
    out += b"".join(
        _SONAR_READING.pack(fit_field(number, 0, 255, "sonar number"),
                            min(0xFFFF, fit_field(range_mm / params.range_conv_factor, 0, 10**9, "sonar range")))
        for number, range_mm in sonar
    )
    if with_tail:
        if rot_vel_deg_s is None:
            rot_vel_deg_s = math.degrees((right_vel_mm_s - left_vel_mm_s) / 2.0 * params.diff_conv_factor)
        out += _FULL_TAIL.pack(
            0, 0, 0, 0, 0,  # grip state, analog port, analog, digital in, digital out
            fit_field(battery_v * 10.0, 0, 0xFFFF, "battery x10"),
            0,  # charge state: not charging
            fit_field(rot_vel_deg_s * 10.0, -32768, 32767, "rotational velocity x10"),
            0,  # fault flags: none
        )
    return encode_packet(out)


class OdometryTracker:
    """Turns the SIPs' wrapping 15-bit position counters into a continuous pose [mm].

    As in ARIA, the first SIP sets the pose and later ones add their differences. A
    difference is taken the short way round the 15-bit circle, so the robot may cross
    a wrap in either direction as long as it moves less than half the counter range
    (~13.7 m on a p2dx) between two SIPs. ARIA's own threshold is 0x1000 units; the
    two agree for every step below it. Unlike ARIA, the first counter is read as the
    position nearest the origin (-0x4000..0x3FFF units), so a robot that starts just
    behind its origin reports a small negative position rather than ~27 m.
    """

    def __init__(self, params: RobotParams) -> None:
        self._dist_conv = params.dist_conv_factor
        self._last: tuple[int, int] | None = None
        self.x_mm = 0.0
        self.y_mm = 0.0
        self.theta_deg = 0.0

    @staticmethod
    def _delta(now: int, before: int) -> int:
        half = POSITION_MODULUS // 2
        return (now - before + half) % POSITION_MODULUS - half

    def update(self, sip: SipPacket) -> tuple[float, float, float]:
        """Take one SIP; return the pose (x_mm, y_mm, theta_deg)."""
        if self._last is None:
            self.x_mm = self._delta(sip.x_units, 0) * self._dist_conv
            self.y_mm = self._delta(sip.y_units, 0) * self._dist_conv
        else:
            self.x_mm += self._delta(sip.x_units, self._last[0]) * self._dist_conv
            self.y_mm += self._delta(sip.y_units, self._last[1]) * self._dist_conv
        self._last = (sip.x_units, sip.y_units)
        self.theta_deg = sip.theta_deg
        return self.pose

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x_mm, self.y_mm, self.theta_deg)

    def reset(self) -> None:
        """Forget the history: the next SIP sets the pose again (after a reconnect)."""
        self._last = None


@dataclass(frozen=True)
class SonarReading:
    range_mm: float
    timestamp_s: float  # when the SIP carrying it arrived [s, process clock]


class SonarMerger:
    """Each SIP carries only the sonars fired since the last one; this keeps the latest
    reading of every sonar number."""

    def __init__(self) -> None:
        self._readings: dict[int, SonarReading] = {}

    def update(self, sip: SipPacket, timestamp_s: float) -> None:
        for number, range_mm in sip.sonar:
            self._readings[number] = SonarReading(range_mm, timestamp_s)

    def readings(self) -> dict[int, SonarReading]:
        return dict(self._readings)

    def fresh(self, now_s: float, max_age_s: float) -> dict[int, float]:
        """Ranges [mm] of the sonars heard within the last ``max_age_s`` [s]."""
        return {
            number: reading.range_mm
            for number, reading in self._readings.items()
            if now_s - reading.timestamp_s <= max_age_s
        }

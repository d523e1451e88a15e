"""Who answers on the port: the SYNC2 reply (name, class, subclass) and the CONFIG
packet (0x20, the robot's FLASH settings), decoded and encoded byte for byte alike,
so the fake robot and the client agree."""

from __future__ import annotations

from dataclasses import dataclass

from body.arcos.fields import PayloadReader, fit_field
from body.arcos.packet import encode_packet
from body.errors import PacketError

CONFIG_PACKET = 0x20
SYNC2_REPLY = 0x02  # the SYNC2 reply echoes the command number before its strings


@dataclass(frozen=True)
class RobotIdentity:
    """The SYNC2 reply: who answers on the port."""

    name: str
    robot_class: str
    subclass: str


def decode_sync2_reply(payload: bytes) -> RobotIdentity:
    """Three NUL-terminated strings after the echoed 0x02: name, class, subclass."""
    payload = bytes(payload)
    if not payload or payload[0] != SYNC2_REPLY:
        raise PacketError(f"ARCOS SYNC2 reply: payload [{payload[:8].hex(' ')}] does not start with 02")
    read = PayloadReader(payload[1:], "ARCOS SYNC2 reply")
    return RobotIdentity(read.cstring("name"), read.cstring("class"), read.cstring("subclass"))


def encode_sync2_reply(name: str, robot_class: str, subclass: str) -> bytes:
    parts = [name, robot_class, subclass]
    if any("\x00" in part for part in parts):
        raise PacketError(f"ARCOS SYNC2 reply: {parts} contains a NUL character")
    try:
        body = b"".join(part.encode("latin-1") + b"\x00" for part in parts)
    except UnicodeEncodeError:
        raise PacketError(f"ARCOS SYNC2 reply: {parts} has characters outside Latin-1") from None
    return encode_packet(bytes((SYNC2_REPLY,)) + body)


@dataclass(frozen=True)
class RobotConfig:
    """The CONFIG packet (0x20), fields in the order ARIA's
    ``ArRobotConfigPacketReader`` reads them. Older firmware stops early: fields it
    does not send are None."""

    robot_type: str
    subtype: str
    serial_number: str
    four_motors: int | None = None
    rot_vel_top_deg_s: int | None = None
    trans_vel_top_mm_s: int | None = None
    rot_accel_top_deg_s2: int | None = None
    trans_accel_top_mm_s2: int | None = None
    pwm_max: int | None = None
    name: str | None = None
    sip_cycle_ms: int | None = None
    host_baud: int | None = None  # baud code 0=9600 .. 4=115200
    aux1_baud: int | None = None
    has_gripper: int | None = None
    front_sonar: int | None = None
    rear_sonar: int | None = None
    low_battery_dv: int | None = None  # [0.1 V]
    rev_count: int | None = None
    watchdog_ms: int | None = None
    normal_motor_packets: int | None = None
    stall_val: int | None = None
    stall_count: int | None = None
    joy_vel_mm_s: int | None = None
    joy_rot_vel_deg_s: int | None = None
    rot_vel_max_deg_s: int | None = None
    trans_vel_max_mm_s: int | None = None
    rot_accel_deg_s2: int | None = None
    rot_decel_deg_s2: int | None = None
    rot_kp: int | None = None
    rot_kv: int | None = None
    rot_ki: int | None = None
    trans_accel_mm_s2: int | None = None
    trans_decel_mm_s2: int | None = None
    trans_kp: int | None = None
    trans_kv: int | None = None
    trans_ki: int | None = None
    front_bumps: int | None = None
    rear_bumps: int | None = None
    has_charger: int | None = None
    sonar_cycle_ms: int | None = None
    reset_baud: int | None = None
    gyro_type: int | None = None
    drift_factor: int | None = None
    aux2_baud: int | None = None
    aux3_baud: int | None = None
    ticks_mm: int | None = None
    shutdown_voltage_dv: int | None = None  # [0.1 V]


# (field, wire type) of the CONFIG packet in order: "s" NUL-terminated string,
# "B" u8, "H" u16 little-endian.
_CONFIG_WIRE: tuple[tuple[str, str], ...] = (
    ("robot_type", "s"),
    ("subtype", "s"),
    ("serial_number", "s"),
    ("four_motors", "B"),
    ("rot_vel_top_deg_s", "H"),
    ("trans_vel_top_mm_s", "H"),
    ("rot_accel_top_deg_s2", "H"),
    ("trans_accel_top_mm_s2", "H"),
    ("pwm_max", "H"),
    ("name", "s"),
    ("sip_cycle_ms", "B"),
    ("host_baud", "B"),
    ("aux1_baud", "B"),
    ("has_gripper", "H"),
    ("front_sonar", "H"),
    ("rear_sonar", "B"),
    ("low_battery_dv", "H"),
    ("rev_count", "H"),
    ("watchdog_ms", "H"),
    ("normal_motor_packets", "B"),
    ("stall_val", "H"),
    ("stall_count", "H"),
    ("joy_vel_mm_s", "H"),
    ("joy_rot_vel_deg_s", "H"),
    ("rot_vel_max_deg_s", "H"),
    ("trans_vel_max_mm_s", "H"),
    ("rot_accel_deg_s2", "H"),
    ("rot_decel_deg_s2", "H"),
    ("rot_kp", "H"),
    ("rot_kv", "H"),
    ("rot_ki", "H"),
    ("trans_accel_mm_s2", "H"),
    ("trans_decel_mm_s2", "H"),
    ("trans_kp", "H"),
    ("trans_kv", "H"),
    ("trans_ki", "H"),
    ("front_bumps", "B"),
    ("rear_bumps", "B"),
    ("has_charger", "B"),
    ("sonar_cycle_ms", "B"),
    ("reset_baud", "B"),
    ("gyro_type", "B"),
    ("drift_factor", "H"),
    ("aux2_baud", "B"),
    ("aux3_baud", "B"),
    ("ticks_mm", "H"),
    ("shutdown_voltage_dv", "H"),
)
_CONFIG_REQUIRED = 3  # the three strings


def decode_config(payload: bytes) -> RobotConfig:
    payload = bytes(payload)
    if not payload or payload[0] != CONFIG_PACKET:
        raise PacketError(f"ARCOS CONFIG: payload [{payload[:8].hex(' ')}] does not start with 20")
    read = PayloadReader(payload[1:], "ARCOS CONFIG packet")
    values: dict[str, object] = {}
    for index, (name, kind) in enumerate(_CONFIG_WIRE):
        size = {"B": 1, "H": 2}.get(kind, 1)
        if index >= _CONFIG_REQUIRED and read.remaining < size:
            break
        if kind == "s":
            values[name] = read.cstring(name)
        elif kind == "B":
            values[name] = read.u8(name)
        else:
            values[name] = read.u16(name)
    return RobotConfig(**values)  # type: ignore[arg-type]


def encode_config(config: RobotConfig) -> bytes:
    """The framed CONFIG packet; fields from the first None on are left out."""
    out = bytearray((CONFIG_PACKET,))
    for name, kind in _CONFIG_WIRE:
        value = getattr(config, name)
        if value is None:
            break
        if kind == "s":
            out += str(value).encode("latin-1") + b"\x00"
        elif kind == "B":
            out.append(fit_field(value, 0, 0xFF, f"CONFIG {name}"))
        else:
            out += fit_field(value, 0, 0xFFFF, f"CONFIG {name}").to_bytes(2, "little")
    return encode_packet(bytes(out))

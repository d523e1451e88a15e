"""The ARCOS client command set: numbers and typed encoders returning packet bytes.

Numbers are those of ARIA's ``ArCommands.h`` (and the Pioneer operations manual);
units are those the firmware uses. Every encoder returns the complete framed packet,
ready to write to the port. Integer arguments are signed 16-bit (see
``body.arcos.packet.command_int``); values are rounded to the nearest integer and a
value out of range raises ``PacketError`` rather than being silently clipped.
"""

from __future__ import annotations

from typing import Sequence

from body.arcos.packet import INT16_MAX, INT16_MIN, command, command_bytes, command_int
from body.errors import PacketError

# The connection handshake: the client sends each, the robot echoes SYNC0 and SYNC1 and
# answers SYNC2 with its name, class and subclass.
SYNC0 = 0
SYNC1 = 1
SYNC2 = 2

PULSE = 0  # none: keep-alive; the watchdog stops the robot without traffic [~2 s]
OPEN = 1  # none: start the servers (SIPs begin flowing)
CLOSE = 2  # none: close the connection, stop the servers
POLLING = 3  # string: sonar polling sequence (sonar numbers as bytes)
ENABLE = 4  # int: motors enabled (1) or disabled (0)
SETA = 5  # int: translational acceleration (+) or deceleration (-) [mm/s^2]
SETV = 6  # int: maximum translational velocity [mm/s]
SETO = 7  # none: reset the odometry origin to (0, 0, 0)
MOVE = 8  # int: translate by a distance, + forward [mm]
ROTATE = 9  # int: rotational velocity, duplicate of RVEL [deg/s]
SETRV = 10  # int: maximum rotational velocity [deg/s]
VEL = 11  # int: translational velocity, + forward [mm/s]
HEAD = 12  # int: turn to an absolute heading 0..359, counter-clockwise [deg]
DHEAD = 13  # int: turn relative to the current heading, + counter-clockwise [deg]
SAY = 15  # string: up to 20 (duration [20 ms], tone) byte pairs for the piezo
JOYINFO = 17  # int: joystick packets 0 stop, 1 one, 2 continuous
CONFIG = 18  # int: request one configuration packet (type 0x20)
ENCODER = 19  # int: > 0 continuous encoder packets, 0 stop
RVEL = 21  # int: rotational velocity, + counter-clockwise [deg/s]
DCHEAD = 22  # int: heading setpoint relative to the last setpoint [deg]
SETRA = 23  # int: rotational acceleration (+) or deceleration (-) [deg/s^2]
SONAR = 28  # int: all sonar on (1) or off (0)
STOP = 29  # none: stop with the set deceleration, motors stay enabled
DIGOUT = 30  # int: user outputs, bits 8-15 select, bits 0-7 set
VEL2 = 32  # int: wheel velocities, high byte left, low byte right [Vel2Divisor mm/s]
GRIPPER = 33  # int: gripper server command
ADSEL = 35  # int: A/D port reported in the SIP's analog field
GRIPPERVAL = 36  # int: gripper server value
GRIPPERPACREQUEST = 37  # int: gripper packet request
IOREQUEST = 40  # int: IO packets 0 stop, 1 one, > 1 continuous
PTUPOS = 41  # int: high byte port, low byte pulse width
TTY2 = 42  # string: bytes to the AUX1 serial port
GETAUX = 43  # int: request 1..200 bytes from AUX1, 0 flush
BUMPSTALL = 44  # int: stall on bump: 0 never, 1 front, 2 rear, 3 either ring
TCM2 = 45  # int: TCM2 compass module command
JOYDRIVE = 47  # int: drive from the robot's own joystick (1) or not (0)
SONARCYCLE = 48  # int: sonar cycle time [ms]
HOSTBAUD = 50  # int: host port baud 0=9600 1=19200 2=38400 3=57600 4=115200
AUX1BAUD = 51  # int: AUX1 baud, same codes
AUX2BAUD = 52  # int: AUX2 baud, same codes
E_STOP = 55  # none: emergency stop, ignores the deceleration (ARIA: ESTOP)
GYRO = 58  # int: gyro packets on (1) or off (0)
TTY3 = 66  # string: bytes to the AUX2 serial port
GETAUX2 = 67  # int: request bytes from AUX2
SOUNDTOG = 92  # int: piezo speaker muted (0) or enabled (1)

# MobileSim only.
SIM_RESET = 225  # none: back to the start pose, odometry reset
SIM_EXIT = 239  # int: quit the simulator with this exit code

VEL2_DIVISOR_MM_S = 20.0  # ARIA's default Vel2Divisor: one VEL2 unit [mm/s]
SAY_MAX_TONES = 20
SAY_DURATION_UNIT_MS = 20


def _int_arg(name: str, value: float) -> int:
    rounded = round(value)
    if not INT16_MIN <= rounded <= INT16_MAX:
        raise PacketError(f"ARCOS {name}: {value} does not fit the signed 16-bit argument")
    return rounded


def sync(n: int) -> bytes:
    """Handshake packet SYNC0, SYNC1 or SYNC2."""
    if n not in (SYNC0, SYNC1, SYNC2):
        raise PacketError(f"ARCOS sync: step {n} is not 0, 1 or 2")
    return command(n)


def pulse() -> bytes:
    return command(PULSE)


def open_() -> bytes:
    return command(OPEN)


def close() -> bytes:
    return command(CLOSE)


def enable(on: bool) -> bytes:
    return command_int(ENABLE, 1 if on else 0)


def sonar(on: bool) -> bytes:
    return command_int(SONAR, 1 if on else 0)


def config() -> bytes:
    """Ask for one CONFIG packet (ARIA sends ``comInt(CONFIG, 1)``)."""
    return command_int(CONFIG, 1)


def set_odometry_origin() -> bytes:
    return command(SETO)


def stop() -> bytes:
    return command(STOP)


def e_stop() -> bytes:
    return command(E_STOP)


def move(mm: float) -> bytes:
    """Translate by ``mm`` [mm], + forward; the firmware's position controller runs it."""
    return command_int(MOVE, _int_arg("MOVE", mm))


def rotate(deg_per_s: float) -> bytes:
    """Rotate at ``deg_per_s`` [deg/s], + counter-clockwise."""
    return command_int(ROTATE, _int_arg("ROTATE", deg_per_s))


def head(deg: float) -> bytes:
    """Turn to the absolute odometric heading ``deg`` [deg], normalised to 0..359."""
    return command_int(HEAD, round(deg) % 360)


def dhead(deg: float) -> bytes:
    """Turn by ``deg`` [deg] relative to the current heading, + counter-clockwise."""
    return command_int(DHEAD, _int_arg("DHEAD", deg))


def vel(mm_s: float) -> bytes:
    """Drive at ``mm_s`` [mm/s], + forward."""
    return command_int(VEL, _int_arg("VEL", mm_s))


def rvel(deg_s: float) -> bytes:
    """Turn at ``deg_s`` [deg/s], + counter-clockwise."""
    return command_int(RVEL, _int_arg("RVEL", deg_s))


def setv(mm_s: float) -> bytes:
    """Maximum translational velocity [mm/s]."""
    return command_int(SETV, _int_arg("SETV", mm_s))


def seta(mm_s2: float) -> bytes:
    """Translational acceleration (+) or deceleration (-) [mm/s^2]."""
    return command_int(SETA, _int_arg("SETA", mm_s2))


def setrv(deg_s: float) -> bytes:
    """Maximum rotational velocity [deg/s]."""
    return command_int(SETRV, _int_arg("SETRV", deg_s))


def setra(deg_s2: float) -> bytes:
    """Rotational acceleration (+) or deceleration (-) [deg/s^2]."""
    return command_int(SETRA, _int_arg("SETRA", deg_s2))


def bumpstall(rings: int) -> bytes:
    """Stall on bump: 0 never, 1 front ring, 2 rear ring, 3 either."""
    if rings not in (0, 1, 2, 3):
        raise PacketError(f"ARCOS BUMPSTALL: {rings} is not 0, 1, 2 or 3")
    return command_int(BUMPSTALL, rings)


def vel2_argument(left_mm_s: float, right_mm_s: float, divisor_mm_s: float = VEL2_DIVISOR_MM_S) -> int:
    """The VEL2 integer: left wheel in the high byte, right in the low byte, each a
    signed byte in units of ``divisor_mm_s`` (as ARIA's ``com2Bytes``)."""
    left = round(left_mm_s / divisor_mm_s)
    right = round(right_mm_s / divisor_mm_s)
    for side, units in (("left", left), ("right", right)):
        if not -128 <= units <= 127:
            raise PacketError(
                f"ARCOS VEL2: {side} wheel {units} x {divisor_mm_s} mm/s does not fit a signed byte"
            )
    packed = ((left & 0xFF) << 8) | (right & 0xFF)
    return packed - 0x10000 if packed > INT16_MAX else packed


def split_vel2(argument: int) -> tuple[int, int]:
    """Server side of VEL2: (left, right) wheel speeds in Vel2Divisor units."""
    packed = argument & 0xFFFF
    left, right = packed >> 8, packed & 0xFF
    return (left - 256 if left > 127 else left), (right - 256 if right > 127 else right)


def vel2(left_mm_s: float, right_mm_s: float, divisor_mm_s: float = VEL2_DIVISOR_MM_S) -> bytes:
    """Set each wheel's velocity [mm/s], quantised to ``divisor_mm_s`` steps."""
    return command_int(VEL2, vel2_argument(left_mm_s, right_mm_s, divisor_mm_s))


def say(tones: Sequence[tuple[float, int]]) -> bytes:
    """Beep: up to 20 (duration [ms], tone code) pairs; durations go in 20 ms steps."""
    if len(tones) > SAY_MAX_TONES:
        raise PacketError(f"ARCOS SAY: {len(tones)} tones, the firmware plays at most {SAY_MAX_TONES}")
    data = bytearray()
    for duration_ms, tone in tones:
        steps = round(duration_ms / SAY_DURATION_UNIT_MS)
        if not 0 <= steps <= 255 or not 0 <= tone <= 255:
            raise PacketError(f"ARCOS SAY: pair ({duration_ms} ms, {tone}) does not fit two bytes")
        data += bytes((steps, tone))
    return command_bytes(SAY, bytes(data))


def polling(sonar_order: Sequence[int]) -> bytes:
    """Sonar polling sequence: the sonar numbers in firing order."""
    if any(not 0 <= n <= 255 for n in sonar_order):
        raise PacketError(f"ARCOS POLLING: sonar numbers {list(sonar_order)} are not all bytes")
    return command_bytes(POLLING, bytes(sonar_order))

"""A fake Pioneer 2: the ARCOS firmware emulated behind a serial port, bytes only.

``FakePioneer`` is the server side of the protocol. It never shares an object with the
client: it reads the client's packets with its own ``PacketReceiver`` and answers with
bytes, so every test of the client, the controller and the brain runs the real
protocol end to end. What it emulates, as the Pioneer operations manual describes:

* the handshake: SYNC0 and SYNC1 echoed, SYNC2 answered with name, class, subclass;
* after OPEN, one SIP every 100 ms, in the robot units of its ``RobotParams`` (so the
  client's decode must get mm and degrees right); CLOSE stops the robot and goes back
  to waiting for SYNC0; OPEN resets the odometry origin;
* MOVE, ROTATE, HEAD, DHEAD, DCHEAD, VEL, RVEL, VEL2, STOP, E_STOP and the limits
  SETV, SETA, SETRV, SETRA, integrated in 10 ms physics sub-steps up to the clock's
  present whenever a command arrives or a SIP is due; ENABLE gates the motors;
* its own watchdog: without a client packet for 2 s the drives halt, and resume when
  a packet arrives;
* the world: each sub-step asks ``BodyWorld.advance`` whether the wheels may turn; a
  refusal stalls the wheels (no odometry progress, stall flags in the next SIP, motion
  setpoints dropped). The 8 front sonars hear ``BodyWorld.sonar_ranges_mm``, a few
  sonars per SIP round-robin as the firmware fires them.

Faults for tests: ``drop`` and ``corrupt`` (fractions of bytes lost or bit-flipped, in
both directions, from a seeded generator), ``go_silent()`` (no more bytes from the
robot), ``go_deaf()`` (the client's bytes no longer reach the robot), ``babble``
(noise instead of the protocol, as at a wrong baud rate), ``press_estop()`` (motors
off, ENABLE refused),
``unplug()`` (every read and write on the open port raises ``serial.SerialException``,
like a pulled USB adapter; ``unplug(for_s=...)`` plugs it back in later).

Time: one participant thread per robot wakes every SIP cycle through the injected
clock; commands are handled in the writer's thread at the clock's present. With a
``VirtualClock`` shared with the client, a minute of driving costs milliseconds.
"""

from __future__ import annotations

import math
import random
import threading
from dataclasses import dataclass
from enum import Enum
from typing import Callable
from urllib.parse import parse_qs, urlsplit

import serial

from body.arcos import commands as cmd
from body.arcos.angles import normalize_deg
from body.arcos.packet import CommandArgument, encode_packet, parse_command
from body.arcos.params import params_for
from body.arcos.receiver import PacketReceiver
from body.arcos.identity import RobotConfig, encode_config, encode_sync2_reply
from body.arcos.sip import encode_sip
from body.errors import PacketError
from body.world import BodyWorld, EmptyWorld
from memory.clock import Clock, RealClock

URL_HANDLER_PACKAGE = "body.urlhandler"
if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)

# [s] the firmware's physics sub-step: motion is integrated in these steps
PHYSICS_STEP_S = 0.010
SIP_CYCLE_S = 0.100  # [s] one server information packet per cycle, as ARCOS
WATCHDOG_S = 2.0  # [s] drives halt when no client packet arrived for this long

_STOPPED_MM_S = 0.5  # [mm/s] below this the drive counts as standing
_STOPPED_DEG_S = 0.05  # [deg/s]
_ARRIVED_MM = 0.05  # [mm] a MOVE closer than this to its goal is finished
_ARRIVED_DEG = 0.005  # [deg] a heading closer than this to its setpoint is reached
_INTER_BYTE_TIMEOUT_S = 0.05  # [s] a partial packet this old is rescanned as garbage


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
        if self._trans_remaining_mm is not None:
            rem = self._trans_remaining_mm
            desired = math.copysign(
                min(lim.trans_vel_max_mm_s, math.sqrt(2.0 * lim.trans_decel_mm_s2 * abs(rem))), rem
            )
        else:
            desired = max(-lim.trans_vel_max_mm_s, min(lim.trans_vel_max_mm_s, self._trans_goal_vel_mm_s))
        if not may_move:
            desired = 0.0
        rate = _ramp_rate(self.trans_vel_mm_s, desired, lim.trans_accel_mm_s2, lim.trans_decel_mm_s2)
        self.trans_vel_mm_s = _approach(self.trans_vel_mm_s, desired, rate * dt_s)
        distance = self.trans_vel_mm_s * dt_s
        if self._trans_remaining_mm is not None:
            rem = self._trans_remaining_mm
            if distance * rem > 0 and abs(distance) >= abs(rem):
                distance = rem
            self._trans_remaining_mm = rem - distance
            if abs(self._trans_remaining_mm) < _ARRIVED_MM:
                self._trans_remaining_mm = None
                self._trans_goal_vel_mm_s = 0.0
                self.trans_vel_mm_s = 0.0

        if self._heading_goal_deg is not None:
            error = normalize_deg(self._heading_goal_deg - heading_deg)
            desired_rot = math.copysign(
                min(lim.rot_vel_max_deg_s, math.sqrt(2.0 * lim.rot_decel_deg_s2 * abs(error))), error
            )
        else:
            error = None
            desired_rot = max(-lim.rot_vel_max_deg_s, min(lim.rot_vel_max_deg_s, self._rot_goal_vel_deg_s))
        if not may_move:
            desired_rot = 0.0
        rate = _ramp_rate(self.rot_vel_deg_s, desired_rot, lim.rot_accel_deg_s2, lim.rot_decel_deg_s2)
        self.rot_vel_deg_s = _approach(self.rot_vel_deg_s, desired_rot, rate * dt_s)
        rotation = self.rot_vel_deg_s * dt_s
        if error is not None:
            if rotation * error > 0 and abs(rotation) >= abs(error):
                rotation = error
            if abs(error - rotation) < _ARRIVED_DEG:
                self._heading_goal_deg = None
                self._rot_goal_vel_deg_s = 0.0
                self.rot_vel_deg_s = 0.0
        return distance, rotation


class CableLink:
    """The robot's end of one opened port: bytes in each direction plus the
    unplugged state. The URL handler's ``Serial`` talks only to this."""

    def __init__(self, robot: "FakePioneer", url: str) -> None:
        self.robot = robot
        self.url = url
        self.baudrate = 9600
        self._to_client = bytearray()
        self._broken = False
        self._hung_up = False
        self._cancelled = False

    # -- the robot's side
    def deliver(self, data: bytes) -> None:
        self._to_client += data

    def break_(self) -> None:
        self._broken = True
        self.robot.clock.notify()

    @property
    def attached(self) -> bool:
        return not (self._broken or self._hung_up)

    # -- the port's side
    def bytes_waiting(self) -> int:
        self._raise_if_broken()
        return len(self._to_client)

    def read(self, size: int, timeout_s: float | None) -> bytes:
        """Up to ``size`` bytes; waits (through the robot's clock) until ``size`` bytes
        are there or ``timeout_s`` has passed, as pyserial's read does."""
        self._raise_if_broken()
        self._cancelled = False
        if timeout_s != 0:
            self.robot.clock.wait_for(
                lambda: len(self._to_client) >= size or self._broken or self._cancelled or self._hung_up,
                timeout_s,
            )
        self._raise_if_broken()
        with self.robot.lock:
            data = bytes(self._to_client[:size])
            del self._to_client[:size]
        return data

    def write(self, data: bytes) -> None:
        self._raise_if_broken()
        self.robot.bytes_from_client(self, data)

    def discard_input(self) -> None:
        with self.robot.lock:
            self._to_client.clear()

    def cancel_read(self) -> None:
        self._cancelled = True
        self.robot.clock.notify()

    def hang_up(self) -> None:
        self._hung_up = True
        self.robot.clock.notify()

    def _raise_if_broken(self) -> None:
        if self._broken:
            raise serial.SerialException(
                f"device reports readiness to read but returned no data "
                f"(device disconnected or multiple access on port?) [{self.url}]"
            )


class FirmwareState(Enum):
    """Where the firmware is in its connection life: waiting for SYNC0, SYNC1,
    SYNC2, for OPEN, or serving (SIPs flowing)."""

    WAIT_SYNC0 = "wait SYNC0"
    WAIT_SYNC1 = "wait SYNC1"
    WAIT_SYNC2 = "wait SYNC2"
    WAIT_OPEN = "wait OPEN"
    OPEN = "open"


BATTERY_V = 12.5  # [V] a charged Pioneer 2 battery, as the SIP reports it
_RECEIVED_LOG_LENGTH = 256  # client commands kept for tests to inspect


@dataclass(frozen=True)
class ReceivedCommand:
    """One command the firmware accepted: when, which, with what argument."""

    time_s: float
    number: int
    argument: CommandArgument
    state: FirmwareState  # the firmware's connection state when it arrived


class FakePioneer:
    """The firmware of one Pioneer 2, its serial cable and its wheels."""

    def __init__(
        self,
        world: BodyWorld | None = None,
        clock: Clock | None = None,
        *,
        name: str = "FakePioneer",
        robot_class: str = "Pioneer",
        subclass: str = "p2dx",
        seed: int = 0,
        drop: float = 0.0,
        corrupt: float = 0.0,
        silent: bool = False,
        babble: bool = False,
        watchdog_s: float = WATCHDOG_S,
        sonars_per_sip: int = 4,
        battery_v: float = BATTERY_V,
        limits: DriveLimits | None = None,
        params_overrides: dict | None = None,
    ) -> None:
        if not 0.0 <= drop < 1.0 or not 0.0 <= corrupt < 1.0:
            raise ValueError(f"drop={drop} and corrupt={corrupt} must be fractions in [0, 1)")
        if sonars_per_sip < 1:
            raise ValueError(f"sonars_per_sip={sonars_per_sip} must be at least 1")
        self.world = world if world is not None else EmptyWorld()
        self.clock = clock if clock is not None else RealClock()
        self.identity = (name, robot_class, subclass)
        self.params = params_for(robot_class, subclass, params_overrides, warn=lambda _msg: None)
        self.lock = threading.Lock()
        self.drop = float(drop)
        self.corrupt = float(corrupt)
        self.silent = bool(silent)
        self.babble = bool(babble)
        self.watchdog_s = float(watchdog_s)
        self.battery_v = float(battery_v)
        self._sonars_per_sip = int(sonars_per_sip)
        self._rng = random.Random(seed)
        self._default_limits = limits or DriveLimits()
        self.drive = FirmwareDrive(DriveLimits(**vars(self._default_limits)))
        self.firmware_state = FirmwareState.WAIT_SYNC0
        self.received: list[ReceivedCommand] = []
        self._receiver = PacketReceiver()
        self._link: CableLink | None = None
        self._plugged = True
        self._plug_in_at_s: float | None = None
        self._pose = [0.0, 0.0, 0.0]  # odometry (x_mm, y_mm, theta_deg)
        self.motors_enabled = False
        self.estop_pressed = False
        self.watchdog_tripped = False
        self.deaf = False
        self.last_driven_s: float | None = None  # [s, clock] last sub-step the firmware drove the wheels
        self._last_packet_s = self.clock.now()
        self._last_byte_s = self.clock.now()
        self._physics_s = self.clock.now()
        self._stalled_left = False
        self._stalled_right = False
        self._next_sonar = 0
        self._stopping = False
        self._thread = self.clock.start_thread(self._run, name=f"fakepioneer-{name}")

    # -- what tests look at
    @property
    def odometry_pose(self) -> tuple[float, float, float]:
        """The firmware's integrated pose (x_mm, y_mm, theta_deg)."""
        with self.lock:
            return (self._pose[0], self._pose[1], self._pose[2])

    @property
    def is_open(self) -> bool:
        return self.firmware_state == FirmwareState.OPEN

    @property
    def moving(self) -> bool:
        return self.drive.moving and self.motors_enabled and not self.watchdog_tripped

    def commands_named(self, number: int) -> list[ReceivedCommand]:
        return [c for c in self.received if c.number == number and c.state == FirmwareState.OPEN]

    # -- faults
    def go_silent(self) -> None:
        """From now on the robot sends nothing (it still hears the client)."""
        self.silent = True

    def speak_again(self) -> None:
        self.silent = False

    def go_deaf(self) -> None:
        """From now on the client's bytes are lost on the way (the robot still sends)."""
        self.deaf = True

    def hear_again(self) -> None:
        self.deaf = False

    def unplug(self, for_s: float | None = None) -> None:
        """Pull the cable: the open port's reads and writes raise from now on and new
        opens fail; ``for_s`` [s] plugs it back in after that long."""
        with self.lock:
            self._plugged = False
            self._plug_in_at_s = None if for_s is None else self.clock.now() + for_s
            link, self._link = self._link, None
        if link is not None:
            link.break_()

    def press_estop(self, pressed: bool = True) -> None:
        """The red button: motors off and ENABLE refused until it is released."""
        with self.lock:
            self.estop_pressed = pressed
            if pressed:
                self.drive.halt()
                self.motors_enabled = False

    # -- the cable
    def plug(self, url: str) -> CableLink:
        """A port opens on the robot's cable (the URL handler's ``open``)."""
        with self.lock:
            if not self._plugged:
                raise serial.SerialException(
                    f"could not open port {url}: [Errno 2] No such file or directory (cable unplugged)"
                )
            old, self._link = self._link, CableLink(self, url)
            self._receiver = PacketReceiver()
            link = self._link
        if old is not None:
            old.break_()
        return link

    def bytes_from_client(self, link: CableLink, data: bytes) -> None:
        with self.lock:
            if link is not self._link or self.deaf:
                return
            now = self.clock.now()
            self._integrate_to(now)
            self._last_byte_s = now
            for payload in self._receiver.data_received(self._garble(data)):
                self._handle(payload, now)
        self.clock.notify()

    def shutdown(self) -> None:
        """Stop the firmware thread (the robot is switched off)."""
        self._stopping = True
        self.clock.notify()
        if threading.current_thread() is not self._thread:
            self.clock.join(self._thread, 1.0)
        link, self._link = self._link, None
        if link is not None:
            link.break_()

    # -- the firmware's cycle
    def _run(self) -> None:
        next_cycle_s = self.clock.now() + SIP_CYCLE_S
        while not self._stopping:
            self.clock.wait_for(lambda: self._stopping, max(0.0, next_cycle_s - self.clock.now()))
            if self._stopping:
                break
            with self.lock:
                self._cycle(self.clock.now())
            self.clock.notify()
            next_cycle_s += SIP_CYCLE_S

    def _cycle(self, now: float) -> None:
        self._integrate_to(now)
        if not self._plugged and self._plug_in_at_s is not None and now >= self._plug_in_at_s:
            self._plugged = True
            self._plug_in_at_s = None
        if self.babble:
            self._babble()
            return
        if self._receiver.pending_bytes and now - self._last_byte_s >= _INTER_BYTE_TIMEOUT_S:
            # A garbled count byte must not hold the next commands hostage.
            for payload in self._receiver.flush():
                self._handle(payload, now)
        if self.firmware_state != FirmwareState.OPEN:
            return
        if now - self._last_packet_s > self.watchdog_s:
            self.watchdog_tripped = True
        self._send(self._sip())
        self._stalled_left = self._stalled_right = False

    def _integrate_to(self, now: float) -> None:
        if not self.drive.moving:
            steps = int((now - self._physics_s) / PHYSICS_STEP_S + 1e-9)
            self._physics_s += steps * PHYSICS_STEP_S
            return
        while self._physics_s + PHYSICS_STEP_S <= now + 1e-9:
            self._physics_s += PHYSICS_STEP_S
            self._physics_step(PHYSICS_STEP_S)

    def _physics_step(self, dt_s: float) -> None:
        if self.is_open and self._physics_s - self._last_packet_s >= self.watchdog_s:
            self.watchdog_tripped = True  # the firmware's watchdog runs in its servo loop
        may_move = self.motors_enabled and not self.watchdog_tripped and self.is_open
        if may_move and self.drive.moving:
            self.last_driven_s = self._physics_s
        distance_mm, rotation_deg = self.drive.step(dt_s, self._pose[2], may_move)
        if distance_mm == 0.0 and rotation_deg == 0.0:
            return
        if not self.world.advance(distance_mm, math.radians(rotation_deg)):
            self.drive.halt()
            self._stalled_left = self._stalled_right = True
            return
        mid = math.radians(self._pose[2] + rotation_deg / 2.0)
        self._pose[0] += distance_mm * math.cos(mid)
        self._pose[1] += distance_mm * math.sin(mid)
        self._pose[2] = normalize_deg(self._pose[2] + rotation_deg)

    # -- commands
    def _handle(self, payload: bytes, now: float) -> None:
        try:
            number, argument = parse_command(payload)
        except PacketError:
            return  # the firmware ignores what it cannot parse
        state = self.firmware_state
        if len(self.received) >= _RECEIVED_LOG_LENGTH:
            del self.received[: _RECEIVED_LOG_LENGTH // 2]
        self.received.append(ReceivedCommand(now, number, argument, state))
        if state == FirmwareState.OPEN:
            self._last_packet_s = now
            self.watchdog_tripped = False
            self._serve(number, argument)
        else:
            self._synchronise(number, state)

    def _synchronise(self, number: int, state: FirmwareState) -> None:
        if number == cmd.SYNC0:
            self._send(encode_packet(bytes((cmd.SYNC0,))))
            self.firmware_state = FirmwareState.WAIT_SYNC1
        elif number == cmd.SYNC1 and state == FirmwareState.WAIT_SYNC1:
            self._send(encode_packet(bytes((cmd.SYNC1,))))
            self.firmware_state = FirmwareState.WAIT_SYNC2
        elif number == cmd.SYNC2 and state == FirmwareState.WAIT_SYNC2:
            self._send(encode_sync2_reply(*self.identity))
            self.firmware_state = FirmwareState.WAIT_OPEN
        elif number == cmd.OPEN and state == FirmwareState.WAIT_OPEN:
            self._open()
        else:
            self.firmware_state = FirmwareState.WAIT_SYNC0

    def _open(self) -> None:
        self.firmware_state = FirmwareState.OPEN
        self._pose = [0.0, 0.0, 0.0]
        self.drive = FirmwareDrive(DriveLimits(**vars(self._default_limits)))
        self.motors_enabled = False
        self.watchdog_tripped = False
        self._last_packet_s = self.clock.now()

    def _close(self) -> None:
        self.drive.halt()
        self.motors_enabled = False
        self.firmware_state = FirmwareState.WAIT_SYNC0

    def _serve(self, number: int, arg: CommandArgument) -> None:
        drive, limits = self.drive, self.drive.limits
        value = arg if isinstance(arg, int) else None
        if number == cmd.CLOSE:
            self._close()
        elif number == cmd.STOP:
            drive.stop()
        elif number == cmd.E_STOP:
            drive.halt()
        elif number == cmd.SETO:
            self._pose = [0.0, 0.0, 0.0]
        elif number == cmd.CONFIG:
            self._send_config()
        elif value is None:
            return  # every other command needs an integer argument
        elif number == cmd.ENABLE:
            self.motors_enabled = value != 0 and not self.estop_pressed
            if not self.motors_enabled:
                drive.halt()
        elif number == cmd.MOVE:
            drive.move(value)
        elif number in (cmd.ROTATE, cmd.RVEL):
            drive.set_rot_velocity(value)
        elif number == cmd.VEL:
            drive.set_velocity(value)
        elif number == cmd.HEAD:
            drive.set_heading(value)
        elif number == cmd.DHEAD:
            drive.set_heading(self._pose[2] + value)
        elif number == cmd.DCHEAD:
            base = drive.heading_goal_deg if drive.heading_goal_deg is not None else self._pose[2]
            drive.set_heading(base + value)
        elif number == cmd.VEL2:
            self._vel2(value)
        elif number == cmd.SETV and value > 0:
            limits.trans_vel_max_mm_s = float(value)
        elif number == cmd.SETA and value != 0:
            if value > 0:
                limits.trans_accel_mm_s2 = float(value)
            else:
                limits.trans_decel_mm_s2 = float(-value)
        elif number == cmd.SETRV and value > 0:
            limits.rot_vel_max_deg_s = float(value)
        elif number == cmd.SETRA and value != 0:
            if value > 0:
                limits.rot_accel_deg_s2 = float(value)
            else:
                limits.rot_decel_deg_s2 = float(-value)

    def _vel2(self, argument: int) -> None:
        """Independent wheel speeds, recomposed into translation and rotation as the
        firmware does (Vel2Divisor mm/s per unit)."""
        left_units, right_units = cmd.split_vel2(argument)
        left = left_units * self.params.vel2_divisor_mm_s
        right = right_units * self.params.vel2_divisor_mm_s
        self.drive.set_velocity((left + right) / 2.0)
        rot_rad_s = (right - left) / 2.0 * self.params.diff_conv_factor
        self.drive.set_rot_velocity(math.degrees(rot_rad_s))

    # -- bytes out
    def _send(self, frame: bytes) -> None:
        link = self._link
        if link is None or self.silent or self.babble or not link.attached:
            return
        link.deliver(self._garble(frame))

    def _babble(self) -> None:
        """Another device on the port (or the robot at another baud rate): noise
        that never contains the header byte 0xFA, so it never frames a packet."""
        link = self._link
        if link is not None and link.attached:
            link.deliver(bytes(self._rng.choice(range(0xFA)) for _ in range(24)))

    def _sip(self) -> bytes:
        drive = self.drive
        wheel_offset_mm_s = math.radians(drive.rot_vel_deg_s) / self.params.diff_conv_factor
        return encode_sip(
            self.params,
            x_mm=self._pose[0],
            y_mm=self._pose[1],
            theta_deg=self._pose[2],
            battery_v=self.battery_v,
            left_vel_mm_s=drive.trans_vel_mm_s - wheel_offset_mm_s,
            right_vel_mm_s=drive.trans_vel_mm_s + wheel_offset_mm_s,
            rot_vel_deg_s=drive.rot_vel_deg_s,
            motors_enabled=self.motors_enabled,
            estop_pressed=self.estop_pressed,
            sonar_arrays=1,
            left_stalled=self._stalled_left,
            right_stalled=self._stalled_right,
            control_heading_deg=drive.heading_goal_deg,
            sonar=self._next_sonar_readings(),
            moving=self.moving,
        )

    def _send_config(self) -> None:
        name, robot_class, subclass = self.identity
        limits = self.drive.limits
        self._send(
            encode_config(
                RobotConfig(
                    robot_type=robot_class,
                    subtype=subclass,
                    serial_number="FAKE0001",
                    four_motors=0,
                    rot_vel_top_deg_s=round(self.params.max_rot_velocity_deg_s or 360),
                    trans_vel_top_mm_s=round(self.params.max_velocity_mm_s or 2000),
                    rot_accel_top_deg_s2=300,
                    trans_accel_top_mm_s2=1000,
                    pwm_max=1000,
                    name=name,
                    sip_cycle_ms=round(SIP_CYCLE_S * 1000),
                    host_baud=0,
                    aux1_baud=0,
                    has_gripper=0,
                    front_sonar=1,
                    rear_sonar=0,
                    low_battery_dv=110,
                    rev_count=16570,
                    watchdog_ms=round(self.watchdog_s * 1000),
                    normal_motor_packets=0,
                    stall_val=200,
                    stall_count=100,
                    joy_vel_mm_s=300,
                    joy_rot_vel_deg_s=50,
                    rot_vel_max_deg_s=round(limits.rot_vel_max_deg_s),
                    trans_vel_max_mm_s=round(limits.trans_vel_max_mm_s),
                    rot_accel_deg_s2=round(limits.rot_accel_deg_s2),
                    rot_decel_deg_s2=round(limits.rot_decel_deg_s2),
                    rot_kp=40,
                    rot_kv=20,
                    rot_ki=0,
                    trans_accel_mm_s2=round(limits.trans_accel_mm_s2),
                    trans_decel_mm_s2=round(limits.trans_decel_mm_s2),
                )
            )
        )

    def _garble(self, data: bytes) -> bytes:
        if not (self.drop or self.corrupt):
            return data
        out = bytearray()
        for byte in data:
            if self.drop and self._rng.random() < self.drop:
                continue
            if self.corrupt and self._rng.random() < self.corrupt:
                byte ^= 1 << self._rng.randrange(8)
            out.append(byte)
        return bytes(out)

    def _next_sonar_readings(self) -> list[tuple[int, float]]:
        ring = self.params.front_ring
        count = len(ring)
        if count == 0:
            return []
        numbers = [(self._next_sonar + i) % count for i in range(min(self._sonars_per_sip, count))]
        self._next_sonar = (self._next_sonar + len(numbers)) % count
        ranges = self.world.sonar_ranges_mm([ring[n] for n in numbers])
        return list(zip(numbers, ranges))


# -- the registry behind fakepioneer://NAME

_URL_OPTIONS: dict[str, Callable[[str], object]] = {
    "seed": int,
    "name": str,
    "class": str,
    "subclass": str,
    "drop": float,
    "corrupt": float,
    "silent": lambda text: text.strip().lower() in ("1", "true", "yes", "on"),
    "babble": lambda text: text.strip().lower() in ("1", "true", "yes", "on"),
    "watchdog_s": float,
    "sonars_per_sip": int,
    "battery_v": float,
}
_OPTION_KEYWORDS = {"class": "robot_class"}

_registry: dict[str, FakePioneer] = {}
_registry_lock = threading.Lock()


def register_fake_robot(
    port_name: str, /, world: BodyWorld | None = None, clock: Clock | None = None, **options
) -> FakePioneer:
    """Switch on a fake robot reachable as ``fakepioneer://PORT_NAME``, driving in
    ``world`` on ``clock`` (share the clock with the client!). ``options`` are
    ``FakePioneer``'s keywords. A robot already registered under the name is
    switched off and replaced."""
    robot = FakePioneer(world, clock, **options)
    with _registry_lock:
        old, _registry[port_name] = _registry.get(port_name), robot
    if old is not None:
        old.shutdown()
    return robot


def unregister_fake_robot(name: str) -> None:
    """Switch the robot off and forget it; the next open of the name builds a new one."""
    with _registry_lock:
        robot = _registry.pop(name, None)
    if robot is not None:
        robot.shutdown()


def fake_robot(name: str) -> FakePioneer | None:
    with _registry_lock:
        return _registry.get(name)


def parse_fake_url(url: str) -> tuple[str, dict[str, object]]:
    """``fakepioneer://NAME?opt=value&..`` -> (NAME, FakePioneer keywords); ValueError
    naming the option for anything it does not know."""
    parts = urlsplit(url)
    if parts.scheme.lower() != "fakepioneer":
        raise ValueError(f"{url!r} is not a fakepioneer:// URL")
    name = (parts.netloc + parts.path).strip("/") or "default"
    options: dict[str, object] = {}
    for key, values in parse_qs(parts.query, keep_blank_values=True).items():
        convert = _URL_OPTIONS.get(key)
        if convert is None:
            raise ValueError(f"unknown option {key!r} (known: {', '.join(sorted(_URL_OPTIONS))})")
        try:
            options[_OPTION_KEYWORDS.get(key, key)] = convert(values[-1])
        except ValueError:
            raise ValueError(f"option {key}={values[-1]!r} is not a valid {key}") from None
    return name, options


def robot_for_url(url: str) -> FakePioneer:
    """The robot behind ``url``. A registered name is used as registered (the URL's
    options are ignored). An unregistered name gets a new robot built from the URL's
    options, in an ``EmptyWorld``, on a ``RealClock``: a client that did not plug a
    clock in runs in real time, which is always consistent; register the name with
    the client's ``VirtualClock`` to run faster than real time."""
    name, options = parse_fake_url(url)
    with _registry_lock:
        robot = _registry.get(name)
        if robot is None:
            robot = FakePioneer(**options)  # type: ignore[arg-type]
            _registry[name] = robot
    return robot

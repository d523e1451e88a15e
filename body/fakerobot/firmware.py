"""The fake Pioneer's firmware: the connection states, the command set, the 100 ms
SIP cycle, the watchdog and the faults tests inject (see ``body.fakerobot``)."""

from __future__ import annotations

import math
import random
import threading
from dataclasses import dataclass
from enum import Enum

import serial

from body.arcos import commands as cmd
from body.arcos.angles import normalize_deg
from body.arcos.identity import encode_sync2_reply
from body.arcos.packet import CommandArgument, encode_packet, parse_command
from body.arcos.params import params_for
from body.arcos.receiver import PacketReceiver
from body.errors import PacketError
from body.fakerobot.cable import CableLink, babble, garble
from body.fakerobot.drive import PHYSICS_STEP_S, DriveLimits, FirmwareDrive
from body.fakerobot.reports import SIP_CYCLE_S, SonarFiring, config_packet, motor_sip
from body.world import BodyWorld, EmptyWorld
from memory.clock import Clock, RealClock

WATCHDOG_S = 2.0  # [s] drives halt when no client packet arrived for this long
BATTERY_V = 12.5  # [V] a charged Pioneer 2 battery, as the SIP reports it
_INTER_BYTE_TIMEOUT_S = 0.05  # [s] a partial packet this old is rescanned as garbage
_RECEIVED_LOG_LENGTH = 256  # client commands kept for tests to inspect


class FirmwareState(Enum):
    """Where the firmware is in its connection life: waiting for SYNC0, SYNC1,
    SYNC2, for OPEN, or serving (SIPs flowing)."""

    WAIT_SYNC0 = "wait SYNC0"
    WAIT_SYNC1 = "wait SYNC1"
    WAIT_SYNC2 = "wait SYNC2"
    WAIT_OPEN = "wait OPEN"
    OPEN = "open"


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
        self._rng = random.Random(seed)
        self._default_limits = limits or DriveLimits()
        self.drive = FirmwareDrive(DriveLimits(**vars(self._default_limits)))
        self._sonar_firing = SonarFiring(self.params.front_ring, sonars_per_sip)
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
        self._physics_origin_s = self.clock.now()
        self._physics_steps = 0  # sub-steps integrated since the origin: counted, so float sums cannot drift
        self._stalled = False  # the wheels stalled since the last SIP
        self._stopping = False
        self._thread = self.clock.start_thread(self._run, name=f"fakepioneer-{name}")

    # -- what tests look at
    @property
    def odometry_pose(self) -> tuple[float, float, float]:
        """The firmware's integrated pose (x_mm, y_mm, theta_deg)."""
        with self.lock:
            return (self._pose[0], self._pose[1], self._pose[2])

    def reset_odometry(self) -> None:
        """What SETO does: the integrated pose back to (0, 0, 0). The experimenter
        starting a trial afresh, so that no trial's odometry (rounded to whole mm
        in the SIP) depends on how far the trials before it drove."""
        with self.lock:
            self._zero_odometry()

    def _zero_odometry(self) -> None:
        self._pose = [0.0, 0.0, 0.0]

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
            for payload in self._receiver.data_received(garble(data, self.drop, self.corrupt, self._rng)):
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
        self._stalled = False

    @property
    def _physics_s(self) -> float:
        """[s, clock] the last integrated sub-step."""
        return self._physics_origin_s + self._physics_steps * PHYSICS_STEP_S

    def _integrate_to(self, now: float) -> None:
        due = int((now - self._physics_origin_s) / PHYSICS_STEP_S + 1e-9)
        if not self.drive.moving:
            self._physics_steps = max(self._physics_steps, due)
            return
        while self._physics_steps < due:
            self._physics_steps += 1
            self._physics_step(PHYSICS_STEP_S)

    def _physics_step(self, dt_s: float) -> None:
        """Servos, world and odometry, every 10 ms of driving: each state is read once."""
        now_s = self._physics_s
        is_open = self.firmware_state == FirmwareState.OPEN
        if is_open and now_s - self._last_packet_s >= self.watchdog_s:
            self.watchdog_tripped = True  # the firmware's watchdog runs in its servo loop
        may_move = self.motors_enabled and not self.watchdog_tripped and is_open
        drive, pose = self.drive, self._pose
        if may_move and drive.moving:
            self.last_driven_s = now_s
        distance_mm, rotation_deg = drive.step(dt_s, pose[2], may_move)
        if distance_mm == 0.0 and rotation_deg == 0.0:
            return
        if not self.world.advance(distance_mm, math.radians(rotation_deg)):
            drive.halt()
            self._stalled = True
            return
        mid = math.radians(pose[2] + rotation_deg / 2.0)
        pose[0] += distance_mm * math.cos(mid)
        pose[1] += distance_mm * math.sin(mid)
        pose[2] = normalize_deg(pose[2] + rotation_deg)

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
            self._zero_odometry()
        elif number == cmd.CONFIG:
            self._send(config_packet(self.identity, self.params, self.drive.limits, self.watchdog_s))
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
        link.deliver(garble(frame, self.drop, self.corrupt, self._rng))

    def _sip(self) -> bytes:
        return motor_sip(
            self.params, self._pose, self.drive, battery_v=self.battery_v, motors_enabled=self.motors_enabled,
            estop_pressed=self.estop_pressed, stalled=self._stalled, sonar=self._sonar_firing.fire(self.world),
            moving=self.moving,
        )

    def _babble(self) -> None:
        link = self._link
        if link is not None and link.attached:
            link.deliver(babble(self._rng))

"""The Pioneer client: one ARCOS connection kept alive, its SIPs turned into state.

Every port is opened with ``serial.serial_for_url``, so a real robot on
``/dev/ttyS0``, MobileSim on ``socket://localhost:8101`` and the fake robot on
``fakepioneer://NAME`` are the same to this module. The connection follows ARIA's
``ArRobot``:

1. handshake (``body.handshake``): CLOSE, then SYNC0, SYNC1, SYNC2, each answered by
   the robot; SYNC2's answer names the robot (name, class, subclass), which picks its
   ``RobotParams``. A noisy line gets retries for a while, and the error names what
   was heard;
2. OPEN (the SIPs begin), ENABLE the motors;
3. a heartbeat thread sends PULSE whenever nothing was sent for 500 ms, because the
   robot's own watchdog halts the drives after ~2 s without a command;
4. a link thread reads the port, decodes every SIP into an immutable ``RobotState``
   (pose, velocities, battery, stall, sonar with their times) and calls the state
   listeners; it drops the connection with a readable reason when no SIP arrived for
   ``sip_timeout_s`` (ARIA's 8 s) or the port fails, then reconnects with growing
   back-off (1, 2, 4, 8 s) until a retry limit, after which the link is FATAL.

A link can die one way: the robot's SIPs stop while our commands still reach it.
Then the robot drives on blind, and every PULSE (or handshake SYNC0, the same
command 0 to an open robot) feeds its watchdog. So SIPs older than ``sip_stale_s``
(default 1 s, below the robot's 2 s watchdog) make the client send STOP, then
E_STOP (the robot cannot be seen, so it counts as still moving), and then nothing
else: no PULSE, no command, until a fresh SIP arrives, so the robot's own watchdog
halts it too. Every handshake begins with CLOSE, so a session the robot still
keeps open is ended rather than kept alive by the SYNC packets.

The pose in ``RobotState`` starts at (0, 0, 0) when the client connects and stays
continuous across reconnects (the robot may reset its odometry on OPEN): a
reconnect continues from the last pose heard.

All waiting goes through the injected clock; both threads are clock participants.
"""

from __future__ import annotations

import atexit
import errno
import logging
import math
import threading
from dataclasses import dataclass, field
from enum import Enum
from typing import Callable, Mapping, Sequence

import serial

from body.arcos import commands as cmd
from body.arcos.angles import normalize_deg
from body.arcos.params import RobotParams, params_for
from body.arcos.receiver import PacketReceiver
from body.handshake import HANDSHAKE_BUDGET_S, HANDSHAKE_TRIES, Handshake
from body.arcos.identity import RobotIdentity
from body.arcos.sip import (
    OdometryTracker,
    SonarMerger,
    SonarReading,
    decode_sip,
    is_sip,
)
from body.errors import BodyError, HandshakeError, LinkLostError, PacketError, PortError
from memory.clock import Clock

URL_HANDLER_PACKAGE = "body.urlhandler"
if URL_HANDLER_PACKAGE not in serial.protocol_handler_packages:
    serial.protocol_handler_packages.append(URL_HANDLER_PACKAGE)

_log = logging.getLogger(__name__)

Pose = tuple[float, float, float]  # (x_mm, y_mm, theta_deg)

SIP_TIMEOUT_S = 8.0  # [s] ARIA's connection timeout: no SIP for this long = link lost
SIP_STALE_S = 1.0  # [s] no SIP for this long: stop the robot and stop feeding its watchdog
ROBOT_WATCHDOG_S = 2.0  # [s] the firmware halts the drives after this long without a command
ESTOP_AFTER_S = 0.2  # [s] after a stale-SIP STOP, E_STOP this much later
PULSE_INTERVAL_S = 0.5  # [s] send PULSE when nothing else was sent for this long
BACKOFF_S = (1.0, 2.0, 4.0, 8.0)  # [s] waits before reconnect attempts 1, 2, 3, 4..
_OPEN_ROUNDS = 5  # handshake + OPEN rounds before a robot that never sends SIPs is given up
_OPEN_WINDOWS = 3  # open_timeout_s windows to wait for an intact SIP while bytes do arrive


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


def port_problem(url: str, exc: BaseException) -> str:
    """A one-line explanation of why ``url`` did not open, with what to check."""
    text = str(exc)
    code = getattr(exc, "errno", None)
    lowered = text.lower()
    if code == errno.ENOENT or "no such file" in lowered:
        return f"serial port {url} does not exist: check the cable and the device name (ls /dev/tty*)"
    if code == errno.EACCES or "permission denied" in lowered:
        return (
            f"permission denied on serial port {url}: "
            "add your user to the 'dialout' group, then log in again"
        )
    if code == errno.EBUSY or "busy" in lowered:
        return f"serial port {url} is busy: another program (MobileSim client, minicom?) holds it"
    if "connection refused" in lowered:
        return f"nothing listens at {url}: is MobileSim (TCP port 8101) or the robot's server running?"
    return f"cannot open port {url}: {text.strip() or type(exc).__name__}"


def _set_timeout(port, timeout_s: float) -> None:
    # Setting pyserial's timeout reconfigures the port: only when it changes.
    if port.timeout != timeout_s:
        port.timeout = timeout_s


class PioneerClient:
    """One robot's connection: handshake, heartbeat, SIP decoding, watchdog, reconnect."""

    def __init__(
        self,
        port_url: str,
        clock: Clock,
        params_overrides: Mapping[str, object] | None = None,
        baud: int = 9600,
        sip_timeout_s: float = SIP_TIMEOUT_S,
        *,
        pulse_interval_s: float = PULSE_INTERVAL_S,
        read_timeout_s: float = 0.1,
        reply_timeout_s: float = 0.5,
        handshake_tries: int = HANDSHAKE_TRIES,
        handshake_budget_s: float = HANDSHAKE_BUDGET_S,
        open_timeout_s: float = 2.0,
        backoff_s: Sequence[float] = BACKOFF_S,
        max_reconnect_attempts: int = 5,
        stop_at_exit: bool = True,
        warn: Callable[[str], None] | None = None,
        sip_stale_s: float = SIP_STALE_S,
    ) -> None:
        if not 0.0 < sip_stale_s < min(ROBOT_WATCHDOG_S, sip_timeout_s):
            raise BodyError(
                f"stale-SIP bound sip_stale_s = {sip_stale_s} s for {port_url} must be above 0 and below "
                f"the robot's {ROBOT_WATCHDOG_S:.0f} s watchdog and sip_timeout_s ({sip_timeout_s} s): "
                f"use {SIP_STALE_S} s"
            )
        self.url = port_url
        self._clock = clock
        self._overrides = dict(params_overrides or {})
        self._baud = baud
        self.sip_timeout_s = float(sip_timeout_s)
        self.sip_stale_s = float(sip_stale_s)
        self._pulse_interval_s = float(pulse_interval_s)
        self._read_timeout_s = float(read_timeout_s)
        self._reply_timeout_s = float(reply_timeout_s)
        self._handshake_tries = int(handshake_tries)
        self._handshake_budget_s = float(handshake_budget_s)
        self._open_timeout_s = float(open_timeout_s)
        self._backoff_s = tuple(backoff_s) or (1.0,)
        self._max_reconnect_attempts = int(max_reconnect_attempts)
        self._stop_at_exit = stop_at_exit
        self._warn = warn or _log.warning

        self.identity: RobotIdentity | None = None
        self.params: RobotParams | None = None
        self._port = None
        self._write_lock = threading.Lock()
        self._state_lock = threading.Lock()
        self._state: RobotState | None = None
        self._link = LinkState(LinkStatus.CLOSED, "not connected yet", clock.now(), 0)
        self._state_listeners: list[Callable[[RobotState], None]] = []
        self._closing = False
        self._last_sent_s = clock.now()
        self._last_sip_s = clock.now()
        self._sip_count = 0
        self._stale_stop_s: float | None = None  # [s, clock] when stale SIPs made us send STOP
        self._stale_estop_sent = False
        self._receiver = PacketReceiver()
        self._backlog: list[bytes] = []  # packets read ahead during the handshake
        self._odometry: OdometryTracker | None = None
        self._session_origin: Pose | None = None
        self._pose_offset: Pose = (0.0, 0.0, 0.0)
        self._sonar = SonarMerger()
        self._threads: list[threading.Thread] = []

    # -- life cycle
    def connect(self) -> RobotIdentity:
        """Open the port, shake hands, OPEN, enable the motors and start the link and
        heartbeat threads. PortError / HandshakeError say what to check."""
        if self._threads:
            raise BodyError(f"robot client on {self.url} is already connected; close() it first")
        with self._clock.participant():
            self._closing = False
            self._set_link(LinkStatus.CONNECTING, f"connecting to {self.url}")
            try:
                self._start_session()
            except BodyError as exc:
                self._set_link(LinkStatus.CLOSED, str(exc))
                raise
            self._threads = [
                self._clock.start_thread(self._link_loop, name=f"pioneer-link {self.url}"),
                self._clock.start_thread(self._heartbeat_loop, name=f"pioneer-pulse {self.url}"),
            ]
            if self._stop_at_exit:
                atexit.register(self.close)
        assert self.identity is not None
        return self.identity

    def close(self) -> None:
        """Stop the motors, CLOSE the connection, end the threads. Safe to call twice."""
        if self._link.status == LinkStatus.CLOSED and not self._threads:
            return
        with self._clock.participant():
            if self._link.status == LinkStatus.CONNECTED:
                self._send_now(cmd.stop())
                self._send_now(cmd.close())
            self._end("closed by the client")

    def abandon(self) -> None:
        """The process dies: the threads end and the port closes with nothing more
        sent (no STOP, no CLOSE), so the robot is left to its own watchdog. For tests
        and the soak benchmark, which kill a brain without killing their own process."""
        with self._clock.participant():
            self._end("abandoned: the process died")

    def _end(self, reason: str) -> None:
        self._closing = True
        self._clock.notify()
        port = self._port
        if port is not None:
            try:
                port.cancel_read()
            except (AttributeError, OSError, serial.SerialException):
                pass
        for thread in self._threads:
            self._clock.join(thread, 2.0)
        self._threads = []
        self._close_port()
        self._set_link(LinkStatus.CLOSED, reason)
        try:
            atexit.unregister(self.close)
        except Exception:  # interpreter shutting down
            pass

    def __enter__(self) -> "PioneerClient":
        self.connect()
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    # -- what the rest of the brain uses
    @property
    def state(self) -> RobotState | None:
        """The latest robot state, None before the first SIP."""
        with self._state_lock:
            return self._state

    @property
    def link(self) -> LinkState:
        return self._link

    @property
    def connected(self) -> bool:
        return self._link.status == LinkStatus.CONNECTED

    @property
    def sips_stale(self) -> bool:
        """True while SIPs are older than ``sip_stale_s``: commands are refused."""
        return self._stale_stop_s is not None

    @property
    def clock(self) -> Clock:
        return self._clock

    def raise_if_lost(self) -> None:
        """LinkLostError if the link gave up (FATAL) or was never made."""
        link = self._link
        if link.status == LinkStatus.FATAL:
            raise LinkLostError(link.reason)
        if link.status == LinkStatus.CLOSED:
            raise LinkLostError(f"robot on {self.url} is not connected ({link.reason})")

    def add_state_listener(self, listener: Callable[[RobotState], None]) -> Callable[[], None]:
        """Call ``listener(state)`` (in the link thread) for every SIP; returns the
        function that removes it. A listener must return quickly and never wait."""
        self._state_listeners.append(listener)
        return lambda: self._state_listeners.remove(listener) if listener in self._state_listeners else None

    def send(self, frame: bytes) -> bool:
        """Write one command packet; False (nothing written) while the link is down
        or the SIPs are stale (the robot cannot be seen: only STOP and E_STOP go out)."""
        if self._stale_stop_s is not None and frame not in (cmd.stop(), cmd.e_stop()):
            return False
        return self._send_now(frame)

    def _send_now(self, frame: bytes) -> bool:
        if self._link.status != LinkStatus.CONNECTED or self._closing:
            return False
        with self._write_lock:
            port = self._port
            if port is None:
                return False
            try:
                port.write(frame)
            except (serial.SerialException, OSError):
                return False  # the link thread notices and reconnects
            self._last_sent_s = self._clock.now()
        return True

    def wait_for_state(
        self, predicate: Callable[[RobotState], bool], timeout_s: float
    ) -> RobotState | None:
        """Wait (through the clock) until a state satisfies ``predicate``."""
        def ready() -> bool:
            st = self.state
            return st is not None and predicate(st)

        given_up = (LinkStatus.FATAL, LinkStatus.CLOSED)
        self._clock.wait_for(lambda: ready() or self._link.status in given_up, timeout_s)
        st = self.state
        return st if st is not None and predicate(st) else None

    def wait_for_sips(self, count: int, timeout_s: float) -> RobotState | None:
        """Wait for ``count`` more SIPs; the newest state, or None on timeout."""
        target = self._sip_count + count
        return self.wait_for_state(lambda st: st.sip_count >= target, timeout_s)

    # -- one connection session
    def _open_port(self):
        try:
            return serial.serial_for_url(self.url, baudrate=self._baud, timeout=self._read_timeout_s)
        except ValueError as exc:
            raise PortError(
                f"port {self.url}: {exc}; use a device (/dev/ttyS0), socket://HOST:8101 (MobileSim) "
                "or fakepioneer://NAME"
            ) from None
        except (serial.SerialException, OSError) as exc:
            raise PortError(port_problem(self.url, exc)) from None

    def _start_session(self) -> None:
        port = self._open_port()
        try:
            identity, params, receiver, first = self._shake_hands_and_open(port)
        except (serial.SerialException, OSError) as exc:
            self._close_quietly(port)
            raise PortError(f"port {self.url} failed during the handshake: {exc}") from None
        except BodyError:
            self._close_quietly(port)
            raise
        with self._write_lock:
            self._port = port
            self._receiver = receiver
            self.identity, self.params = identity, params
            self._odometry = OdometryTracker(params)
            self._session_origin = None
            self._stale_stop_s = None
            self._stale_estop_sent = False
            self._last_sent_s = self._clock.now()
        sessions = self._link.sessions + 1
        self._last_sip_s = self._clock.now()
        self._link = LinkState(
            LinkStatus.CONNECTED, f"connected to {identity.name} on {self.url}", self._clock.now(), sessions
        )
        self._notify_link()
        later, self._backlog = self._backlog, []
        for payload in [first, *later]:
            if is_sip(payload):
                self._on_sip(payload)
        self.send(cmd.enable(True))

    def _handshake(self, port) -> RobotIdentity:
        return Handshake(
            self.url, self._clock, self, baud=self._baud, reply_timeout_s=self._reply_timeout_s,
            tries=self._handshake_tries, budget_s=self._handshake_budget_s,
        ).run(port)

    def _forget_backlog(self) -> None:
        self._backlog.clear()

    def _shake_hands_and_open(self, port) -> tuple[RobotIdentity, RobotParams, PacketReceiver, bytes]:
        """Handshake, then OPEN and the first SIP. A lost OPEN leaves the robot
        waiting for it, and anything else sent then (a PULSE is a SYNC0) restarts its
        handshake, so the whole round is repeated rather than OPEN alone."""
        for _round in range(_OPEN_ROUNDS):
            identity = self._handshake(port)
            params = params_for(identity.robot_class, identity.subclass, self._overrides, warn=self._warn)
            receiver = PacketReceiver()
            first = self._open_servers(port, receiver, params)
            if first is not None:
                return identity, params, receiver, first
        raise HandshakeError(
            f"robot {identity.name} on {self.url} answered the handshake but sent no SIP within "
            f"{self._open_timeout_s:.1f} s of OPEN, {_OPEN_ROUNDS} times: power-cycle the robot"
        )

    def _open_servers(self, port, receiver: PacketReceiver, params: RobotParams) -> bytes | None:
        """OPEN, then wait for the first SIP; its payload, or None if none came."""
        self._write_raw(port, cmd.open_())
        deadline = self._clock.now() + self._open_timeout_s
        heard, windows = 0, 1
        while True:
            if self._clock.now() >= deadline:
                if not heard or windows >= _OPEN_WINDOWS:
                    return None
                # Bytes arrive but no intact SIP yet: a noisy line, not a lost OPEN.
                heard, windows = 0, windows + 1
                deadline += self._open_timeout_s
            payload, got = self._read_packet(port, receiver, deadline - self._clock.now())
            heard += got
            if payload is not None and is_sip(payload):
                try:
                    decode_sip(payload, params)
                except PacketError:
                    continue
                return payload

    def _read_packet(self, port, receiver: PacketReceiver, timeout_s: float) -> tuple[bytes | None, int]:
        """The next packet within ``timeout_s`` [s], and how many raw bytes arrived.
        Packets that arrived together with it wait in ``self._backlog``."""
        deadline = self._clock.now() + timeout_s
        got = 0
        while not self._backlog:
            remaining = deadline - self._clock.now()
            if remaining <= 0:
                return None, got
            _set_timeout(port, min(self._read_timeout_s, remaining))
            data = port.read(max(1, port.in_waiting))
            got += len(data)
            self._backlog += receiver.data_received(data) if data else receiver.flush()
        return self._backlog.pop(0), got

    def _write_raw(self, port, frame: bytes) -> None:
        with self._write_lock:
            port.write(frame)
            self._last_sent_s = self._clock.now()

    # -- the link thread
    def _link_loop(self) -> None:
        while not self._closing:
            status = self._link.status
            if status == LinkStatus.CONNECTED:
                self._read_once()
            elif status == LinkStatus.BACKOFF:
                self._reconnect()
            else:
                return

    def _read_once(self) -> None:
        port = self._port
        try:
            _set_timeout(port, self._read_timeout_s)
            data = port.read(max(1, port.in_waiting))
        except (serial.SerialException, OSError, AttributeError, TypeError) as exc:
            if not self._closing:
                self._lose(f"port {self.url} failed: {exc}")
            return
        payloads = self._receiver.data_received(data) if data else self._receiver.flush()
        for payload in payloads:
            if is_sip(payload):
                self._on_sip(payload)
        silent_s = self._clock.now() - self._last_sip_s
        if silent_s > self.sip_stale_s and not self._closing:
            self._stop_blind(silent_s)
        if silent_s > self.sip_timeout_s and not self._closing:
            self._lose(
                f"no SIP from the robot on {self.url} for {silent_s:.1f} s "
                "(robot switched off, cable loose, or another program on the port?)"
            )

    def _stop_blind(self, silent_s: float) -> None:
        """SIPs are stale: STOP, E_STOP a little later, then stay quiet."""
        now = self._clock.now()
        if self._stale_stop_s is None:
            self._stale_stop_s = now
            self._warn(
                f"no SIP from the robot on {self.url} for {silent_s:.1f} s: stopping it and "
                "sending nothing more until it is heard again"
            )
            self._send_now(cmd.stop())
        elif not self._stale_estop_sent and now - self._stale_stop_s >= ESTOP_AFTER_S:
            self._stale_estop_sent = True
            self._send_now(cmd.e_stop())

    def _on_sip(self, payload: bytes) -> None:
        params, tracker = self.params, self._odometry
        assert params is not None and tracker is not None
        try:
            sip = decode_sip(payload, params)
        except PacketError:
            return  # a SIP variant or a torn packet: the next one follows in 100 ms
        now = self._clock.now()
        raw = tracker.update(sip)
        if self._session_origin is None:
            self._session_origin = raw
        x, y, th = compose(self._pose_offset, relative(self._session_origin, raw))
        self._sonar.update(sip, now)
        self._sip_count += 1
        self._last_sip_s = now
        if self._stale_stop_s is not None:
            self._warn(f"robot on {self.url} heard again after {now - self._stale_stop_s:.1f} s stopped")
            self._stale_stop_s = None
            self._stale_estop_sent = False
        rot_vel = sip.rot_vel_deg_s
        if rot_vel is None:
            rot_vel = math.degrees((sip.right_vel_mm_s - sip.left_vel_mm_s) / 2.0 * params.diff_conv_factor)
        state = RobotState(
            time_s=now,
            sip_count=self._sip_count,
            session=self._link.sessions,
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
        with self._state_lock:
            self._state = state
        self._clock.notify()
        for listener in list(self._state_listeners):
            try:
                listener(state)
            except Exception:  # a listener's bug must not kill the link
                _log.exception("robot state listener %r failed", listener)

    def _lose(self, reason: str) -> None:
        state = self.state
        if state is not None:
            self._pose_offset = state.pose
        self._close_port()
        self._warn(f"robot link lost: {reason}")
        self._set_link(LinkStatus.BACKOFF, reason)

    def _reconnect(self) -> None:
        lost_reason = self._link.reason
        last_error = ""
        for attempt in range(self._max_reconnect_attempts):
            delay = self._backoff_s[min(attempt, len(self._backoff_s) - 1)]
            self._clock.wait_for(lambda: self._closing, delay)
            if self._closing:
                return
            try:
                self._start_session()
                return
            except BodyError as exc:
                last_error = str(exc)
                self._set_link(LinkStatus.BACKOFF, f"{lost_reason}; reconnect {attempt + 1} failed: {exc}")
        self._set_link(
            LinkStatus.FATAL,
            f"{lost_reason}; gave up after {self._max_reconnect_attempts} reconnect attempts "
            f"(last: {last_error})",
        )

    def _heartbeat_loop(self) -> None:
        while not self._closing:
            if self._link.status in (LinkStatus.FATAL, LinkStatus.CLOSED):
                return
            due_s = self._last_sent_s + self._pulse_interval_s
            wait_s = due_s - self._clock.now()
            if not self.connected:
                wait_s = self._pulse_interval_s
            if wait_s > 0:
                self._clock.wait_for(lambda: self._closing, wait_s)
                continue
            if not self.send(cmd.pulse()):
                self._clock.wait_for(lambda: self._closing, self._pulse_interval_s)

    # -- small things
    def _set_link(self, status: LinkStatus, reason: str) -> None:
        self._link = LinkState(status, reason, self._clock.now(), self._link.sessions)
        self._notify_link()

    def _notify_link(self) -> None:
        self._clock.notify()

    def _close_port(self) -> None:
        with self._write_lock:
            port, self._port = self._port, None
        if port is not None:
            self._close_quietly(port)

    @staticmethod
    def _close_quietly(port) -> None:
        try:
            port.close()
        except (serial.SerialException, OSError):
            pass

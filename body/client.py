"""The Pioneer client: one ARCOS connection kept alive, its SIPs turned into state.

Any pyserial URL is a port (``body.port``): a real robot on ``/dev/ttyS0``,
MobileSim on ``socket://localhost:8101``, the fake robot on ``fakepioneer://NAME``.
The connection follows ARIA's ``ArRobot``:

1. the session opening (``body.opening``): CLOSE, then SYNC0, SYNC1, SYNC2, each
   answered by the robot, whose SYNC2 answer names it and so picks its
   ``RobotParams``; then OPEN (the SIPs begin), and ENABLE the motors;
2. a heartbeat thread sends PULSE whenever nothing was sent for 500 ms, because the
   robot's own watchdog halts the drives after ~2 s without a command;
3. a link thread reads the port, turns every SIP into an immutable ``RobotState``
   (``body.robotstate``: the pose (0, 0, 0) at connect and continuous across
   reconnects, velocities, battery, stall, sonar with their times) and calls the
   state listeners; it drops the connection with a readable reason when no SIP
   arrived for ``sip_timeout_s`` (ARIA's 8 s) or the port fails, then reconnects
   with growing back-off (1, 2, 4, 8 s) until a retry limit, after which the link
   is FATAL.

A link can die one way: the robot's SIPs stop while our commands still reach it,
and every PULSE (or handshake SYNC0, the same command 0 to an open robot) feeds
the watchdog of a robot driving on blind. So SIPs older than ``sip_stale_s``
(default 1 s, below the robot's 2 s watchdog) stop it blind (``body.blindstop``:
STOP, E_STOP, then silence until a SIP arrives). Every handshake begins with CLOSE,
so a session the robot still keeps open is ended, not kept alive by the SYNCs.

All waiting goes through the injected clock; both threads are clock participants.
"""

from __future__ import annotations

import atexit
import logging
import threading
from typing import Callable, Mapping, Sequence

import serial

from body.arcos import commands as cmd
from body.arcos.identity import RobotIdentity
from body.arcos.params import RobotParams
from body.arcos.receiver import PacketReceiver
from body.arcos.sip import is_sip
from body.blindstop import BlindStop
from body.errors import BodyError, LinkLostError
from body.handshake import HANDSHAKE_BUDGET_S, HANDSHAKE_TRIES
from body.opening import SessionOpening
from body.port import close_quietly, set_timeout
from body.robotstate import LinkState, LinkStatus, RobotState, SipStates
from body.statefeed import StateFeed
from memory.clock import Clock

_log = logging.getLogger(__name__)

SIP_TIMEOUT_S = 8.0  # [s] ARIA's connection timeout: no SIP for this long = link lost
SIP_STALE_S = 1.0  # [s] no SIP for this long: stop the robot and stop feeding its watchdog
ROBOT_WATCHDOG_S = 2.0  # [s] the firmware halts the drives after this long without a command
PULSE_INTERVAL_S = 0.5  # [s] send PULSE when nothing else was sent for this long
BACKOFF_S = (1.0, 2.0, 4.0, 8.0)  # [s] waits before reconnect attempts 1, 2, 3, 4..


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
        self.sip_timeout_s = float(sip_timeout_s)
        self.sip_stale_s = float(sip_stale_s)
        self._pulse_interval_s = float(pulse_interval_s)
        self._read_timeout_s = float(read_timeout_s)
        self._backoff_s = tuple(backoff_s) or (1.0,)
        self._max_reconnect_attempts = int(max_reconnect_attempts)
        self._stop_at_exit = stop_at_exit
        self._warn = warn or _log.warning
        self._opening = SessionOpening(
            port_url, clock, baud=baud, read_timeout_s=read_timeout_s, reply_timeout_s=reply_timeout_s,
            open_timeout_s=open_timeout_s, tries=handshake_tries, budget_s=handshake_budget_s,
            params_overrides=params_overrides, warn=self._warn,
        )

        self.identity: RobotIdentity | None = None
        self.params: RobotParams | None = None
        self._port = None
        self._write_lock = threading.Lock()
        self._feed = StateFeed()
        self._link = LinkState(LinkStatus.CLOSED, "not connected yet", clock.now(), 0)
        self._closing = False
        self._last_sent_s = clock.now()
        self._last_sip_s = clock.now()
        self._blind = BlindStop()
        self._receiver = PacketReceiver()
        self._states = SipStates()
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
        return self._feed.latest

    @property
    def link(self) -> LinkState:
        return self._link

    @property
    def connected(self) -> bool:
        return self._link.status == LinkStatus.CONNECTED

    @property
    def sips_stale(self) -> bool:
        """True while SIPs are older than ``sip_stale_s``: commands are refused."""
        return self._blind.active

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
        return self._feed.add_listener(listener)

    def send(self, frame: bytes) -> bool:
        """Write one command packet; False (nothing written) while the link is down
        or the SIPs are stale (the robot cannot be seen: only STOP and E_STOP go out)."""
        if self._blind.refuses(frame):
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
        target = self._states.sip_count + count
        return self.wait_for_state(lambda st: st.sip_count >= target, timeout_s)

    # -- one connection session
    def _start_session(self) -> None:
        port, opened = self._opening.open()
        with self._write_lock:
            self._port = port
            self._receiver = opened.receiver
            self.identity, self.params = opened.identity, opened.params
            self._states.begin_session(opened.params)
            self._blind.clear(self._clock.now())
            self._last_sent_s = self._clock.now()
        sessions = self._link.sessions + 1
        self._last_sip_s = self._clock.now()
        self._link = LinkState(
            LinkStatus.CONNECTED, f"connected to {opened.identity.name} on {self.url}", self._clock.now(), sessions
        )
        self._clock.notify()
        for payload in opened.packets:
            if is_sip(payload):
                self._on_sip(payload)
        self.send(cmd.enable(True))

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
            set_timeout(port, self._read_timeout_s)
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
        first = not self._blind.active
        frame = self._blind.due(self._clock.now())
        if first:
            self._warn(
                f"no SIP from the robot on {self.url} for {silent_s:.1f} s: stopping it and "
                "sending nothing more until it is heard again"
            )
        if frame is not None:
            self._send_now(frame)

    def _on_sip(self, payload: bytes) -> None:
        now = self._clock.now()
        state = self._states.state_from(payload, now, self._link.sessions)
        if state is None:
            return  # a SIP variant or a torn packet: the next one follows in 100 ms
        self._last_sip_s = now
        blind_s = self._blind.clear(now)
        if blind_s is not None:
            self._warn(f"robot on {self.url} heard again after {blind_s:.1f} s stopped")
        self._feed.store(state)
        self._clock.notify()
        self._feed.tell_listeners(state)

    def _lose(self, reason: str) -> None:
        state = self.state
        if state is not None:
            self._states.continue_from(state.pose)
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
        self._clock.notify()

    def _close_port(self) -> None:
        with self._write_lock:
            port, self._port = self._port, None
        if port is not None:
            close_quietly(port)

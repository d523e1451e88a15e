"""Opening one ARCOS session on an opened port: the handshake (``body.handshake``),
then OPEN and the first intact SIP.

A lost OPEN leaves the robot waiting for it, and anything else sent then (a PULSE is
a SYNC0) restarts its handshake, so a round without a SIP is repeated whole, up to
``OPEN_ROUNDS`` times. While bytes do arrive but no intact SIP among them, the line
is noisy rather than the OPEN lost, and the wait is extended.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Callable, Mapping

import serial

from body.arcos import commands as cmd
from body.arcos.identity import RobotIdentity
from body.arcos.params import RobotParams, params_for
from body.arcos.receiver import PacketReceiver
from body.arcos.sip import decode_sip, is_sip
from body.errors import BodyError, HandshakeError, PacketError, PortError
from body.handshake import HANDSHAKE_BUDGET_S, HANDSHAKE_TRIES, Handshake
from body.port import close_quietly, open_port, set_timeout
from memory.clock import Clock

OPEN_ROUNDS = 5  # handshake + OPEN rounds before a robot that never sends SIPs is given up
OPEN_WINDOWS = 3  # open_timeout_s windows to wait for an intact SIP while bytes do arrive


@dataclass(frozen=True)
class OpenedSession:
    """A session whose SIPs flow: who answered, its parameters, the receiver in the
    middle of the stream, and the packets read so far (the first SIP first)."""

    identity: RobotIdentity
    params: RobotParams
    receiver: PacketReceiver
    packets: tuple[bytes, ...]


class SessionOpening:
    """Handshake, OPEN and the first SIP on a port; ``run()`` returns the
    ``OpenedSession`` or raises a one-line ``HandshakeError``. It is also the
    handshake's ``PacketLink``: raw writes and packet reads with a read-ahead backlog."""

    def __init__(
        self,
        url: str,
        clock: Clock,
        *,
        baud: int,
        read_timeout_s: float,
        reply_timeout_s: float,
        open_timeout_s: float,
        tries: int = HANDSHAKE_TRIES,
        budget_s: float = HANDSHAKE_BUDGET_S,
        params_overrides: Mapping[str, object] | None = None,
        warn: Callable[[str], None] | None = None,
    ) -> None:
        self.url = url
        self._clock = clock
        self._baud = baud
        self._handshake = partial(
            Handshake, url, clock, self, baud=baud, reply_timeout_s=reply_timeout_s, tries=tries, budget_s=budget_s
        )
        self._read_timeout_s = float(read_timeout_s)
        self._open_timeout_s = float(open_timeout_s)
        self._overrides = dict(params_overrides or {})
        self._warn = warn
        self._backlog: list[bytes] = []  # packets read ahead of the one asked for

    def open(self) -> tuple[object, OpenedSession]:
        """Open the port and run the opening on it: (the port, the session). A
        failed opening closes the port again and raises a one-line ``PortError``
        or ``HandshakeError``."""
        port = open_port(self.url, self._baud, self._read_timeout_s)
        try:
            return port, self.run(port)
        except (serial.SerialException, OSError) as exc:
            close_quietly(port)
            raise PortError(f"port {self.url} failed during the handshake: {exc}") from None
        except BodyError:
            close_quietly(port)
            raise

    def run(self, port) -> OpenedSession:
        self._backlog = []
        for _round in range(OPEN_ROUNDS):
            identity = self._handshake().run(port)
            params = params_for(identity.robot_class, identity.subclass, self._overrides, warn=self._warn)
            receiver = PacketReceiver()
            first = self._open_servers(port, receiver, params)
            if first is not None:
                later, self._backlog = self._backlog, []
                return OpenedSession(identity, params, receiver, (first, *later))
        raise HandshakeError(
            f"robot {identity.name} on {self.url} answered the handshake but sent no SIP within "
            f"{self._open_timeout_s:.1f} s of OPEN, {OPEN_ROUNDS} times: power-cycle the robot"
        )

    def _open_servers(self, port, receiver: PacketReceiver, params: RobotParams) -> bytes | None:
        """OPEN, then wait for the first SIP; its payload, or None if none came."""
        self.write_raw(port, cmd.open_())
        deadline = self._clock.now() + self._open_timeout_s
        heard, windows = 0, 1
        while True:
            if self._clock.now() >= deadline:
                if not heard or windows >= OPEN_WINDOWS:
                    return None
                # Bytes arrive but no intact SIP yet: a noisy line, not a lost OPEN.
                heard, windows = 0, windows + 1
                deadline += self._open_timeout_s
            payload, got = self.read_packet(port, receiver, deadline - self._clock.now())
            heard += got
            if payload is not None and is_sip(payload):
                try:
                    decode_sip(payload, params)
                except PacketError:
                    continue
                return payload

    # -- the handshake's PacketLink
    def write_raw(self, port, frame: bytes) -> None:
        port.write(frame)

    def read_packet(self, port, receiver: PacketReceiver, timeout_s: float) -> tuple[bytes | None, int]:
        """The next packet within ``timeout_s`` [s], and how many raw bytes arrived.
        Packets that arrived together with it wait in the backlog."""
        deadline = self._clock.now() + timeout_s
        got = 0
        while not self._backlog:
            remaining = deadline - self._clock.now()
            if remaining <= 0:
                return None, got
            set_timeout(port, min(self._read_timeout_s, remaining))
            data = port.read(max(1, port.in_waiting))
            got += len(data)
            self._backlog += receiver.data_received(data) if data else receiver.flush()
        return self._backlog.pop(0), got

    def forget_backlog(self) -> None:
        self._backlog.clear()

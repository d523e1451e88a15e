"""The ARCOS connection handshake: SYNC0, SYNC1, SYNC2 over an opened port.

The robot echoes SYNC0 and SYNC1 and answers SYNC2 with its name, class and
subclass. A lost or garbled packet in either direction leaves the two sides out of
step; SYNC0 puts the firmware back at the start from any state but OPEN, so every
failed round starts again from SYNC0, as ARIA's ``ArRobot::asyncConnectHandler``.

Before the first SYNC0 the handshake sends CLOSE: to a robot whose session is still
open (ours before the link broke, or another client's) a SYNC0 is command 0, a
PULSE, which feeds its watchdog and lets it drive on. A robot that still streams
SIPs is sent CLOSE once more and given time to fall quiet.

Noise: a round survives only if all six packets do (the SYNC2 reply alone is about
30 bytes), so at 2% dropped + 2% corrupted bytes most rounds fail. While the line
shows the protocol through the noise (packets, or frames failing their checksum) the
handshake keeps trying for ``budget_s``; rounds that heard nothing at all back off
(the robot may be booting), and a silent or babbling port gives up after ``tries``
rounds. The error then names what was heard: nothing, garbage (the baud rate), or
the protocol through noise (the cable).
"""

from __future__ import annotations

from typing import Protocol

from body.arcos import commands as cmd
from body.arcos.receiver import PacketReceiver
from body.arcos.identity import SYNC2_REPLY, RobotIdentity, decode_sync2_reply
from body.arcos.sip import is_sip
from body.errors import HandshakeError, PacketError
from memory.clock import Clock

HANDSHAKE_TRIES = 8  # rounds a port that shows no ARCOS packet gets
HANDSHAKE_BUDGET_S = 40.0  # [s] how long a noisy line that shows the protocol gets
QUIET_BACKOFF_S = (0.1, 0.2, 0.4)  # [s] waits after rounds that heard nothing, the last repeated


class PacketLink(Protocol):
    """What the handshake needs of the session opening: raw writes and packet reads."""

    def write_raw(self, port, frame: bytes) -> None: ...

    def read_packet(self, port, receiver: PacketReceiver, timeout_s: float) -> tuple[bytes | None, int]: ...

    def forget_backlog(self) -> None: ...


class Handshake:
    """One handshake on one port; ``run()`` returns the robot's identity or raises a
    one-line ``HandshakeError`` saying what was heard and what to check."""

    def __init__(
        self,
        url: str,
        clock: Clock,
        link: PacketLink,
        *,
        baud: int,
        reply_timeout_s: float,
        tries: int = HANDSHAKE_TRIES,
        budget_s: float = HANDSHAKE_BUDGET_S,
    ) -> None:
        self.url = url
        self._clock = clock
        self._link = link
        self._baud = baud
        self._reply_timeout_s = float(reply_timeout_s)
        self._tries = int(tries)
        self._budget_s = float(budget_s)
        self.rounds = 0  # rounds begun (one SYNC0 each)
        self._raw_bytes = 0
        self._seen: list[str] = []  # packet types heard, for the error message
        self._bad_frames = 0  # frames that failed their checksum or count
        self._garbage_bytes = 0  # bytes between packets that framed nothing
        self._frames = 0
        self._closed_running = False

    def run(self, port) -> RobotIdentity:
        link = self._link
        receiver = PacketReceiver()
        link.forget_backlog()
        link.write_raw(port, cmd.close())
        started_s = self._clock.now()
        quiet_rounds = 0
        while True:
            self.rounds += 1
            bytes_before = self._raw_bytes
            identity, receiver = self._round(port, receiver)
            if identity is not None:
                return identity
            self._count(receiver)
            receiver = PacketReceiver()
            if self._raw_bytes == bytes_before:
                quiet_rounds += 1
            else:
                quiet_rounds = 0
            protocol_heard = bool(self._seen) or self._bad_frames > 0 or self._closed_running
            if self.rounds >= self._tries and not protocol_heard:
                break
            if self._clock.now() - started_s >= self._budget_s or quiet_rounds >= self._tries:
                break
            if quiet_rounds:
                self._clock.sleep(QUIET_BACKOFF_S[min(quiet_rounds, len(QUIET_BACKOFF_S)) - 1])
        raise HandshakeError(self._failure(self._clock.now() - started_s))

    def _round(self, port, receiver: PacketReceiver) -> tuple[RobotIdentity | None, PacketReceiver]:
        """SYNC0 and onwards until a reply is missing; the identity on success."""
        link = self._link
        link.write_raw(port, cmd.sync(cmd.SYNC0))
        step = 0
        while True:
            payload, got = link.read_packet(port, receiver, self._reply_timeout_s)
            self._raw_bytes += got
            if payload is None:
                return None, receiver
            if is_sip(payload):
                if not self._closed_running:
                    # An earlier session still runs: end it, let the robot fall
                    # quiet, forget what it sent meanwhile.
                    link.write_raw(port, cmd.close())
                    self._closed_running = True
                    self._clock.sleep(self._reply_timeout_s)
                    port.reset_input_buffer()
                    self._count(receiver)
                    receiver = PacketReceiver()
                    link.forget_backlog()
                return None, receiver
            self._seen.append(f"0x{payload[0]:02X}")
            if step == 0 and payload == bytes((cmd.SYNC0,)):
                link.write_raw(port, cmd.sync(cmd.SYNC1))
                step = 1
            elif step == 1 and payload == bytes((cmd.SYNC1,)):
                link.write_raw(port, cmd.sync(cmd.SYNC2))
                step = 2
            elif step == 2 and payload[:1] == bytes((SYNC2_REPLY,)):
                try:
                    return decode_sync2_reply(payload), receiver
                except PacketError as exc:
                    self._count(receiver)
                    if not (self._bad_frames or self._garbage_bytes):  # a clean line: the port means it
                        raise HandshakeError(f"robot on {self.url} sent a garbled SYNC2 reply: {exc}") from None
                    return None, receiver  # noise that slipped past the checksum: try again

    def _count(self, receiver: PacketReceiver) -> None:
        self._bad_frames += receiver.bad_checksums + receiver.bad_counts
        self._frames += receiver.packets_received + receiver.bad_checksums + receiver.bad_counts
        self._garbage_bytes += receiver.garbage_bytes
        receiver.bad_checksums = receiver.bad_counts = receiver.packets_received = receiver.garbage_bytes = 0

    def _failure(self, elapsed_s: float) -> str:
        tries = f"{self.rounds} tries"
        if self._raw_bytes == 0:
            return (
                f"nothing answered the ARCOS handshake on {self.url} after {tries}: "
                "is the robot switched on and this its port?"
            )
        if not self._seen and not self._closed_running and not self._bad_frames:
            return (
                f"{self.url} answered the handshake with {self._raw_bytes} bytes of garbage, no ARCOS packet: "
                f"check the baud rate ({self._baud} for a Pioneer 2) and that this port is the robot's"
            )
        got = ", ".join(self._seen[-6:]) or "only SIPs"
        if self._bad_frames:
            return (
                f"robot on {self.url} answers but never completed SYNC0/SYNC1/SYNC2 in {tries} over "
                f"{elapsed_s:.0f} s: {self._bad_frames} of {self._frames} packets from it failed their "
                f"checksum (got {got}), so the line is noisy: check the cable, its plugs and length, "
                "and keep it away from the motors' power leads"
            )
        return (
            f"robot on {self.url} never completed SYNC0/SYNC1/SYNC2 in {tries} (got {got}): "
            "power-cycle the robot and try again"
        )

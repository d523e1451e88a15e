"""Cut a raw byte stream from the robot into intact ARCOS packet payloads.

A serial line delivers bytes in arbitrary chunks, starts mid-packet, and now and then
garbles a byte. ``PacketReceiver`` is the explicit state machine of ARIA's
``ArRobotPacketReceiver`` (STATE_SYNC1 -> STATE_SYNC2 -> STATE_ACQUIRE_DATA, here with
the count byte as its own state), fed whatever bytes arrived. It differs from ARIA in
one deliberate way: when a candidate frame fails (bad second sync byte, impossible
count, wrong checksum) it does not throw the candidate's bytes away but rescans them
from the byte after the false 0xFA. A garbage 0xFA 0xFB followed by a large count
would otherwise swallow the real packets behind it. Until the claimed count of bytes
has arrived those packets wait; ``flush()`` releases them when the line goes quiet
(ARIA gives up on a partial packet after 100 ms without data).

On the checksum check itself: the Player/ROS p2os driver compares with
``chksum == packet[size-2] << 8 | packet[size-1]``, which C parses as
``(chksum == packet[size-2] << 8) | packet[size-1]``, so any packet whose last byte is
non-zero passes. The correct check, used here, compares the whole 16-bit value:
``checksum(payload) == (frame[-2] << 8) | frame[-1]``.
"""

from __future__ import annotations

from enum import Enum
from typing import Callable

from body.arcos.packet import HEADER1, HEADER2, MAX_PAYLOAD_BYTES, MIN_COUNT, checksum


class ReceiverState(Enum):
    """What the receiver expects next (ARIA's ``STATE_*`` names)."""

    SYNC1 = "waiting for the first header byte 0xFA"
    SYNC2 = "waiting for the second header byte 0xFB"
    ACQUIRE_COUNT = "waiting for the count byte"
    ACQUIRE_DATA = "collecting payload and checksum"


class PacketReceiver:
    """Byte stream in, intact payloads (type/command byte first) out; never raises on
    any input. Counters say how healthy the line is."""

    def __init__(
        self,
        on_packet: Callable[[bytes], None] | None = None,
        max_payload: int = MAX_PAYLOAD_BYTES,
    ) -> None:
        self.state = ReceiverState.SYNC1
        self._on_packet = on_packet
        self._max_count = max_payload + 2
        self._frame = bytearray()  # the bytes of the candidate frame so far
        self._count = 0  # count byte of the candidate frame
        self.packets_received = 0
        self.bad_checksums = 0  # candidate frames dropped for a wrong checksum
        self.bad_counts = 0  # candidate frames dropped for an impossible count byte
        self.garbage_bytes = 0  # bytes that belonged to no delivered packet

    def data_received(self, data: bytes) -> list[bytes]:
        """Feed the bytes that just arrived; return the payloads they completed, in
        order (``on_packet``, if given, is also called with each)."""
        return self._run(bytes(data), at_end=False)

    def flush(self) -> list[bytes]:
        """The line went quiet: give up on a partial frame and rescan its bytes, so a
        real packet caught behind a false header is not held back forever."""
        return self._run(b"", at_end=True)

    @property
    def pending_bytes(self) -> int:
        """Bytes held for a frame that is not complete yet."""
        return len(self._frame)

    def _run(self, data: bytes, at_end: bool) -> list[bytes]:
        buf = bytes(self._frame) + data
        start = 0  # index in buf where the candidate frame begins
        pos = len(self._frame)  # next byte of buf to examine
        found: list[bytes] = []
        state = self.state
        count = self._count

        while True:
            if state is ReceiverState.SYNC1:
                if pos >= len(buf):
                    break
                header_at = buf.find(HEADER1, pos)
                if header_at < 0:
                    self.garbage_bytes += len(buf) - pos
                    pos = len(buf)
                    break
                self.garbage_bytes += header_at - pos
                start, pos = header_at, header_at + 1
                state = ReceiverState.SYNC2
                continue

            frame_end = start + 3 + count if state is ReceiverState.ACQUIRE_DATA else pos + 1
            if frame_end > len(buf):
                if not at_end:
                    break  # mid-frame: wait for more bytes
                failed = True
            elif state is ReceiverState.SYNC2:
                failed = buf[pos] != HEADER2
                pos += 1
                state = ReceiverState.ACQUIRE_COUNT
            elif state is ReceiverState.ACQUIRE_COUNT:
                count = buf[pos]
                failed = not MIN_COUNT <= count <= self._max_count
                self.bad_counts += failed
                pos += 1
                state = ReceiverState.ACQUIRE_DATA
            else:
                payload = buf[start + 3 : frame_end - 2]
                failed = checksum(payload) != (buf[frame_end - 2] << 8) | buf[frame_end - 1]
                self.bad_checksums += failed
                if not failed:
                    found.append(payload)
                    self.packets_received += 1
                    pos = frame_end
                    state = ReceiverState.SYNC1
            if failed:
                # Rescan from the byte after the false 0xFA.
                self.garbage_bytes += 1
                pos = start + 1
                state = ReceiverState.SYNC1

        self.state = state
        self._count = count
        self._frame = bytearray(buf[start:]) if state is not ReceiverState.SYNC1 else bytearray()
        if self._on_packet is not None:
            for payload in found:
                self._on_packet(payload)
        return found

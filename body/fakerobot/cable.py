"""The robot's end of the fake serial cable: the bytes waiting for the client, and
the cable's state (pulled, hung up), which the URL handler's port reads; and the
noise a bad line or another device puts on it."""

from __future__ import annotations

import random
from typing import TYPE_CHECKING

import serial

if TYPE_CHECKING:
    from body.fakerobot.firmware import FakePioneer


def garble(data: bytes, drop: float, corrupt: float, rng: random.Random) -> bytes:
    """``data`` as a noisy line delivers it: each byte lost with probability
    ``drop``, else one of its bits flipped with probability ``corrupt``."""
    if not (drop or corrupt):
        return data
    out = bytearray()
    for byte in data:
        if drop and rng.random() < drop:
            continue
        if corrupt and rng.random() < corrupt:
            byte ^= 1 << rng.randrange(8)
        out.append(byte)
    return bytes(out)


def babble(rng: random.Random) -> bytes:
    """Another device on the port (or the robot at another baud rate): 24 bytes
    of noise that never contain the header byte 0xFA, so they never frame a packet."""
    return bytes(rng.choice(range(0xFA)) for _ in range(24))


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

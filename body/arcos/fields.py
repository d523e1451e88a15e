"""Little-endian payload fields, read and written the way every ARCOS packet the
robot sends lays them out (SIPs, the SYNC2 reply, CONFIG)."""

from __future__ import annotations

from body.errors import PacketError


class PayloadReader:
    """Reads little-endian fields off a payload, naming the packet when it runs short."""

    def __init__(self, payload: bytes, what: str) -> None:
        self._data = bytes(payload)
        self._pos = 0
        self._what = what

    @property
    def remaining(self) -> int:
        return len(self._data) - self._pos

    def _take(self, n: int, field: str) -> bytes:
        if self.remaining < n:
            raise PacketError(
                f"{self._what} of {len(self._data)} bytes ends inside field {field!r} "
                f"[{self._data[:12].hex(' ')}{' ..' if len(self._data) > 12 else ''}]"
            )
        chunk = self._data[self._pos : self._pos + n]
        self._pos += n
        return chunk

    def u8(self, field: str) -> int:
        return self._take(1, field)[0]

    def u16(self, field: str) -> int:
        return int.from_bytes(self._take(2, field), "little")

    def i16(self, field: str) -> int:
        return int.from_bytes(self._take(2, field), "little", signed=True)

    def cstring(self, field: str) -> str:
        end = self._data.find(b"\x00", self._pos)
        if end < 0:
            raise PacketError(f"{self._what}: field {field!r} has no NUL terminator")
        text = self._data[self._pos : end].decode("latin-1")
        self._pos = end + 1
        return text

    def rest(self) -> bytes:
        return self._take(self.remaining, "rest")


def fit_field(value: float, low: int, high: int, field: str) -> int:
    rounded = round(value)
    if not low <= rounded <= high:
        raise PacketError(f"ARCOS SIP: {field} = {value} does not fit {low}..{high}")
    return rounded

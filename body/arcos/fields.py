"""Little-endian payload fields, read and written the way every ARCOS packet the
robot sends lays them out (SIPs, the SYNC2 reply, CONFIG)."""

from __future__ import annotations

import struct
from itertools import accumulate

from body.errors import PacketError


class Layout:
    """Consecutive fixed-size fields, e.g. ``Layout(("x", "H"), ("th", "h"))``, read in
    one call of a precompiled ``struct.Struct`` instead of one call per field (a SIP
    arrives ten times a second), yet still named field by field for the error when a
    payload ends inside them."""

    def __init__(self, *fields: tuple[str, str]) -> None:
        self.names = tuple(name for name, _ in fields)
        self._struct = struct.Struct("<" + "".join(code for _, code in fields))
        self.size = self._struct.size
        self._ends = tuple(accumulate(struct.calcsize("<" + code) for _, code in fields))
        self.pack = self._struct.pack
        self.unpack_from = self._struct.unpack_from

    def field_at(self, offset: int) -> str:
        """The name of the field that byte ``offset`` belongs to."""
        return next(name for name, end in zip(self.names, self._ends) if offset < end)


class PayloadReader:
    """Reads little-endian fields off a payload, naming the packet when it runs short."""

    def __init__(self, payload: bytes, what: str) -> None:
        self._data = bytes(payload)
        self._pos = 0
        self._what = what

    @property
    def remaining(self) -> int:
        return len(self._data) - self._pos

    def _ends_inside(self, field: str) -> PacketError:
        return PacketError(
            f"{self._what} of {len(self._data)} bytes ends inside field {field!r} "
            f"[{self._data[:12].hex(' ')}{' ..' if len(self._data) > 12 else ''}]"
        )

    def _take(self, n: int, field: str) -> bytes:
        if self.remaining < n:
            raise self._ends_inside(field)
        chunk = self._data[self._pos : self._pos + n]
        self._pos += n
        return chunk

    def u8(self, field: str) -> int:
        return self._take(1, field)[0]

    def u16(self, field: str) -> int:
        return int.from_bytes(self._take(2, field), "little")

    def i16(self, field: str) -> int:
        return int.from_bytes(self._take(2, field), "little", signed=True)

    def fields(self, layout: Layout) -> tuple:
        """The values of ``layout``'s fields, in order."""
        pos = self._pos
        if len(self._data) - pos < layout.size:
            raise self._ends_inside(layout.field_at(len(self._data) - pos))
        self._pos = pos + layout.size
        return layout.unpack_from(self._data, pos)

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

"""ARCOS / P2OS packet framing and command arguments, byte-exact with the firmware.

Every packet, in both directions, is framed the same way (ARIA ``ArRobotPacket``)::

    0xFA 0xFB  count  payload[count - 2]  checksum_hi checksum_lo

``count`` is the number of bytes that follow it: the payload plus the two checksum
bytes. The payload's first byte is the command number (client -> robot) or the packet
type (robot -> client, e.g. 0x32 for a SIP). The checksum is the 16-bit sum of the
payload read as big-endian byte pairs, an odd last byte XORed in, and it is sent high
byte first. The Pioneer manual and ARIA's receiver cap a packet at 200 bytes of payload.

A client command carries at most one argument, introduced by a type byte:

* ``ARGINT`` (0x3B): a non-negative integer, two bytes little-endian;
* ``ARGNINT`` (0x1B): a negative integer, its absolute value two bytes little-endian;
* ``ARGSTR`` (0x2B): a length byte then that many bytes. ARIA's ``comStr`` adds the
  C string's NUL terminator after them (not counted in the length), ``comStrN`` does
  not; the firmware reads only ``length`` bytes, so both forms are accepted.

Note the two different byte orders: integer arguments are little-endian, the checksum
is big-endian.
"""

from __future__ import annotations

from body.errors import PacketError

HEADER1 = 0xFA  # first sync byte of every packet
HEADER2 = 0xFB  # second sync byte of every packet
HEADER = bytes((HEADER1, HEADER2))

MAX_PAYLOAD_BYTES = 200  # the protocol's cap on command/type byte + data
MIN_COUNT = 3  # one payload byte (the command or type) + two checksum bytes
MAX_COUNT = MAX_PAYLOAD_BYTES + 2

ARGINT = 0x3B  # positive integer argument follows
ARGNINT = 0x1B  # negative integer argument follows, sent as its absolute value
ARGSTR = 0x2B  # length-prefixed string argument follows

INT16_MIN = -32768
INT16_MAX = 32767
# ``comStr`` frames a string as command, ARGSTR, length, bytes, NUL: four bytes of
# overhead inside the 200-byte payload.
MAX_STRING_BYTES = MAX_PAYLOAD_BYTES - 4

CommandArgument = int | bytes | None


def checksum(payload: bytes) -> int:
    """The ARCOS 16-bit checksum of ``payload`` (ARIA ``ArRobotPacket::calcCheckSum``).

    ARIA adds the pairs one by one, modulo 2**16; that is the sum of all high bytes
    times 256 plus the sum of all low bytes, modulo 2**16, summed here without a
    Python loop (every packet, both ways, is checked)."""
    pairs_end = len(payload) - len(payload) % 2
    total = ((sum(payload[0:pairs_end:2]) << 8) + sum(payload[1:pairs_end:2])) & 0xFFFF
    if len(payload) % 2:
        total ^= payload[-1]
    return total


def encode_packet(payload: bytes) -> bytes:
    """Frame ``payload`` (command or type byte first) as a complete packet."""
    if not payload:
        raise PacketError("ARCOS packet: empty payload; a packet needs at least its command byte")
    if len(payload) > MAX_PAYLOAD_BYTES:
        raise PacketError(
            f"ARCOS packet: payload of {len(payload)} bytes exceeds the "
            f"{MAX_PAYLOAD_BYTES}-byte protocol limit"
        )
    total = checksum(payload)
    return HEADER + bytes((len(payload) + 2,)) + bytes(payload) + bytes((total >> 8, total & 0xFF))


def decode_packet(frame: bytes) -> bytes:
    """Check one complete frame (header to checksum) and return its payload."""
    frame = bytes(frame)
    shown = frame[:8].hex(" ") + (" .." if len(frame) > 8 else "")
    if len(frame) < MIN_COUNT + 3:
        raise PacketError(f"ARCOS frame [{shown}]: {len(frame)} bytes is too short for a packet")
    if frame[:2] != HEADER:
        raise PacketError(f"ARCOS frame [{shown}]: does not start with the header FA FB")
    count = frame[2]
    if not MIN_COUNT <= count <= MAX_COUNT:
        raise PacketError(f"ARCOS frame [{shown}]: count byte {count} outside {MIN_COUNT}..{MAX_COUNT}")
    if count != len(frame) - 3:
        raise PacketError(
            f"ARCOS frame [{shown}]: count byte says {count} bytes follow, the frame has {len(frame) - 3}"
        )
    payload = frame[3:-2]
    sent = (frame[-2] << 8) | frame[-1]
    computed = checksum(payload)
    if sent != computed:
        raise PacketError(
            f"ARCOS frame [{shown}]: checksum 0x{sent:04X} sent, 0x{computed:04X} computed"
        )
    return payload


def _command_byte(cmd: int) -> int:
    if not 0 <= cmd <= 0xFF:
        raise PacketError(f"ARCOS command number {cmd} is not a byte (0..255)")
    return cmd


def command(cmd: int) -> bytes:
    """A command without argument (ARIA ``com``), e.g. PULSE = FA FB 03 00 00 00."""
    return encode_packet(bytes((_command_byte(cmd),)))


def command_int(cmd: int, value: int) -> bytes:
    """A command with a signed 16-bit argument (ARIA ``comInt``)."""
    if not INT16_MIN <= value <= INT16_MAX:
        raise PacketError(
            f"ARCOS command {cmd}: argument {value} does not fit a signed 16-bit integer"
        )
    arg_type = ARGINT if value >= 0 else ARGNINT
    magnitude = abs(value)
    return encode_packet(bytes((_command_byte(cmd), arg_type, magnitude & 0xFF, magnitude >> 8)))


def command_bytes(cmd: int, data: bytes) -> bytes:
    """A command with a length-prefixed byte-string argument and no terminator
    (ARIA ``comStrN``): for binary arguments such as SAY's tone pairs."""
    data = bytes(data)
    if len(data) > MAX_STRING_BYTES:
        raise PacketError(
            f"ARCOS command {cmd}: string argument of {len(data)} bytes exceeds {MAX_STRING_BYTES}"
        )
    return encode_packet(bytes((_command_byte(cmd), ARGSTR, len(data))) + data)


def command_str(cmd: int, text: str) -> bytes:
    """A command with a text argument, framed as ARIA ``comStr`` does: ARGSTR, the
    length, the characters, then a NUL terminator not counted in the length."""
    try:
        data = text.encode("latin-1")
    except UnicodeEncodeError:
        raise PacketError(f"ARCOS command {cmd}: text {text!r} has characters outside Latin-1") from None
    if b"\x00" in data:
        raise PacketError(f"ARCOS command {cmd}: text {text!r} contains a NUL character")
    if len(data) > MAX_STRING_BYTES:
        raise PacketError(
            f"ARCOS command {cmd}: text of {len(data)} characters exceeds {MAX_STRING_BYTES}"
        )
    return encode_packet(bytes((_command_byte(cmd), ARGSTR, len(data))) + data + b"\x00")


def parse_command(payload: bytes) -> tuple[int, CommandArgument]:
    """Split a client command's payload into (command number, argument), as the
    robot's firmware reads it. The argument is None, an int (from ARGINT/ARGNINT,
    ``-magnitude`` for ARGNINT) or the string argument's bytes."""
    payload = bytes(payload)
    if not payload:
        raise PacketError("ARCOS command: empty payload, no command byte")
    cmd = payload[0]
    if len(payload) == 1:
        return cmd, None
    arg_type, rest = payload[1], payload[2:]
    if arg_type in (ARGINT, ARGNINT):
        if len(rest) != 2:
            raise PacketError(
                f"ARCOS command {cmd}: integer argument needs 2 bytes, got {len(rest)} [{payload.hex(' ')}]"
            )
        magnitude = rest[0] | (rest[1] << 8)
        return cmd, magnitude if arg_type == ARGINT else -magnitude
    if arg_type == ARGSTR:
        if not rest:
            raise PacketError(f"ARCOS command {cmd}: string argument without its length byte")
        length, data = rest[0], rest[1:]
        if len(data) < length:
            raise PacketError(
                f"ARCOS command {cmd}: string argument says {length} bytes, carries {len(data)}"
            )
        trailing = data[length:]
        if trailing not in (b"", b"\x00"):
            raise PacketError(
                f"ARCOS command {cmd}: {len(trailing)} unexpected bytes after the string argument"
            )
        return cmd, data[:length]
    raise PacketError(
        f"ARCOS command {cmd}: unknown argument type byte 0x{arg_type:02X} "
        f"(expected 0x{ARGINT:02X}, 0x{ARGNINT:02X} or 0x{ARGSTR:02X})"
    )

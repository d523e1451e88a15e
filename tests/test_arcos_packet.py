"""ARCOS framing, argument encoding and the typed command encoders.

Byte vectors are worked out by hand from the packet layout of ARIA's ArRobotPacket
(FA FB, count = payload + 2, payload, checksum = 16-bit sum of big-endian byte pairs,
odd last byte XORed in, sent high byte first) and ArRobotPacketSender (comInt:
ARGINT 0x3B / ARGNINT 0x1B + magnitude little-endian; comStr: ARGSTR 0x2B, length,
characters, NUL; comStrN: ARGSTR, length, bytes).
"""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from body.arcos import commands
from body.arcos.packet import (
    ARGINT,
    ARGNINT,
    ARGSTR,
    MAX_PAYLOAD_BYTES,
    MAX_STRING_BYTES,
    checksum,
    command,
    command_bytes,
    command_int,
    command_str,
    decode_packet,
    encode_packet,
    parse_command,
)
from body.errors import BodyError, PacketError


def hexbytes(text: str) -> bytes:
    return bytes.fromhex(text)


@pytest.mark.parametrize(
    "packet, expected",
    [
        # SYNC0 = FA FB 03 00 00 00: the example in the Pioneer manual and ARIA.
        (commands.sync(0), "fa fb 03 00 00 00"),
        # One odd byte: checksum = 0x0000 ^ 0x01.
        (commands.sync(1), "fa fb 03 01 00 01"),
        (commands.sync(2), "fa fb 03 02 00 02"),
        # PULSE shares command number 0 with SYNC0.
        (commands.pulse(), "fa fb 03 00 00 00"),
        (commands.open_(), "fa fb 03 01 00 01"),
        (commands.close(), "fa fb 03 02 00 02"),
        # STOP 29 = 0x1D, E_STOP 55 = 0x37, SETO 7.
        (commands.stop(), "fa fb 03 1d 00 1d"),
        (commands.e_stop(), "fa fb 03 37 00 37"),
        (commands.set_odometry_origin(), "fa fb 03 07 00 07"),
        # ENABLE 1: payload 04 3B 01 00; 0x043B + 0x0100 = 0x053B.
        (commands.enable(True), "fa fb 06 04 3b 01 00 05 3b"),
        (commands.enable(False), "fa fb 06 04 3b 00 00 04 3b"),
        # SONAR 0: payload 1C 3B 00 00.
        (commands.sonar(False), "fa fb 06 1c 3b 00 00 1c 3b"),
        # MOVE -500: ARGNINT with |-500| = 0x01F4 little-endian; 0x081B + 0xF401 = 0xFC1C.
        (commands.move(-500), "fa fb 06 08 1b f4 01 fc 1c"),
        # VEL 300 = 0x012C: 0x0B3B + 0x2C01 = 0x373C.
        (commands.vel(300), "fa fb 06 0b 3b 2c 01 37 3c"),
        # RVEL -10 = ARGNINT 0A 00: 0x151B + 0x0A00 = 0x1F1B.
        (commands.rvel(-10), "fa fb 06 15 1b 0a 00 1f 1b"),
        # HEAD -90 is sent as 270 = 0x010E: 0x0C3B + 0x0E01 = 0x1A3C.
        (commands.head(-90), "fa fb 06 0c 3b 0e 01 1a 3c"),
        # CONFIG as ARIA requests it: comInt(CONFIG, 1).
        (commands.config(), "fa fb 06 12 3b 01 00 13 3b"),
        # VEL2 left +100, right -60 mm/s at 20 mm/s units: bytes 05 FD -> 0x05FD positive.
        (commands.vel2(100, -60), "fa fb 06 20 3b fd 05 1d 40"),
        # SAY one tone (100 ms = 5 x 20 ms, tone 60) via comStrN: 0F 2B 02 05 3C;
        # 0x0F2B + 0x0205 = 0x1130, ^ 0x3C = 0x110C.
        (commands.say([(100, 60)]), "fa fb 07 0f 2b 02 05 3c 11 0c"),
        # comStr form with NUL: 0F 2B 02 68 69 00; 0x0F2B + 0x0268 + 0x6900 = 0x7A93.
        (command_str(commands.SAY, "hi"), "fa fb 08 0f 2b 02 68 69 00 7a 93"),
    ],
)
def test_encoded_commands_match_hand_worked_vectors(packet: bytes, expected: str) -> None:
    assert packet == hexbytes(expected)


def test_checksum_xors_an_odd_last_byte_and_wraps_at_16_bits() -> None:
    assert checksum(b"\x01\x02\x03") == 0x0102 ^ 0x03
    assert checksum(b"\xff\xff\x00\x02") == 0x0001
    assert checksum(b"") == 0


def test_minimum_int16_is_sent_as_argnint_magnitude_0x8000() -> None:
    payload = decode_packet(command_int(commands.MOVE, -32768))
    assert payload == bytes((commands.MOVE, ARGNINT, 0x00, 0x80))
    assert parse_command(payload) == (commands.MOVE, -32768)


@pytest.mark.parametrize("value", [32768, -32769, 10**6])
def test_command_int_refuses_values_outside_int16(value: int) -> None:
    with pytest.raises(PacketError):
        command_int(commands.VEL, value)


def test_payload_limit_is_200_bytes() -> None:
    frame = encode_packet(bytes(MAX_PAYLOAD_BYTES))
    assert frame[2] == MAX_PAYLOAD_BYTES + 2
    assert decode_packet(frame) == bytes(MAX_PAYLOAD_BYTES)
    with pytest.raises(PacketError):
        encode_packet(bytes(MAX_PAYLOAD_BYTES + 1))
    with pytest.raises(PacketError):
        encode_packet(b"")


@pytest.mark.parametrize(
    "frame",
    [
        "fa fb 03 00 00",  # too short
        "fb fa 03 00 00 00",  # header swapped
        "fa fb 02 00 00 00",  # count below 3
        "fa fb 04 00 00 00",  # count disagrees with the length
        "fa fb 03 00 00 01",  # checksum wrong
        "fa fb 06 04 3b 01 00 3b 05",  # checksum bytes swapped
    ],
)
def test_decode_packet_rejects_malformed_frames_with_one_line(frame: str) -> None:
    with pytest.raises(PacketError) as caught:
        decode_packet(hexbytes(frame))
    assert "\n" not in str(caught.value)
    assert isinstance(caught.value, BodyError)


@given(cmd=st.integers(0, 255), value=st.integers(-32768, 32767))
def test_integer_commands_round_trip_through_the_server_parser(cmd: int, value: int) -> None:
    assert parse_command(decode_packet(command_int(cmd, value))) == (cmd, value)


@given(cmd=st.integers(0, 255), data=st.binary(max_size=MAX_STRING_BYTES))
def test_byte_string_commands_round_trip(cmd: int, data: bytes) -> None:
    assert parse_command(decode_packet(command_bytes(cmd, data))) == (cmd, data)


@given(
    text=st.text(
        alphabet=st.characters(min_codepoint=1, max_codepoint=255), max_size=MAX_STRING_BYTES
    )
)
def test_text_commands_round_trip(text: str) -> None:
    assert parse_command(decode_packet(command_str(commands.TTY2, text))) == (
        commands.TTY2,
        text.encode("latin-1"),
    )


def test_command_without_argument_parses_to_none() -> None:
    assert parse_command(decode_packet(command(commands.STOP))) == (commands.STOP, None)


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        bytes((commands.VEL, 0x99, 0, 0)),  # unknown argument type
        bytes((commands.VEL, ARGINT, 1)),  # integer one byte short
        bytes((commands.VEL, ARGINT, 1, 0, 0)),  # integer one byte long
        bytes((commands.SAY, ARGSTR)),  # no length byte
        bytes((commands.SAY, ARGSTR, 3, 1, 2)),  # fewer bytes than the length says
        bytes((commands.SAY, ARGSTR, 1, 1, 9, 9)),  # junk after the string
    ],
)
def test_parse_command_rejects_bad_arguments(payload: bytes) -> None:
    with pytest.raises(PacketError):
        parse_command(payload)


@pytest.mark.parametrize("text", ["caf\u00e9\u20ac", "a\x00b", "x" * (MAX_STRING_BYTES + 1)])
def test_command_str_refuses_text_the_firmware_cannot_take(text: str) -> None:
    with pytest.raises(PacketError):
        command_str(commands.TTY2, text)


@given(left=st.integers(-128, 127), right=st.integers(-128, 127))
def test_vel2_packs_left_high_and_right_low_signed_bytes(left: int, right: int) -> None:
    packet = commands.vel2(left * 20.0, right * 20.0)
    cmd, argument = parse_command(decode_packet(packet))
    assert cmd == commands.VEL2
    assert commands.split_vel2(argument) == (left, right)


def test_vel2_refuses_speeds_beyond_a_signed_byte() -> None:
    with pytest.raises(PacketError):
        commands.vel2(128 * 20.0, 0)


def test_typed_encoders_reject_impossible_arguments() -> None:
    with pytest.raises(PacketError):
        commands.bumpstall(4)
    with pytest.raises(PacketError):
        commands.sync(3)
    with pytest.raises(PacketError):
        commands.say([(20, 1)] * 21)
    with pytest.raises(PacketError):
        commands.move(40000)


@pytest.mark.parametrize(
    "packet, cmd, argument",
    [
        (commands.rotate(-45), commands.ROTATE, -45),
        (commands.dhead(30.4), commands.DHEAD, 30),
        (commands.setv(400), commands.SETV, 400),
        (commands.seta(-300), commands.SETA, -300),
        (commands.setrv(90), commands.SETRV, 90),
        (commands.setra(120), commands.SETRA, 120),
        (commands.bumpstall(3), commands.BUMPSTALL, 3),
        (commands.polling([0, 7, 3]), commands.POLLING, b"\x00\x07\x03"),
    ],
)
def test_typed_encoders_send_their_command_and_argument(packet: bytes, cmd: int, argument) -> None:
    assert parse_command(decode_packet(packet)) == (cmd, argument)

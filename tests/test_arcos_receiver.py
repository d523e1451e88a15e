"""The receiver state machine: resynchronisation, reassembly, and what it refuses."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from body.arcos.packet import MAX_PAYLOAD_BYTES, checksum, encode_packet
from body.arcos.receiver import PacketReceiver, ReceiverState

SIP = encode_packet(bytes((0x32,)) + bytes(range(20)))
PULSE = encode_packet(b"\x00")

# Deterministic examples: the properties below hold except for the checksum's own
# 1-in-65536 collisions, so a random seed must not turn them into a flaky test.
PROPERTY = settings(derandomize=True, max_examples=150, deadline=None)


def test_one_packet_in_one_chunk() -> None:
    receiver = PacketReceiver()
    assert receiver.data_received(SIP) == [SIP[3:-2]]
    assert receiver.state is ReceiverState.SYNC1
    assert (receiver.packets_received, receiver.garbage_bytes) == (1, 0)


def test_packet_split_at_every_point_is_reassembled() -> None:
    for cut in range(1, len(SIP)):
        receiver = PacketReceiver()
        assert receiver.data_received(SIP[:cut]) == []
        assert receiver.data_received(SIP[cut:]) == [SIP[3:-2]]


def test_byte_by_byte_walks_the_named_states() -> None:
    receiver = PacketReceiver()
    seen = []
    for byte in SIP[:4]:
        receiver.data_received(bytes((byte,)))
        seen.append(receiver.state)
    assert seen == [
        ReceiverState.SYNC2,
        ReceiverState.ACQUIRE_COUNT,
        ReceiverState.ACQUIRE_DATA,
        ReceiverState.ACQUIRE_DATA,
    ]


def test_garbage_before_and_between_packets_is_skipped_and_counted() -> None:
    receiver = PacketReceiver()
    stream = b"\x01\x02\xfa" + SIP + b"\xfb\xfa\x00" + PULSE
    assert receiver.data_received(stream) == [SIP[3:-2], b"\x00"]
    assert receiver.garbage_bytes == 6


def test_bad_checksum_is_dropped_and_counted_and_the_next_packet_survives() -> None:
    corrupt = bytearray(SIP)
    corrupt[10] ^= 0x40
    receiver = PacketReceiver()
    assert receiver.data_received(bytes(corrupt) + PULSE) == [b"\x00"]
    assert receiver.bad_checksums == 1


def test_p2os_precedence_bug_is_not_reproduced() -> None:
    # p2os checks `chksum == hi << 8 | lo`, i.e. `(chksum == hi << 8) | lo`, which
    # accepts any frame whose last byte is non-zero. The correct check compares the
    # whole 16-bit value: this frame's high checksum byte is wrong, its low one non-zero.
    payload = b"\x32\x10\x20"
    good = checksum(payload)
    wrong_high = bytes(((good >> 8) ^ 0x01, (good & 0xFF) | 0x01))
    frame = b"\xfa\xfb" + bytes((len(payload) + 2,)) + payload + wrong_high
    receiver = PacketReceiver()
    assert receiver.data_received(frame) == []
    assert receiver.bad_checksums == 1


def test_impossible_counts_are_rejected() -> None:
    for count in (0, 1, 2, MAX_PAYLOAD_BYTES + 3, 255):
        receiver = PacketReceiver()
        assert receiver.data_received(b"\xfa\xfb" + bytes((count,)) + PULSE) == [b"\x00"]
        assert receiver.bad_counts == 1


def test_false_header_does_not_swallow_the_packets_behind_it() -> None:
    receiver = PacketReceiver()
    # A garbage FA FB with count 40 claims the next 40 bytes, which hold real packets.
    assert receiver.data_received(b"\xfa\xfb\x28" + SIP) == []
    assert receiver.data_received(PULSE * 3) == [SIP[3:-2], b"\x00", b"\x00", b"\x00"]
    assert receiver.bad_checksums == 1


def test_flush_releases_packets_held_behind_a_false_header() -> None:
    receiver = PacketReceiver()
    assert receiver.data_received(b"\xfa\xfb\xc8" + SIP) == []
    assert receiver.pending_bytes == 3 + len(SIP)
    assert receiver.flush() == [SIP[3:-2]]
    assert receiver.state is ReceiverState.SYNC1
    assert receiver.pending_bytes == 0


def test_on_packet_callback_sees_every_payload_in_order() -> None:
    seen: list[bytes] = []
    receiver = PacketReceiver(on_packet=seen.append)
    receiver.data_received(SIP + PULSE)
    assert seen == [SIP[3:-2], b"\x00"]


@PROPERTY
@given(st.lists(st.binary(max_size=64), max_size=20))
def test_never_raises_on_any_bytes(chunks: list[bytes]) -> None:
    receiver = PacketReceiver()
    for chunk in chunks:
        for payload in receiver.data_received(chunk):
            assert 1 <= len(payload) <= MAX_PAYLOAD_BYTES
    receiver.flush()
    assert receiver.state is ReceiverState.SYNC1


def _payloads(draw, count: int) -> list[bytes]:
    """Distinct payloads (a sequence number inside) so each delivery is identifiable."""
    return [
        bytes((draw(st.integers(0, 255)),))
        + index.to_bytes(2, "big")
        + draw(st.binary(max_size=MAX_PAYLOAD_BYTES - 3))
        for index in range(count)
    ]


def _split(draw, stream: bytes) -> list[bytes]:
    cuts = sorted(draw(st.lists(st.integers(0, len(stream)), max_size=12)))
    return [stream[a:b] for a, b in zip([0] + cuts, cuts + [len(stream)])]


@st.composite
def _garbage(draw) -> bytes:
    prefix_of = encode_packet(draw(st.binary(min_size=1, max_size=40)))
    return draw(
        st.one_of(
            st.binary(max_size=30),
            st.just(b"\xfa"),
            st.just(b"\xfa\xfb"),
            st.integers(0, 255).map(lambda count: b"\xfa\xfb" + bytes((count,))),
            st.integers(1, len(prefix_of) - 1).map(lambda n: prefix_of[:n]),
        )
    )


@PROPERTY
@given(st.data())
def test_every_intact_packet_survives_garbage_and_arbitrary_splits(data) -> None:
    payloads = _payloads(data.draw, data.draw(st.integers(1, 8)))
    stream = bytearray()
    for payload in payloads:
        stream += data.draw(_garbage()) + encode_packet(payload)
    stream += data.draw(_garbage())
    receiver = PacketReceiver()
    delivered: list[bytes] = []
    for chunk in _split(data.draw, bytes(stream)):
        delivered += receiver.data_received(chunk)
    delivered += receiver.flush()
    assert delivered == payloads


def _flip_and_receive(data, payloads, flips):
    frames = [encode_packet(payload) for payload in payloads]
    stream = bytearray(b"".join(frames))
    starts = [sum(len(f) for f in frames[:i]) for i in range(len(frames))]
    touched = set()
    for position, bit in flips:
        stream[position] ^= 1 << bit
        touched.add(max(i for i, start in enumerate(starts) if start <= position))
    receiver = PacketReceiver()
    delivered: list[bytes] = []
    for chunk in _split(data.draw, bytes(stream)):
        delivered += receiver.data_received(chunk)
    delivered += receiver.flush()
    return delivered, touched


@PROPERTY
@given(st.data())
def test_bit_flips_anywhere_lose_only_the_packets_they_touch(data) -> None:
    """Flips anywhere, several per packet: every untouched packet still arrives in
    order. Two flips can cancel in a 16-bit sum (the same bit, opposite directions,
    in two words) and a flipped count over zero bytes can frame another valid
    packet: those are the checksum's own blind spots, so foreign deliveries are
    bounded by the flips, not forbidden."""
    payloads = _payloads(data.draw, data.draw(st.integers(1, 8)))
    length = sum(len(encode_packet(p)) for p in payloads)
    flips = data.draw(st.lists(st.tuples(st.integers(0, length - 1), st.integers(0, 7)), max_size=6))
    delivered, touched = _flip_and_receive(data, payloads, flips)
    originals = [p for p in delivered if p in payloads]
    indices = [payloads.index(p) for p in originals]
    assert indices == sorted(set(indices))
    assert set(range(len(payloads))) - touched <= set(indices)
    assert len(delivered) - len(originals) <= len(flips)


@PROPERTY
@given(st.data())
def test_one_flipped_bit_in_a_packet_is_always_caught(data) -> None:
    """A single flipped bit in a packet's payload or checksum changes the 16-bit sum
    by a power of two: it is always detected, so no altered packet is delivered."""
    payloads = _payloads(data.draw, data.draw(st.integers(1, 8)))
    frames = [encode_packet(payload) for payload in payloads]
    starts = [sum(len(f) for f in frames[:i]) for i in range(len(frames))]
    chosen = data.draw(st.sets(st.integers(0, len(frames) - 1), max_size=len(frames)))
    flips = [(starts[i] + data.draw(st.integers(3, len(frames[i]) - 1)), data.draw(st.integers(0, 7)))
             for i in sorted(chosen)]
    delivered, touched = _flip_and_receive(data, payloads, flips)
    assert all(p in payloads for p in delivered)
    assert [payloads.index(p) for p in delivered] == [i for i in range(len(payloads)) if i not in touched]

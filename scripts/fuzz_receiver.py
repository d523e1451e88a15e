#!/usr/bin/env python3
"""Fuzz the ARCOS packet receiver and the packet decoders with seeded byte streams.

Three kinds of stream, each fed to a fresh ``PacketReceiver`` split across reads at
random points, then ``flush()`` (the line going quiet):

* ``random``: random bytes, with extra 0xFA 0xFB headers so the state machine
  leaves its first state;
* ``mutated``: genuine packets (SIPs of random states, SYNC replies, CONFIG,
  client commands) with bits flipped, bytes dropped, inserted or duplicated, false
  headers and truncation, as a noisy serial line or a wrong baud rate gives them;
* ``clean``: genuine packets, untouched, only split: every one must come out, in
  order and exact.

Every payload the receiver delivers goes to the decoders (``decode_sip``,
``decode_sync2_reply``, ``decode_config``, ``parse_command``), and so does one
mutated payload per mutated stream directly (past the checksum, which noise
rarely beats). What is counted:

* ``crashes``: any exception out of the receiver, or out of a decoder other than
  ``PacketError`` (must be 0);
* ``frames_not_in_stream``: a delivered payload whose frame is not in the bytes fed
  (a receiver bug; must be 0);
* ``clean_packets_lost``: genuine packets of clean streams not delivered exactly
  and in order (must be 0);
* ``corrupt_packets_accepted``: delivered payloads of mutated or random streams that
  are not one of the genuine packets: noise that happens to pass the 16-bit
  checksum (the protocol's limit, about 1 in 65536 false candidates, reported).

    python scripts/fuzz_receiver.py [--streams 1000000] [--seed 1] [--json fuzz.json]

Exit status 1 when a must-be-0 count is not 0 (the first failures are printed with
their stream index; the same ``--seed`` and ``--streams`` reproduce them), 2 on bad
input.
"""

from __future__ import annotations

import json
import random
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import click

from body.arcos import commands as cmd
from body.arcos.packet import HEADER, decode_packet, encode_packet, parse_command
from body.arcos.params import params_for
from body.arcos.receiver import PacketReceiver
from body.arcos.identity import CONFIG_PACKET, SYNC2_REPLY, decode_config, decode_sync2_reply, encode_sync2_reply
from body.arcos.sip import decode_sip, encode_sip, is_sip
from body.errors import PacketError

KINDS = ("random", "mutated", "clean")
POOL_SIZE = 512  # genuine frames drawn on at the start, from the seed
MAX_FAILURES_KEPT = 10


@dataclass
class FuzzCounts:
    seed: int
    streams: int = 0
    streams_by_kind: dict = field(default_factory=lambda: {kind: 0 for kind in KINDS})
    bytes_fed: int = 0
    reads: int = 0
    packets_accepted: int = 0
    payloads_decoded: int = 0
    decoder_rejections: int = 0  # PacketError: the decoders' one way to say no
    crashes: int = 0
    frames_not_in_stream: int = 0
    clean_packets_lost: int = 0
    corrupt_packets_accepted: int = 0
    seconds: float = 0.0
    failures: list = field(default_factory=list)  # the first few, to reproduce

    @property
    def ok(self) -> bool:
        return not (self.crashes or self.frames_not_in_stream or self.clean_packets_lost)

    def failure(self, index: int, kind: str, what: str) -> None:
        if len(self.failures) < MAX_FAILURES_KEPT:
            self.failures.append({"stream": index, "kind": kind, "what": what})


def genuine_frames(rng: random.Random) -> list[bytes]:
    """Framed packets a robot and a client really exchange, with random contents."""
    params = params_for("Pioneer", "p2dx", None, warn=lambda _msg: None)
    frames = []
    for i in range(POOL_SIZE):
        choice = i % 8
        if choice < 4:
            frames.append(encode_sip(
                params,
                x_mm=rng.uniform(-50_000, 50_000), y_mm=rng.uniform(-50_000, 50_000),
                theta_deg=rng.uniform(-180, 180), battery_v=rng.uniform(10, 14),
                left_vel_mm_s=rng.uniform(-700, 700), right_vel_mm_s=rng.uniform(-700, 700),
                motors_enabled=rng.random() < 0.5, sonar_arrays=rng.randrange(2),
                left_stalled=rng.random() < 0.1, right_stalled=rng.random() < 0.1,
                front_bumpers=rng.randrange(32), rear_bumpers=rng.randrange(32),
                sonar=[(n, rng.uniform(0, 5000)) for n in rng.sample(range(16), rng.randrange(9))],
                with_tail=rng.random() < 0.5,
            ))
        elif choice == 4:
            name = "".join(rng.choice("abcXYZ019 -_") for _ in range(rng.randrange(1, 20)))
            frames.append(encode_sync2_reply(name, "Pioneer", rng.choice(("p2dx", "p3dx", "p2at"))))
        elif choice == 5:
            frames.append(encode_packet(bytes((rng.choice((cmd.SYNC0, cmd.SYNC1)),))))
        elif choice == 6:
            frames.append(cmd.move(rng.randrange(-32768, 32768)))
        else:
            frames.append(rng.choice((cmd.pulse(), cmd.stop(), cmd.e_stop(), cmd.open_(), cmd.close(),
                                      cmd.enable(True), cmd.config(), cmd.vel(rng.randrange(-2000, 2000)))))
    return frames


def random_stream(rng: random.Random) -> bytes:
    data = bytearray(rng.randbytes(rng.randrange(0, 300)))
    for _ in range(rng.randrange(0, 6)):
        at = rng.randrange(0, len(data) + 1)
        data[at:at] = HEADER + bytes((rng.randrange(256),))
    return bytes(data)


def mutate(data: bytes, rng: random.Random) -> bytes:
    """A few of the faults a serial line makes."""
    out = bytearray(data)
    for _ in range(rng.randrange(1, 8)):
        if not out:
            out += rng.randbytes(rng.randrange(1, 8))
            continue
        at = rng.randrange(len(out))
        fault = rng.randrange(7)
        if fault == 0:
            out[at] ^= 1 << rng.randrange(8)
        elif fault == 1:
            del out[at]
        elif fault == 2:
            out[at:at] = rng.randbytes(rng.randrange(1, 4))
        elif fault == 3:
            out[at:at] = out[at:at + rng.randrange(1, 12)]
        elif fault == 4:
            out[at:at] = HEADER + bytes((rng.randrange(256),))
        elif fault == 5:
            del out[at:]
        else:
            out[at] = rng.choice((0xFA, 0xFB, 0x00, 0xFF, 3, 202, 203))
    return bytes(out)


def split_reads(data: bytes, rng: random.Random) -> list[bytes]:
    """The stream as the reads that deliver it: one byte at a time up to all at once."""
    if not data:
        return []
    cuts = sorted(rng.sample(range(1, len(data) + 1), min(len(data), rng.randrange(1, 9))))
    if cuts[-1] != len(data):
        cuts.append(len(data))
    start, reads = 0, []
    for cut in cuts:
        reads.append(data[start:cut])
        start = cut
    return reads


def decode_all_ways(payload: bytes, params) -> bool:
    """Hand the payload to every decoder it might meet; False if one rejected it."""
    clean = True
    decoders = [parse_command]
    if is_sip(payload):
        decoders.append(lambda p: decode_sip(p, params))
    if payload[:1] == bytes((SYNC2_REPLY,)):
        decoders.append(decode_sync2_reply)
    if payload[:1] == bytes((CONFIG_PACKET,)):
        decoders.append(decode_config)
    for decoder in decoders:
        try:
            decoder(payload)
        except PacketError:
            clean = False
    return clean


def fuzz(streams: int, seed: int, progress=None) -> FuzzCounts:
    """Run ``streams`` streams from ``seed``; ``progress(n)`` is told of every n done."""
    rng = random.Random(seed)
    params = params_for("Pioneer", "p2dx", None, warn=lambda _msg: None)
    pool = genuine_frames(rng)
    genuine_payloads = {decode_packet(frame) for frame in pool}
    counts = FuzzCounts(seed=seed)
    started = time.perf_counter()
    for index in range(streams):
        kind = KINDS[index % 3]
        frames = [rng.choice(pool) for _ in range(rng.randrange(1, 6))] if kind != "random" else []
        if kind == "random":
            data = random_stream(rng)
        elif kind == "mutated":
            data = mutate(b"".join(frames), rng)
        else:
            data = b"".join(frames)
        reads = split_reads(data, rng)
        counts.streams += 1
        counts.streams_by_kind[kind] += 1
        counts.bytes_fed += len(data)
        counts.reads += len(reads)
        receiver = PacketReceiver()
        delivered: list[bytes] = []
        try:
            for chunk in reads:
                delivered += receiver.data_received(chunk)
            delivered += receiver.flush()
        except Exception as exc:  # the receiver must never raise
            counts.crashes += 1
            counts.failure(index, kind, f"receiver raised {type(exc).__name__}: {exc}")
            continue
        counts.packets_accepted += len(delivered)
        for payload in delivered:
            if encode_packet(payload) not in data:
                counts.frames_not_in_stream += 1
                counts.failure(index, kind, f"payload {payload[:16].hex(' ')} framed nowhere in the stream")
            if kind != "clean" and payload not in genuine_payloads:
                counts.corrupt_packets_accepted += 1
        if kind == "clean" and delivered != [decode_packet(frame) for frame in frames]:
            counts.clean_packets_lost += 1
            counts.failure(index, kind, f"{len(frames)} packets in, {len(delivered)} out")
        direct = [mutate(decode_packet(rng.choice(frames)), rng)] if kind == "mutated" else []
        for payload in delivered + [p for p in direct if p]:
            counts.payloads_decoded += 1
            try:
                if not decode_all_ways(payload, params):
                    counts.decoder_rejections += 1
            except Exception as exc:  # anything but PacketError is a bug
                counts.crashes += 1
                counts.failure(index, kind, f"decoding {payload[:16].hex(' ')} raised {type(exc).__name__}: {exc}")
        if progress is not None and (index + 1) % 1000 == 0:
            progress(1000)
    counts.seconds = time.perf_counter() - started
    return counts


def report(counts: FuzzCounts) -> str:
    rate = counts.streams / counts.seconds if counts.seconds else float("inf")
    lines = [
        f"streams {counts.streams:,} (random {counts.streams_by_kind['random']:,}, mutated "
        f"{counts.streams_by_kind['mutated']:,}, clean {counts.streams_by_kind['clean']:,}), seed {counts.seed}, "
        f"{counts.bytes_fed:,} bytes in {counts.reads:,} reads, {counts.seconds:.1f} s ({rate:,.0f} streams/s)",
        f"packets accepted {counts.packets_accepted:,}; payloads decoded {counts.payloads_decoded:,} "
        f"({counts.decoder_rejections:,} rejected with PacketError)",
        f"crashes {counts.crashes}; frames not in the stream {counts.frames_not_in_stream}; "
        f"clean packets lost {counts.clean_packets_lost}; corrupt packets accepted "
        f"{counts.corrupt_packets_accepted} (noise passing the 16-bit checksum)",
    ]
    lines += [f"FAILED stream {f['stream']} ({f['kind']}): {f['what']}" for f in counts.failures]
    return "\n".join(lines)


@click.command()
@click.option("--streams", default=1_000_000, show_default=True, type=click.IntRange(1), help="Streams to run.")
@click.option("--seed", default=1, show_default=True, type=int, help="Seed of every random choice.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path), help="Write the counts here.")
def main(streams: int, seed: int, json_path: Path | None) -> None:
    """Fuzz the ARCOS receiver and decoders; exit 1 if anything must-be-0 is not."""
    if sys.stderr.isatty():
        with click.progressbar(length=streams, label="fuzzing", file=sys.stderr) as bar:
            counts = fuzz(streams, seed, progress=bar.update)
    else:
        counts = fuzz(streams, seed)
    click.echo(report(counts))
    if json_path is not None:
        try:
            json_path.write_text(json.dumps({**asdict(counts), "ok": counts.ok}, indent=2) + "\n")
        except OSError as exc:
            problem = click.ClickException(f"cannot write {json_path}: {exc.strerror}: choose a folder that exists")
            problem.exit_code = 2  # bad input, as every brain command
            raise problem from None
    sys.exit(0 if counts.ok else 1)


if __name__ == "__main__":
    main()

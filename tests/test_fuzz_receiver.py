"""A seeded slice of scripts/fuzz_receiver.py: the ARCOS receiver and decoders on
10,000 random, mutated and split streams (the script runs a million)."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from tests.scripts import loaded_script


@pytest.fixture(scope="module")
def fuzz_script():
    with loaded_script("fuzz_receiver") as module:
        yield module


def test_ten_thousand_streams_crash_nothing_and_lose_no_clean_packet(fuzz_script):
    counts = fuzz_script.fuzz(10_000, seed=7)
    assert counts.streams == 10_000 and min(counts.streams_by_kind.values()) >= 3333
    assert counts.crashes == 0, counts.failures
    assert counts.frames_not_in_stream == 0, counts.failures
    assert counts.clean_packets_lost == 0, counts.failures
    assert counts.packets_accepted > 10_000 and counts.decoder_rejections > 0
    # Noise passing the 16-bit checksum: rare, never a habit.
    assert counts.corrupt_packets_accepted <= counts.streams_by_kind["mutated"] // 500


def test_the_same_seed_gives_the_same_counts(fuzz_script):
    first, second = fuzz_script.fuzz(600, seed=3), fuzz_script.fuzz(600, seed=3)
    first.seconds = second.seconds = 0.0
    assert first == second


def test_a_decoder_that_raises_is_counted_as_a_crash(fuzz_script, monkeypatch):
    def broken(payload, params):
        raise IndexError("decoder bug")

    monkeypatch.setattr(fuzz_script, "decode_sip", broken)
    counts = fuzz_script.fuzz(300, seed=1)
    assert counts.crashes > 0 and not counts.ok
    assert "IndexError: decoder bug" in counts.failures[0]["what"]


def test_the_command_line_prints_the_counts_and_writes_json(fuzz_script, tmp_path):
    out = tmp_path / "fuzz.json"
    result = CliRunner().invoke(fuzz_script.main, ["--streams", "900", "--seed", "2", "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "streams 900" in result.output and "crashes 0" in result.output and "streams/s" in result.output
    written = json.loads(out.read_text())
    assert written["streams"] == 900 and written["ok"] is True and written["seed"] == 2


def test_an_unwritable_json_path_is_one_line(fuzz_script, tmp_path):
    target = tmp_path / "missing" / "fuzz.json"
    result = CliRunner().invoke(fuzz_script.main, ["--streams", "30", "--json", str(target)])
    assert result.exit_code == 2 and "cannot write" in result.output and str(target) in result.output
    assert "Traceback" not in result.output

"""The soak benchmark (scripts/bench_soak.py): its fault plan (seeded, every kind,
spaced), its session, transition and memory log checks, and a short soak."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from memory.dataset import Record
from memory.log import MemoryLog
from memory.store import Entry
from tests.scripts import loaded_script


@pytest.fixture(scope="module")
def soak_script():
    with loaded_script("bench_soak") as module:  # it imports its siblings soak_faults and soak_checks
        yield module


def test_the_plan_is_seeded_spaced_and_has_every_kind(soak_script):
    plan = soak_script.fault_plan(60.0, seed=4)
    assert plan == soak_script.fault_plan(60.0, seed=4)
    assert plan != soak_script.fault_plan(60.0, seed=5)
    assert {f.kind for f in plan} == set(soak_script.KINDS)
    low, high = soak_script.GAP_S
    times = [f.at_s for f in plan]
    assert all(low <= b - a <= high for a, b in zip(times, times[1:]))
    assert times[-1] < 60.0 * 60.0
    for fault in plan:
        shortest, longest = soak_script.DURATIONS_S[fault.kind]
        assert shortest <= fault.duration_s <= longest


def test_each_kind_comes_up_evenly(soak_script):
    plan = soak_script.fault_plan(120.0, seed=1)
    counts = [sum(1 for f in plan if f.kind == kind) for kind in soak_script.KINDS]
    assert max(counts) - min(counts) <= 1


def _records(rows):
    """Records of (seq, session) rows, in log order."""
    return [Record(Path("d"), line, seq, float(seq), f"pictures/{seq:06d}.png", "forward", 0.0, 0.0, 0.0, "done",
                   session) for line, (seq, session) in enumerate(rows, start=2)]


def test_a_transition_across_a_restart_is_reported(soak_script):
    # A writer that kept its session across a restart after seq 2: the learners
    # pair record 2 with record 3, and the check says so.
    same = _records([(1, 1), (2, 1), (3, 1), (4, 1)])
    pairs = soak_script.transitions(same)
    assert pairs == [(1, 2), (2, 3), (3, 4)]
    assert soak_script.crossing(pairs, [2]) == [(2, 3)]
    writers = [{"session": 1, "after_seq": 0, "after_kill": False}, {"session": 1, "after_seq": 2, "after_kill": True}]
    problems, empty = soak_script.restart_problems(same, writers)
    assert len(problems) == 1 and "seq 3" in problems[0] and empty == 0
    # A new session at the restart: no pair crosses it, nothing to report.
    split = _records([(1, 1), (2, 1), (3, 2), (4, 2)])
    pairs = soak_script.transitions(split)
    assert pairs == [(1, 2), (3, 4)] and soak_script.crossing(pairs, [2]) == []
    writers[1]["session"] = 2
    assert soak_script.restart_problems(split, writers) == ([], 0)
    # A seq jump (the record in flight at a kill) splits too; a writer with no record is counted.
    assert soak_script.transitions(_records([(1, 1), (3, 1)])) == []
    assert soak_script.restart_problems(split, writers + [{"session": 3, "after_seq": 4, "after_kill": False}])[1] == 1


def test_the_memory_log_check_measures_and_reads_every_file(soak_script, tmp_path):
    path = tmp_path / "memory" / "memory.sqlite"
    rng = np.random.default_rng(0)
    with MemoryLog(path, max_bytes=200_000, keep_files=2) as log:
        for i in range(40):
            log.append(Entry("camera.frame", float(i), rng.integers(0, 255, (60, 80, 3), dtype=np.uint8)))
            log.append(Entry("robot.pose", float(i), {"x": i}))
    report = soak_script.memory_log_report(path, 200_000)
    assert report["problems"] == [] and len(report["files"]) == 3
    assert report["entries"] == sum(f["entries"] for f in report["files"]) > 0
    assert 0 < report["largest_bytes"] <= 200_000 * 1.1
    next(path.parent.joinpath("pictures").rglob("*.png")).unlink()  # a picture gone: its entry does not decode
    path.with_name("memory.2.sqlite").write_bytes(b"not a database at all" * 100)
    assert soak_script.memory_log_report(path, 200_000)["problems"]


def test_a_short_soak_keeps_sessions_apart_and_the_memory_log_readable(soak_script, tmp_path):
    # Seed 3: a kill at 54 s, a command cut at 98 s; 0.5 MiB files rotate a few times.
    result = soak_script.soak(2.5, seed=3, out=tmp_path, memory_log_mb=0.5)
    assert result["kills"] == 1 and result["records_lost"] <= 1
    sessions, steps, memory_log = result["sessions"], result["transitions"], result["memory_log"]
    assert sessions["in_dataset"] >= 2 and sessions["after_kills"] == 1 and sessions["problems"] == []
    assert steps["formed"] > 0 and steps["crossing_a_cut"] == 0 and steps["crossing_a_kill"] == 0
    assert steps["formed"] <= result["records"] - sessions["in_dataset"]
    assert len(memory_log["files"]) > 1 and memory_log["entries"] > 0 and memory_log["problems"] == []
    assert memory_log["largest_bytes"] <= memory_log["limit_bytes"] * 1.1
    for name in ("restarts_begin_new_sessions", "no_transition_crosses_a_cut", "memory_log_readable",
                 "memory_log_within_limit"):
        assert result["checks"][name], name
    assert result["ok"], result["checks"]

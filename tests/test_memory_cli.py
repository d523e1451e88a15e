import json
from datetime import datetime, timedelta
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner

from brain.commands.memory import LOG_PATH_ENV, memory, parse_time
from memory.clock import ManualClock, RealClock
from memory.errors import MemoryStoreError
from memory.log import MemoryLog
from memory.store import Entry, Memory


@pytest.fixture
def simulated_log(tmp_path):
    """A log of one simulated run: 100 s of pose and sonar, and one camera frame."""
    path = tmp_path / "robot-brain-data" / "memory" / "memory.sqlite"
    clock = ManualClock(start=1000.0)
    with MemoryLog(path, clock=clock) as log:
        memory = Memory(clock, log=log, history_s=5.0)
        for _ in range(100):
            clock.advance(1.0)
            memory.put("pose", {"x_mm": clock.now() - 1000.0, "y_mm": 0.0, "theta_deg": 90.0})
            memory.put("sonar.front", 800.0)
            memory.put("sonar.back", 1500.0)
        memory.put("camera.frame", np.full((24, 32, 3), 200, np.uint8))
    return path


def run(*args, env=None):
    return CliRunner().invoke(memory, [str(a) for a in args], env=env)


def stamps(output):
    return [float(line.split()[0]) for line in output.splitlines()]


def test_query_prints_each_entry_oldest_first(simulated_log):
    result = run("query", "pose", "--log", simulated_log)
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert len(lines) == 100
    assert stamps(result.output) == [1001.0 + i for i in range(100)]
    assert lines[0].split(None, 1)[1] == '{"x_mm": 1.0, "y_mm": 0.0, "theta_deg": 90.0}'


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--since", "1095"], [1095.0, 1096.0, 1097.0, 1098.0, 1099.0, 1100.0]),
        (["--since", "1010", "--until", "1012.5"], [1010.0, 1011.0, 1012.0]),
        (["--since", "-3s"], [1097.0, 1098.0, 1099.0, 1100.0]),
        (["--since=-2"], [1098.0, 1099.0, 1100.0]),
        (["--since", "-1m", "--until", "-58"], [1040.0, 1041.0, 1042.0]),
        (["--since", "-1h", "--limit", "2"], [1001.0, 1002.0]),
        (["--limit", "2", "--newest"], [1099.0, 1100.0]),
    ],
)
def test_since_until_and_limit_select_entries(simulated_log, args, expected):
    result = run("query", "pose", "--log", simulated_log, *args)
    assert result.exit_code == 0, result.output
    assert stamps(result.output) == expected


def test_a_glob_shows_the_names(simulated_log):
    result = run("query", "sonar.*", "--log", simulated_log, "--since", "-0s")
    assert result.exit_code == 0, result.output
    assert sorted(line.split()[1] for line in result.output.splitlines()) == ["sonar.back", "sonar.front"]


def test_json_lines_carry_full_values_and_picture_paths(simulated_log):
    result = run("query", "camera.frame", "--log", simulated_log, "--json")
    assert result.exit_code == 0, result.output
    (record,) = [json.loads(line) for line in result.output.splitlines()]
    assert record["name"] == "camera.frame" and record["kind"] == "picture"
    assert record["wall_time"] is None and record["run"] == 1
    assert Path(record["value"]).is_file()
    pose = json.loads(run("query", "pose", "--log", simulated_log, "--json", "--limit", "1").output)
    assert pose["value"] == {"x_mm": 1.0, "y_mm": 0.0, "theta_deg": 90.0}
    assert pose["timestamp_s"] == 1001.0


def test_a_datetime_needs_a_wall_clock_run(simulated_log):
    result = run("query", "pose", "--log", simulated_log, "--since", "2024-05-01T14:03:00")
    assert result.exit_code == 2
    assert "--since" in result.output and "not wall-clock" in result.output


def test_a_datetime_selects_entries_of_a_real_clock_run(tmp_path):
    path = tmp_path / "memory.sqlite"
    clock = RealClock()
    with MemoryLog(path, clock=clock) as log:
        Memory(clock, log=log).put("pose", [1, 2, 3])
    hour_ago = (datetime.now() - timedelta(hours=1)).isoformat(timespec="seconds")
    in_an_hour = (datetime.now() + timedelta(hours=1)).isoformat(timespec="seconds")
    found = run("query", "pose", "--log", path, "--since", hour_ago, "--until", in_an_hour)
    assert found.exit_code == 0 and len(found.output.splitlines()) == 1
    assert datetime.fromisoformat(found.output.split()[1]) > datetime.now() - timedelta(minutes=5)
    none = run("query", "pose", "--log", path, "--since", in_an_hour)
    assert none.exit_code == 0 and none.stdout == "" and "no entries" in none.stderr


def test_parse_time_forms():
    assert parse_time("125.5", newest_s=1000.0, wall_offset_s=None) == 125.5
    assert parse_time("-10m", newest_s=1000.0, wall_offset_s=None) == 400.0
    assert parse_time("-2h", newest_s=10_000.0, wall_offset_s=None) == 2800.0
    assert parse_time("-1.5d", newest_s=200_000.0, wall_offset_s=None) == 200_000.0 - 129_600.0
    assert parse_time("-30", newest_s=100.0, wall_offset_s=None) == 70.0
    assert parse_time("-10m", newest_s=None, wall_offset_s=None) == float("inf")
    moment = datetime(2024, 5, 1, 14, 3, 0)
    assert parse_time("2024-05-01T14:03:00", newest_s=None, wall_offset_s=1e9) == pytest.approx(moment.timestamp() - 1e9)
    assert parse_time("2024-05-01T12:03:00+00:00", None, 0.0) == datetime.fromisoformat("2024-05-01T12:03:00+00:00").timestamp()
    for bad in ("ten minutes", "-10x", "nan", "--5m"):
        with pytest.raises(click.BadParameter):
            parse_time(bad, newest_s=100.0, wall_offset_s=0.0)


def test_names_lists_counts_and_ranges(simulated_log):
    result = run("names", "--log", simulated_log)
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].endswith("(run 1): 4 names, 301 entries")
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:]}
    assert list(rows) == ["camera.frame", "pose", "sonar.back", "sonar.front"]
    assert rows["pose"] == ["100", "1001.000", "1100.000", "99.000"]


def test_runs_are_chosen_with_run(tmp_path):
    path = tmp_path / "memory.sqlite"
    for value in ("first", "second"):
        with MemoryLog(path, clock=ManualClock()) as log:
            log.append(Entry("status", 1.0, value))
    assert run("query", "status", "--log", path).output.split()[1] == '"second"'
    assert run("query", "status", "--log", path, "--run", "1").output.split()[1] == '"first"'
    both = run("query", "status", "--log", path, "--run", "all").output.splitlines()
    assert [line.split()[-1] for line in both] == ['"first"', '"second"']
    assert "run 1" in both[0] and "run 2" in both[1]
    missing = run("query", "status", "--log", path, "--run", "7")
    assert missing.exit_code == 2 and "runs 1..2" in missing.output
    listing = run("runs", "--log", path)
    assert listing.exit_code == 0 and "2 runs in 1 files" in listing.output
    assert listing.output.count("ManualClock") == 2


def test_the_log_path_comes_from_the_environment(simulated_log):
    result = run("query", "sonar.front", "--limit", "1", env={LOG_PATH_ENV: str(simulated_log)})
    assert result.exit_code == 0 and stamps(result.output) == [1001.0]


def test_a_missing_or_corrupt_log_is_a_memory_store_error(tmp_path):
    missing = run("query", "pose", "--log", tmp_path / "absent.sqlite")
    assert isinstance(missing.exception, MemoryStoreError)
    assert "absent.sqlite" in str(missing.exception)
    corrupt = tmp_path / "memory.sqlite"
    corrupt.write_bytes(b"\x00garbage" * 1000)
    broken = run("names", "--log", corrupt)
    assert isinstance(broken.exception, MemoryStoreError)
    assert str(corrupt) in str(broken.exception) and "\n" not in str(broken.exception)

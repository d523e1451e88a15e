import enum
import os
import sqlite3
import subprocess
import sys
import textwrap
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from memory.clock import ManualClock, RealClock, VirtualClock
from memory.errors import MemoryStoreError
from memory.log import MemoryLog, MemoryLogArchive, rotated_path
from memory.store import Entry, Memory


@dataclass(frozen=True)
class Pose:
    x_mm: float
    y_mm: float
    theta_deg: float


class Status(enum.Enum):
    RUNNING = 1
    SUCCESS = 2


def noise_picture(seed, shape=(48, 64, 3)):
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


def test_everything_put_is_queryable_after_close(tmp_path):
    path = tmp_path / "memory.sqlite"
    clock = ManualClock(start=10.0)
    frame = noise_picture(1)
    with MemoryLog(path, clock=clock) as log:
        memory = Memory(clock, log=log)
        memory.put("pose", Pose(120.0, -40.5, 90.0))
        memory.put("sonar", [512.0, np.float32(5000.0), 730])
        memory.put("behaviour.status", Status.RUNNING)
        memory.put("localization", {"state": np.int64(7), "belief": np.array([0.25, 0.75])})
        memory.put("features", np.linspace(0.0, 1.0, 6, dtype=np.float32))
        memory.put("camera.frame", frame)
        memory.put("goal", {"picture": noise_picture(2), "name": "kitchen"})
        memory.put("note", None, timestamp=11.5)
        memory.put("raw", b"\xfa\xfb\x06")

    archive = MemoryLogArchive(path)
    rows = {row.name: row for row in archive.query()}
    assert set(rows) == {"pose", "sonar", "behaviour.status", "localization", "features", "camera.frame",
                         "goal", "note", "raw"}
    assert rows["pose"].value() == {"x_mm": 120.0, "y_mm": -40.5, "theta_deg": 90.0}
    assert rows["pose"].type.endswith("Pose") and rows["pose"].kind == "json"
    assert rows["sonar"].value() == [512.0, 5000.0, 730]
    assert rows["behaviour.status"].value() == "RUNNING"
    assert rows["localization"].value() == {"state": 7, "belief": [0.25, 0.75]}
    features = rows["features"].value()
    assert rows["features"].kind == "array" and features.dtype == np.float32
    np.testing.assert_array_equal(features, np.linspace(0.0, 1.0, 6, dtype=np.float32))
    assert rows["camera.frame"].kind == "picture"
    assert rows["camera.frame"].picture_path.is_file()
    assert rows["camera.frame"].picture_path.parent.parent == tmp_path / "pictures"
    np.testing.assert_array_equal(rows["camera.frame"].value(), frame)
    goal = rows["goal"].value()
    assert goal["name"] == "kitchen" and (tmp_path / goal["picture"]["$picture"]).is_file()
    assert rows["note"].value() is None and rows["note"].timestamp == 11.5
    assert rows["raw"].kind == "repr" and rows["raw"].value() == repr(b"\xfa\xfb\x06")
    assert {row.timestamp for name, row in rows.items() if name != "note"} == {10.0}
    (run,) = archive.runs()
    assert run.clock == "ManualClock" and run.wall_offset_s is None and run.count == 9


def test_a_real_clock_run_records_wall_time(tmp_path):
    clock = RealClock()
    with MemoryLog(tmp_path / "memory.sqlite", clock=clock) as log:
        Memory(clock, log=log).put("pose", [0.0, 0.0, 0.0])
    (row,) = MemoryLogArchive(tmp_path / "memory.sqlite").query("pose")
    assert abs(row.wall_time_s - time.time()) < 60.0


def test_each_writer_is_a_new_run_and_queries_can_pick_one(tmp_path):
    path = tmp_path / "memory.sqlite"
    for run in range(3):
        with MemoryLog(path, clock=ManualClock()) as log:
            log.append(Entry("pose", 1.0, run))
    archive = MemoryLogArchive(path)
    assert [r.run for r in archive.runs()] == [1, 2, 3]
    assert [row.value() for row in archive.query("pose")] == [0, 1, 2]
    assert [row.value() for row in archive.query("pose", run=2)] == [1]


def test_query_filters_by_name_glob_time_and_limit(tmp_path):
    with MemoryLog(tmp_path / "memory.sqlite") as log:
        for second in range(20):
            log.append(Entry("sonar.front", float(second), second))
            log.append(Entry("sonar.back", float(second) + 0.5, -second))
            log.append(Entry("pose", float(second), [second, 0, 0]))
    archive = MemoryLogArchive(tmp_path / "memory.sqlite")
    assert [r.timestamp for r in archive.query("sonar.front", since=5.0, until=8.0)] == [5.0, 6.0, 7.0, 8.0]
    assert {r.name for r in archive.query("sonar.*")} == {"sonar.front", "sonar.back"}
    assert [r.value() for r in archive.query("sonar.*", since=3.0, limit=3)] == [3, -3, 4]
    assert [r.value() for r in archive.query("sonar.front", limit=2, newest=True)] == [18, 19]
    assert list(archive.query("nothing")) == []
    names = {item.name: item for item in archive.names()}
    assert names["sonar.back"].count == 20
    assert (names["sonar.back"].first_s, names["sonar.back"].last_s) == (0.5, 19.5)
    assert archive.newest_timestamp() == 19.5


def test_rotation_keeps_the_newest_files_and_queries_span_them(tmp_path):
    path = tmp_path / "memory.sqlite"
    max_bytes = 120_000
    with MemoryLog(path, max_bytes=max_bytes, keep_files=2) as log:
        for second in range(60):
            log.append(Entry("camera.frame", float(second), noise_picture(second)))
            log.append(Entry("odometry", float(second), second))
            log.flush()  # one entry pair per batch: each file stops just past max_bytes
    archive = MemoryLogArchive(path)
    assert archive.files() == [rotated_path(path, 2), rotated_path(path, 1), path]
    assert not rotated_path(path, 3).exists()
    kept = [row.value() for row in archive.query("odometry")]
    assert kept == list(range(kept[0], 60)) and kept[0] > 0  # the newest, none missing
    pictures = [row.picture_path for row in archive.query("camera.frame")]
    assert len(pictures) == len(kept) and all(p.is_file() for p in pictures)
    on_disk = sorted(p for p in (tmp_path / "pictures").rglob("*.png"))
    assert on_disk == sorted(pictures)  # the dropped file's pictures went with it
    for rotated in archive.files()[:-1]:
        folder = pictures[0].parent.parent / f"memory-{_generation(rotated):06d}"
        size = rotated.stat().st_size + sum(p.stat().st_size for p in folder.iterdir())
        assert size <= max_bytes + 20_000  # one batch past the limit at most


def _generation(path):
    with sqlite3.connect(path) as conn:
        return int(conn.execute("SELECT value FROM meta WHERE key = 'generation'").fetchone()[0])


def test_keep_files_zero_keeps_only_the_current_file(tmp_path):
    path = tmp_path / "memory.sqlite"
    with MemoryLog(path, max_bytes=40_000, keep_files=0) as log:
        for second in range(30):
            log.append(Entry("camera.frame", float(second), noise_picture(second)))
            log.flush()
    archive = MemoryLogArchive(path)
    assert archive.files() == [path]
    rows = list(archive.query())
    assert rows and rows[-1].timestamp == 29.0
    assert len(list((tmp_path / "pictures").rglob("*.png"))) == len(rows)


def test_flushed_rows_survive_a_killed_writer(tmp_path):
    path = tmp_path / "memory.sqlite"
    script = textwrap.dedent(
        f"""
        import os, signal
        import numpy as np
        from memory.log import MemoryLog
        from memory.store import Entry
        log = MemoryLog({str(path)!r})
        for i in range(200):
            log.append(Entry("pose", float(i), [i, 2 * i, 0]))
        log.append(Entry("camera.frame", 200.0, np.full((24, 32, 3), 9, np.uint8)))
        log.flush()
        for i in range(200, 210):
            log.append(Entry("pose", float(i), [i, 2 * i, 0]))
        os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    done = subprocess.run([sys.executable, "-c", script], cwd=Path(__file__).resolve().parents[1], timeout=60)
    assert done.returncode == -9
    archive = MemoryLogArchive(path)
    values = [row.value() for row in archive.query("pose")]
    assert values[:200] == [[i, 2 * i, 0] for i in range(200)]
    (frame,) = archive.query("camera.frame")
    assert frame.value().shape == (24, 32, 3)
    with MemoryLog(path) as log:  # the killed log reopens and goes on
        log.append(Entry("pose", 300.0, [300, 600, 0]))
    assert [r.run for r in archive.runs()] == [1, 2]
    assert list(archive.query("pose", run=2))[0].value() == [300, 600, 0]


def test_a_reader_sees_what_is_flushed_while_the_writer_goes_on(tmp_path):
    path = tmp_path / "memory.sqlite"
    log = MemoryLog(path)
    try:
        for i in range(50):
            log.append(Entry("sonar", float(i), i))
        log.flush()
        assert [row.value() for row in MemoryLogArchive(path).query("sonar")] == list(range(50))
        log.append(Entry("sonar", 50.0, 50))
        assert [row.value() for row in log.query("sonar", since=49.0)] == [49, 50]
    finally:
        log.close()


def test_summaries_survive_rotations_under_them(tmp_path):
    path = tmp_path / "memory.sqlite"
    archive = MemoryLogArchive(path)
    stop = threading.Event()
    failures = []
    with MemoryLog(path, max_bytes=60_000, keep_files=3) as log:
        log.append(Entry("camera.frame", 0.0, noise_picture(0)))
        log.flush()

        def read():
            while not stop.is_set():
                try:
                    archive.names()
                    archive.runs()
                except MemoryStoreError as exc:
                    failures.append(exc)

        reader = threading.Thread(target=read)
        reader.start()
        try:
            for second in range(1, 40):
                log.append(Entry("camera.frame", float(second), noise_picture(second)))
                log.flush()
        finally:
            stop.set()
            reader.join()
    assert failures == []
    assert len(archive.files()) == 4


def test_a_rotation_survives_a_reader_deleting_the_wal_under_it(tmp_path, monkeypatch):
    """The last reader to close a file deletes its -wal and -shm, at any moment:
    here between the rotation's look at the -wal and its move."""
    import memory.log_files as log_files

    source, target = tmp_path / "memory.1.sqlite", tmp_path / "memory.2.sqlite"
    for path, text in ((source, "db"), (Path(f"{source}-wal"), "wal"), (Path(f"{source}-shm"), "shm"),
                       (Path(f"{target}-wal"), "stale wal")):
        path.write_text(text)
    real_replace = os.replace

    def replace_after_a_reader_closed(src, dst):
        if str(src).endswith("-wal"):
            Path(src).unlink()
        real_replace(src, dst)

    monkeypatch.setattr(log_files.os, "replace", replace_after_a_reader_closed)
    log_files._move_database(source, target)
    assert target.read_text() == "db"
    assert Path(f"{target}-shm").read_text() == "shm"
    assert not Path(f"{target}-wal").exists()
    assert not source.exists()


def test_the_log_never_holds_virtual_time_back(tmp_path):
    clock = VirtualClock()
    with MemoryLog(tmp_path / "memory.sqlite", clock=clock) as log:
        memory = Memory(clock, log=log)

        def sonar():
            for i in range(100):
                clock.sleep(0.1)
                memory.put("sonar", [float(i)])

        with clock.participant():
            thread = clock.start_thread(sonar, "sonar")
            assert clock.join(thread, timeout=60.0)
        assert clock.now() == pytest.approx(10.0)
    rows = list(MemoryLogArchive(tmp_path / "memory.sqlite").query("sonar"))
    assert [row.value() for row in rows] == [[float(i)] for i in range(100)]
    assert rows[-1].timestamp == pytest.approx(10.0)


def test_a_buffer_reused_after_put_is_logged_as_it_was(tmp_path):
    with MemoryLog(tmp_path / "memory.sqlite") as log:
        buffer = np.zeros(4)
        log.append(Entry("features", 0.0, buffer))
        buffer[:] = 7.0
    (row,) = MemoryLogArchive(tmp_path / "memory.sqlite").query("features")
    np.testing.assert_array_equal(row.value(), np.zeros(4))


@pytest.mark.parametrize("content", [b"this is not a database at all" * 100, b"SQLite format 3\x00" + b"\xff" * 4000])
def test_a_corrupt_file_is_one_line_naming_it(tmp_path, content):
    path = tmp_path / "memory.sqlite"
    path.write_bytes(content)
    for attempt in (lambda: list(MemoryLogArchive(path).query("pose")), lambda: MemoryLog(path)):
        with pytest.raises(MemoryStoreError) as caught:
            attempt()
        message = str(caught.value)
        assert str(path) in message and "\n" not in message


def test_a_corrupt_rotated_file_is_named(tmp_path):
    path = tmp_path / "memory.sqlite"
    with MemoryLog(path) as log:
        log.append(Entry("pose", 0.0, 1))
    rotated_path(path, 1).write_bytes(b"garbage" * 500)
    with pytest.raises(MemoryStoreError, match=r"memory\.1\.sqlite"):
        MemoryLogArchive(path).names()


def test_an_sqlite_file_of_another_program_is_refused(tmp_path):
    path = tmp_path / "other.sqlite"
    with sqlite3.connect(path) as conn:
        conn.execute("CREATE TABLE meta (key TEXT, value TEXT)")
        conn.execute("INSERT INTO meta VALUES ('format', 'something else')")
    with pytest.raises(MemoryStoreError, match="not a robot-brain memory log"):
        MemoryLogArchive(path).runs()


def test_a_missing_log_says_where_it_looked(tmp_path):
    with pytest.raises(MemoryStoreError, match="no memory log here"):
        list(MemoryLogArchive(tmp_path / "absent" / "memory.sqlite").query("pose"))


def test_a_failed_write_is_reported_on_the_next_call(tmp_path):
    path = tmp_path / "memory.sqlite"
    log = MemoryLog(path)
    (tmp_path / "pictures").write_text("a file where the pictures folder should be")
    log.append(Entry("camera.frame", 0.0, noise_picture(0)))
    with pytest.raises(MemoryStoreError) as caught:
        log.flush()
    assert str(path) in str(caught.value) and "\n" not in str(caught.value)
    with pytest.raises(MemoryStoreError):
        log.append(Entry("pose", 1.0, 1))
    with pytest.raises(MemoryStoreError):
        log.close()


def test_append_after_close_is_refused_and_close_is_idempotent(tmp_path):
    log = MemoryLog(tmp_path / "memory.sqlite")
    log.close()
    log.close()
    log.flush()
    with pytest.raises(MemoryStoreError, match="closed"):
        log.append(Entry("pose", 0.0, 1))
    assert not os.path.exists(f"{tmp_path / 'memory.sqlite'}-wal")


def test_a_small_queue_budget_slows_producers_but_loses_nothing(tmp_path):
    frame_bytes = noise_picture(0).nbytes
    with MemoryLog(tmp_path / "memory.sqlite", max_queued_bytes=2 * frame_bytes) as log:
        for second in range(40):
            log.append(Entry("camera.frame", float(second), noise_picture(second)))
    rows = list(MemoryLogArchive(tmp_path / "memory.sqlite").query("camera.frame"))
    assert [row.timestamp for row in rows] == [float(s) for s in range(40)]
    np.testing.assert_array_equal(rows[-1].value(), noise_picture(39))


def test_rotation_drops_files_left_beyond_keep_files(tmp_path):
    path = tmp_path / "memory.sqlite"
    with MemoryLog(path, max_bytes=30_000, keep_files=4) as log:
        for second in range(8):
            log.append(Entry("camera.frame", float(second), noise_picture(second)))
            log.flush()
    assert rotated_path(path, 4).exists()
    with MemoryLog(path, max_bytes=30_000, keep_files=1) as log:
        for second in range(8, 11):
            log.append(Entry("camera.frame", float(second), noise_picture(second)))
            log.flush()
    archive = MemoryLogArchive(path)
    assert archive.files() == [rotated_path(path, 1), path]
    assert [row.timestamp for row in archive.query()] == [9.0, 10.0]


def test_min_interval_thins_only_the_names_it_lists(tmp_path):
    clock = ManualClock()
    with MemoryLog(tmp_path / "memory.sqlite", min_interval_s={"camera.frame": 1.0}) as log:
        memory = Memory(clock, log=log)
        for _ in range(30):
            memory.put("camera.frame", noise_picture(0, (12, 16, 3)))
            memory.put("robot.pose", (0.0, 0.0, 0.0))
            clock.advance(0.25)
    archive = MemoryLogArchive(tmp_path / "memory.sqlite")
    assert [row.timestamp for row in archive.query("camera.frame")] == [float(s) for s in range(8)]
    assert len(list(archive.query("robot.pose"))) == 30
    assert len(memory.history("camera.frame")) == 30


def _on_disk_bytes(path):
    """A log file as it lies on disk: the database, its -wal and -shm, its pictures."""
    parts = [Path(f"{path}{suffix}") for suffix in ("", "-wal", "-shm")]
    folder = path.parent / "pictures" / f"{path.stem.split('.')[0]}-{_generation(path):06d}"
    pictures = sum(p.stat().st_size for p in folder.iterdir()) if folder.is_dir() else 0
    return sum(p.stat().st_size for p in parts if p.exists()) + pictures


def test_every_file_stays_within_a_tenth_of_max_bytes_whatever_the_batches(tmp_path):
    from memory.log_files import RotatingLogFiles

    path = tmp_path / "memory.sqlite"
    max_bytes = 1_000_000
    files = RotatingLogFiles(path, max_bytes, keep_files=4, run=1, started_wall_s=0.0, wall_offset_s=None,
                             clock_name="ManualClock")
    # Full batches, as the writer thread takes them when the producers outpace
    # the disk: 128 pictures of ~9 kB and 128 small entries each, ~1.2 MB a batch.
    for batch in range(4):
        entries = []
        for i in range(128):
            t = batch * 128 + i
            entries.append(Entry("camera.frame", float(t), noise_picture(t)))
            entries.append(Entry("robot.pose", float(t), Pose(t, 0.0, 0.0)))
        files.write(entries)
    files.close()
    archive = MemoryLogArchive(path)
    sizes = [_on_disk_bytes(p) for p in archive.files()]
    assert len(sizes) == 5
    assert max(sizes) <= 1.1 * max_bytes, sizes
    assert min(sizes[:-1]) >= 0.8 * max_bytes, sizes  # and they are used, not left half empty
    poses = [row.value()["x_mm"] for row in archive.query("robot.pose")]
    assert poses == list(range(poses[0], 512))  # the newest, none missing

import csv

import numpy as np
import pytest

from memory.dataset import (
    LOG_FILE,
    DatasetError,
    DatasetWriter,
    load_picture,
    read_dataset,
    read_datasets,
    read_labels,
    write_labels,
)


def picture(value):
    return np.full((24, 32, 3), value, np.uint8)


def write_three(folder):
    with DatasetWriter(folder) as writer:
        for i, action in enumerate(["move", "left", "move"]):
            writer.record(picture(i * 40), 10.0 + i, (i * 500.0, 0.0, 0.0), action, "done")


def test_round_trip_and_append_after_reopen(tmp_path):
    write_three(tmp_path)
    with DatasetWriter(tmp_path) as writer:
        assert len(writer) == 3
        writer.record(picture(200), 20.0, (1.0, 2.0, 90.0), "obstacle", "obstacle")
    dataset = read_dataset(tmp_path)
    assert [r.seq for r in dataset.records] == [1, 2, 3, 4]
    assert [r.action for r in dataset.records] == ["move", "left", "move", "obstacle"]
    assert dataset.records[3].odom_theta_deg == 90.0
    assert load_picture(dataset.records[1])[0, 0, 0] == 40


def test_picture_written_before_row_survives_a_crash(tmp_path):
    writer = DatasetWriter(tmp_path)
    writer.record(picture(1), 0.0, (0, 0, 0), "move", "done")
    writer.begin(picture(2), 1.0, (0, 0, 0))  # killed before the action ended
    writer._log.close()
    with DatasetWriter(tmp_path) as again:
        record = again.record(picture(3), 2.0, (0, 0, 0), "move", "done")
    assert record.seq == 3  # the orphan picture's number is not reused
    assert [r.seq for r in read_dataset(tmp_path).records] == [1, 3]


def test_rows_reach_the_file_at_once_and_the_disk_at_most_every_half_second(tmp_path, monkeypatch):
    """A kill loses no written row (each is flushed); the disk sync is batched by
    wall time, and close syncs what is left."""
    import memory.dataset_writer as writer_module

    wall = [100.0]
    synced = []
    monkeypatch.setattr(writer_module.time, "monotonic", lambda: wall[0])
    monkeypatch.setattr(writer_module.os, "fsync", lambda fd: synced.append(wall[0]))
    writer = DatasetWriter(tmp_path)
    assert synced == [100.0]  # the header
    for i in range(5):
        writer.record(picture(i), 1.0 + i, (0.0, 0.0, 0.0), "move", "done")
        wall[0] += 0.25  # rows at 100.0, 100.25, ... 101.0
    assert len(read_dataset(tmp_path).records) == 5  # every row readable before its sync
    assert synced == [100.0, 100.5, 101.0]  # half a second after the last sync, not before
    writer.close()
    assert synced == [100.0, 100.5, 101.0, 101.25]


def test_bad_rows_are_reported_with_file_and_row(tmp_path):
    write_three(tmp_path)
    with open(tmp_path / LOG_FILE, "a", newline="") as handle:
        handle.write("4,11.0,pictures/000004.png,move\n")  # truncated
        csv.writer(handle).writerow([5, "x", "pictures/000001.png", "move", 0, 0, 0, "done", 1])
    (tmp_path / "pictures" / "000002.png").unlink()
    with pytest.raises(DatasetError, match=r"log.csv:3: picture .* missing"):
        read_dataset(tmp_path)
    seen = []
    dataset = read_dataset(tmp_path, on_bad="skip", report=seen.append)
    assert [r.seq for r in dataset.records] == [1, 3]
    assert len(seen) == 3
    assert "log.csv:5: expected 9 fields" in seen[1]
    assert "log.csv:6: seq, timestamp_s and odometry must be numbers" in seen[2]


def test_merge_reads_each_folder_in_place(tmp_path):
    write_three(tmp_path / "day1")
    write_three(tmp_path / "day2")
    day1, day2 = read_datasets([tmp_path / "day1", tmp_path / "day2"])
    assert day2.records[0].picture_path.parent.parent == tmp_path / "day2"
    assert len(day1) + len(day2) == 6


def test_corrupt_picture_and_missing_log(tmp_path):
    write_three(tmp_path)
    (tmp_path / "pictures" / "000001.png").write_bytes(b"not a png")
    with pytest.raises(DatasetError, match="000001.png: picture is corrupt"):
        load_picture(read_dataset(tmp_path).records[0])
    with pytest.raises(DatasetError, match="no such log"):
        read_dataset(tmp_path / "nowhere")


def test_labels_round_trip(tmp_path):
    write_labels(tmp_path, {"pictures/000001.png": "door", "pictures/000002.png": "charger"})
    assert read_labels(tmp_path / "labels.csv")["pictures/000002.png"] == "charger"


def cut_last_row(folder, keep_bytes):
    """The log as a kill mid-write leaves it: the last row's first bytes only."""
    log = folder / LOG_FILE
    data = log.read_bytes()
    start = data.rstrip(b"\r\n").rfind(b"\n") + 1
    log.write_bytes(data[:start + keep_bytes])


def test_a_torn_last_row_is_dropped_when_the_dataset_is_reopened(tmp_path):
    write_three(tmp_path)
    cut_last_row(tmp_path, 20)
    with DatasetWriter(tmp_path) as writer:
        assert len(writer) == 2
        writer.record(picture(90), 30.0, (0.0, 0.0, 0.0), "right", "done")
    assert any("log.csv:4: dropped the last row, cut mid-write" in m for m in writer.repairs)
    dataset = read_dataset(tmp_path)  # --on-bad stop: nothing is bad
    assert [r.seq for r in dataset.records] == [1, 2, 4]
    assert [r.action for r in dataset.records] == ["move", "left", "right"]
    assert (tmp_path / "pictures" / "000003.png").is_file()  # its picture stays, without a row


def test_a_last_row_missing_only_its_line_end_is_kept(tmp_path):
    write_three(tmp_path)
    log = tmp_path / LOG_FILE
    log.write_bytes(log.read_bytes().rstrip(b"\r\n"))
    with DatasetWriter(tmp_path) as writer:
        writer.record(picture(90), 30.0, (0.0, 0.0, 0.0), "right", "done")
    assert writer.repairs == []
    assert [r.seq for r in read_dataset(tmp_path).records] == [1, 2, 3, 4]


def test_a_torn_last_row_read_before_any_reopen_is_named(tmp_path):
    write_three(tmp_path)
    cut_last_row(tmp_path, 20)
    with pytest.raises(DatasetError, match=r"log.csv:4: expected 9 fields, got 3 .*cut mid-write"):
        read_dataset(tmp_path)
    assert [r.seq for r in read_dataset(tmp_path, on_bad="skip").records] == [1, 2]


def test_a_row_that_is_not_utf8_is_one_bad_row(tmp_path):
    write_three(tmp_path)
    log = tmp_path / LOG_FILE
    lines = log.read_bytes().split(b"\n")
    lines[2] = lines[2].replace(b"left", b"l\xffft")
    log.write_bytes(b"\n".join(lines))
    seen = []
    dataset = read_dataset(tmp_path, on_bad="skip", report=seen.append)
    assert [r.seq for r in dataset.records] == [1, 3]
    assert len(seen) == 1 and "log.csv:3: not UTF-8 text (byte 0xff" in seen[0]
    with pytest.raises(DatasetError, match=r"log.csv:3: not UTF-8 text"):
        read_dataset(tmp_path, on_bad="stop")


def test_the_writer_counts_rows_not_pictures(tmp_path):
    writer = DatasetWriter(tmp_path)
    writer.record(picture(1), 0.0, (0, 0, 0), "move", "done")
    writer.begin(picture(2), 1.0, (0, 0, 0))  # killed before the action ended: a picture, no row
    writer._log.close()
    with DatasetWriter(tmp_path) as again:
        assert len(again) == 1
        again.record(picture(3), 2.0, (0, 0, 0), "move", "done")
        assert len(again) == 2


def test_every_writer_session_is_numbered_in_its_rows(tmp_path):
    write_three(tmp_path)
    with DatasetWriter(tmp_path) as writer:
        assert writer.session == 2
        writer.record(picture(200), 20.0, (0.0, 0.0, 0.0), "move", "done")
    records = read_dataset(tmp_path).records
    assert [r.session for r in records] == [1, 1, 1, 2]
    assert [r.seq for r in records] == [1, 2, 3, 4]  # seq numbers continue: only the session tells


def test_an_older_log_without_sessions_is_read_and_upgraded_when_appended_to(tmp_path):
    write_three(tmp_path)
    log = tmp_path / LOG_FILE
    lines = log.read_text().splitlines()
    legacy = [lines[0].rsplit(",", 1)[0]] + [line.rsplit(",", 1)[0] for line in lines[1:]]
    log.write_text("\n".join(legacy) + "\n")
    old = read_dataset(tmp_path).records
    assert [r.session for r in old] == [0, 0, 0] and [r.seq for r in old] == [1, 2, 3]
    with DatasetWriter(tmp_path) as writer:
        writer.record(picture(200), 20.0, (0.0, 0.0, 0.0), "move", "done")
    records = read_dataset(tmp_path).records
    assert records[:3] == old
    assert [r.session for r in records] == [0, 0, 0, 1]
    assert log.read_text().splitlines()[0].endswith(",outcome,session")

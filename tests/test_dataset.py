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


def test_bad_rows_are_reported_with_file_and_row(tmp_path):
    write_three(tmp_path)
    with open(tmp_path / LOG_FILE, "a", newline="") as handle:
        handle.write("4,11.0,pictures/000004.png,move\n")  # truncated
        csv.writer(handle).writerow([5, "x", "pictures/000001.png", "move", 0, 0, 0, "done"])
    (tmp_path / "pictures" / "000002.png").unlink()
    with pytest.raises(DatasetError, match=r"log.csv:3: picture .* missing"):
        read_dataset(tmp_path)
    seen = []
    dataset = read_dataset(tmp_path, on_bad="skip", report=seen.append)
    assert [r.seq for r in dataset.records] == [1, 3]
    assert len(seen) == 3
    assert "log.csv:5: expected 8 fields" in seen[1]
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

"""truth.csv: where the simulator says each picture was taken, written by every way
of recording on the simulator, and kept for earlier sessions when a dataset grows."""

import csv

import numpy as np
import pytest
from click.testing import CliRunner

from brain.commands.service import train
from brain.ground_truth import TRUTH_FILE, write_ground_truth
from memory.dataset import DatasetWriter, read_dataset


def _truth(folder):
    with open(folder / TRUTH_FILE, newline="") as handle:
        return {row["picture"]: (float(row["true_x_mm"]), float(row["true_y_mm"]), float(row["true_theta_deg"]))
                for row in csv.DictReader(handle)}


def _session(folder, timestamps):
    with DatasetWriter(folder) as writer:
        for t_s in timestamps:
            writer.record(np.zeros((12, 16, 3), np.uint8), t_s, (0.0, 0.0, 0.0), "move", "done")
        return writer.session


def test_a_sessions_truth_keeps_the_rows_earlier_sessions_wrote(tmp_path):
    folder = tmp_path / "dataset"
    first = _session(folder, [1.0, 4.0])
    write_ground_truth(folder, [(0.0, 0.0, 0.0, 0.0), (3.0, 500.0, 0.0, 0.0)], first)
    second = _session(folder, [1.0, 4.0])  # a new session's clock starts afresh
    write_ground_truth(folder, [(0.0, 1000.0, 2000.0, 90.0), (3.0, 1000.0, 2500.0, 90.0)], second)
    pictures = [r.picture for r in read_dataset(folder).records]
    truth = _truth(folder)
    assert [truth[p] for p in pictures] == [(0.0, 0.0, 0.0), (500.0, 0.0, 0.0),
                                            (1000.0, 2000.0, 90.0), (1000.0, 2500.0, 90.0)]


def test_a_garbled_truth_file_leaves_only_this_sessions_rows(tmp_path):
    folder = tmp_path / "dataset"
    _session(folder, [1.0])
    (folder / TRUTH_FILE).write_bytes(b"\xff\xfe not a truth file\n")
    second = _session(folder, [1.0])
    write_ground_truth(folder, [(0.0, 700.0, 800.0, 0.0)], second)
    assert list(_truth(folder).values()) == [(700.0, 800.0, 0.0)]


@pytest.mark.timeout(300)
def test_brain_train_on_the_simulator_writes_the_truth_of_every_session(tmp_path):
    config = tmp_path / "robot.yaml"
    config.write_text(f"robot: {{port: 'fakepioneer://truth'}}\n"
                      f"daemon: {{socket: '{tmp_path / 'sock'}', memory_log: '{tmp_path / 'memory.sqlite'}'}}\n")
    dataset = tmp_path / "dataset"
    for _ in range(2):
        result = CliRunner().invoke(train, ["--config", str(config), "--standalone", "--steps", "3",
                                            "--dataset", str(dataset)], catch_exceptions=False)
        assert result.exit_code == 0, result.output
    records = read_dataset(dataset).records
    truth = _truth(dataset)
    assert sorted(truth) == sorted(r.picture for r in records)
    first_of = {}
    for record in records:
        first_of.setdefault(record.session, truth[record.picture])
    assert len(first_of) == 2
    start = (500.0, 500.0, 0.0)  # the default world's first scenario start, where every session begins
    for pose in first_of.values():
        assert pose == pytest.approx(start, abs=1.0)

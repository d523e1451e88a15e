"""A training run killed with SIGKILL leaves a readable dataset, and the next run
appends to it: the picture is written before its log row, and every row is
flushed before the next action starts."""

import os
import signal
import subprocess
import sys
import time

import pytest

from memory.dataset import LOG_FILE, read_dataset


def brain(*args):
    return [sys.executable, "-c", "from brain.cli import main; main()", *args]


@pytest.mark.timeout(180)
def test_a_killed_training_run_leaves_a_dataset_a_restart_extends(tmp_path):
    config = tmp_path / "robot.yaml"
    config.write_text("robot: {port: 'fakepioneer://crash'}\n")
    dataset = tmp_path / "dataset"
    run = subprocess.Popen(brain("train", "--standalone", "--steps", "1000", "--dataset", str(dataset),
                                 "--config", str(config)),
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    log = dataset / LOG_FILE
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if log.exists() and len(log.read_text().splitlines()) > 8:
            break
        time.sleep(0.1)
    os.kill(run.pid, signal.SIGKILL)
    run.wait(10)
    before = read_dataset(dataset).records
    assert len(before) >= 8

    again = subprocess.run(brain("train", "--standalone", "--steps", "3", "--dataset", str(dataset),
                                 "--config", str(config)), capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    after = read_dataset(dataset).records
    assert after[: len(before)] == before
    assert len(after) >= len(before) + 3
    seqs = [r.seq for r in after]
    assert seqs == sorted(set(seqs))


@pytest.mark.timeout(180)
def test_a_training_the_camera_leaves_early_exits_non_zero_with_the_reason(tmp_path):
    import cv2
    import numpy as np

    camera = tmp_path / "camera"
    camera.mkdir()
    for i in range(3):  # three pictures, then the camera is quiet
        cv2.imwrite(str(camera / f"{i:03d}.png"), np.full((240, 320, 3), 60 * i, np.uint8))
    config = tmp_path / "robot.yaml"
    config.write_text(f"robot: {{port: 'fakepioneer://quiet'}}\n"
                      f"camera: {{source: 'folder:{camera}', stale_after_s: 3.0}}\n")
    dataset = tmp_path / "dataset"
    done = subprocess.run(brain("train", "--standalone", "--steps", "10", "--dataset", str(dataset),
                                "--config", str(config)), capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith(f"error: {dataset}: training stopped after ")
    assert "of 10 actions (stopped: no picture from the camera for 3 s)" in last
    assert len(read_dataset(dataset).records) < 10

"""``brain sim``: maps and views come out as PNGs, bad arguments as one line."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from memory.dataset import LABELS_FILE, read_dataset, read_labels
from brain.commands.sim import parse_pose, sim
from sim.errors import SimError

# The lead wires ``sim`` into the ``brain`` group; wire it here too to see what a
# user sees from the real entry point.
BRAIN_WITH_SIM = (
    "from brain.cli import cli, main\n"
    "from brain.commands.sim import sim\n"
    "cli.add_command(sim)\n"
    "main()\n"
)


def brain(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BRAIN_WITH_SIM, *args], capture_output=True, text=True, timeout=60)


def test_worlds_lists_the_shipped_worlds():
    result = CliRunner().invoke(sim, ["worlds"])
    assert result.exit_code == 0, result.output
    names = [line.split()[0] for line in result.output.splitlines()]
    assert "default" in names and "default-changed" in names


def test_map_writes_a_png_and_draws_the_robot_when_given_a_pose(tmp_path):
    runner = CliRunner()
    plain, with_robot = tmp_path / "plain.png", tmp_path / "robot.png"
    assert runner.invoke(sim, ["map", "-o", str(plain)]).exit_code == 0
    result = runner.invoke(sim, ["map", "--world", "default-people", "--pose", "2000,500,90", "-o", str(with_robot)])
    assert result.exit_code == 0, result.output
    a, b = cv2.imread(str(plain)), cv2.imread(str(with_robot))
    assert a is not None and b is not None and a.shape == b.shape and a.shape[2] == 3
    assert a.shape[0] > 400 and a.shape[1] > 400
    assert np.any(a != b)


def test_render_writes_the_camera_view(tmp_path):
    pytest.importorskip("sim.render")
    out = tmp_path / "view.png"
    result = CliRunner().invoke(sim, ["render", "--pose", "500,500,0", "-o", str(out), "--time", "3", "--seed", "1"])
    assert result.exit_code == 0, result.output
    image = cv2.imread(str(out))
    assert image.shape == (240, 320, 3)
    assert image.std() > 5  # a scene, not a blank


@pytest.mark.parametrize("text", ["2000,500", "a,b,c", "1,2,3,4", "1,nan,3", ""])
def test_bad_pose_strings_are_refused(text):
    with pytest.raises(SimError, match="--pose") as caught:
        parse_pose(text)
    assert "\n" not in str(caught.value)


def test_parse_pose_reads_millimetres_and_degrees():
    assert parse_pose(" 500, -250.5 ,90 ") == (500.0, -250.5, 90.0)


def test_a_bad_pose_is_one_line_from_the_brain_command(tmp_path):
    result = brain("sim", "map", "--pose", "500;500;0", "-o", str(tmp_path / "m.png"))
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0
    assert result.stderr.startswith("error: --pose '500;500;0': expected X,Y,THETA")


def test_a_bad_world_file_is_one_line_from_the_brain_command(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("base: default\nlights:\n  - {kind: ambient, intensity: lots}\n")
    result = brain("sim", "map", "--world", str(bad), "-o", str(tmp_path / "m.png"))
    assert result.returncode == 2
    assert result.stderr.strip() == f'error: {bad}:3: lights[0].intensity: expected a number >= 0, got "lots"'


def test_places_writes_a_labelled_dataset(tmp_path):
    pytest.importorskip("sim.render")
    out = tmp_path / "places"
    result = CliRunner().invoke(sim, ["places", "-o", str(out), "--per-place", "1", "--seed", "4"])
    assert result.exit_code == 0, result.output
    dataset = read_dataset(out)
    labels = read_labels(out / LABELS_FILE)
    assert len(dataset.records) == 14 and not dataset.problems
    assert {r.action for r in dataset.records} == {"none"} and {r.outcome for r in dataset.records} == {"done"}
    assert set(labels) == {r.picture for r in dataset.records}
    assert len(set(labels.values())) == 14
    again = CliRunner().invoke(sim, ["places", "-o", str(out), "--per-place", "1"])
    assert again.exit_code != 0 and isinstance(again.exception, SimError)


def test_frames_writes_a_montage_of_the_places(tmp_path):
    out = tmp_path / "frames.png"
    result = CliRunner().invoke(sim, ["frames", "--world", "office", "--place", "door-r1-view", "--place", "door-r2-view",
                                      "--place", "hall-sofa", "--columns", "2", "-o", str(out)])
    assert result.exit_code == 0, result.output
    image = cv2.imread(str(out))
    assert image.shape[1] > 2 * 320 and image.shape[0] > 2 * 240  # two rows of two
    assert "3 places" in result.output
    bad = CliRunner().invoke(sim, ["frames", "--world", "office", "--place", "nowhere", "-o", str(out)])
    assert bad.exit_code != 0 and "has no place 'nowhere'" in str(bad.exception)


def test_the_map_of_a_building_draws_thick_walls_and_floors(tmp_path):
    out = tmp_path / "office.png"
    assert CliRunner().invoke(sim, ["map", "--world", "office", "--scale", "40", "-o", str(out)]).exit_code == 0
    image = cv2.imread(str(out))
    assert image.shape[1] > 18 * 40 and (image == (70, 70, 70)).all(axis=2).sum() > 1000  # the walls, filled

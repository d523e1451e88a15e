"""A world given as a file works wherever a shipped one does: the robot starts at
a place of the chosen world, and `brain train --standalone --world` trains in it."""

from pathlib import Path

import pytest
from click.testing import CliRunner

from brain.commands.service import train
from brain.config import BrainConfig, ConfigError
from brain.worlds import with_world
from memory.dataset import read_dataset
from sim.errors import SimError

FLAT = """
name: flat
arena: [0, 0, 3000, 3000]
ceiling_height_mm: 2500
camera: {height_mm: 950, tilt_deg: 10, hfov_deg: 60}
surfaces:
  wall: {texture: brick, color_bgr: [60, 80, 150], scale_mm: 240}
  floor: {texture: carpet, color_bgr: [120, 120, 120]}
floor: floor
ceiling: wall
lights: [{kind: ambient, intensity: 0.9}]
walls:
  - {start: [0, 0], end: [3000, 0], height_mm: 2500, thickness_mm: 100, surface: wall}
  - {start: [3000, 0], end: [3000, 3000], height_mm: 2500, thickness_mm: 100, surface: wall}
  - {start: [3000, 3000], end: [0, 3000], height_mm: 2500, thickness_mm: 100, surface: wall}
  - {start: [0, 3000], end: [0, 0], height_mm: 2500, thickness_mm: 100, surface: wall}
places: {corner: [500, 500, 0], middle: [1500, 1500, 90], far: [2500, 2500, 180]}
scenarios: [{name: across, starts: [middle], goal: far}]
"""


@pytest.fixture
def flat(tmp_path) -> Path:
    path = tmp_path / "flat.yaml"
    path.write_text(FLAT)
    return path


def test_the_default_start_moves_to_the_chosen_worlds_start(flat):
    config = BrainConfig()
    assert with_world(config).sim.start == "scenario1-start-a"
    in_file = with_world(config, str(flat))
    assert in_file.sim.world == str(flat) and in_file.sim.start == "middle"  # its first scenario start
    office = with_world(config, "office")
    assert office.sim.start == "hall-entrance-west"  # its documented start
    assert with_world(office, "office-changed").sim.start == "hall-entrance-west"
    assert with_world(office, "default").sim.start == "scenario1-start-a"  # chosen for the office, not on purpose


def test_a_start_set_on_purpose_must_be_in_the_world(flat):
    config = BrainConfig().with_overrides(sim={"start": "corner"})
    assert with_world(config, str(flat)).sim.start == "corner"
    with pytest.raises(ConfigError, match="sim.start: no place 'corner' in world 'default'"):
        with_world(config)


def test_a_bad_world_is_one_line_before_anything_runs(tmp_path):
    with pytest.raises(SimError, match="no such world file"):
        with_world(BrainConfig(), str(tmp_path / "missing.yaml"))
    with pytest.raises(SimError, match="unknown world 'offfice'"):
        with_world(BrainConfig(), "offfice")
    real = BrainConfig().with_overrides(robot={"port": "/dev/ttyS0"})
    with pytest.raises(ConfigError, match="needs the simulator"):
        with_world(real, "office")


@pytest.mark.timeout(300)
def test_train_standalone_in_a_world_file(tmp_path, flat):
    config = tmp_path / "robot.yaml"
    config.write_text(f"robot: {{port: 'fakepioneer://train-world'}}\n"
                      f"daemon: {{socket: '{tmp_path / 'sock'}', memory_log: '{tmp_path / 'memory.sqlite'}'}}\n")
    dataset = tmp_path / "dataset"
    result = CliRunner().invoke(train, ["--config", str(config), "--standalone", "--steps", "4",
                                        "--dataset", str(dataset), "--world", str(flat)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "recorded 4 actions" in result.output
    assert len(read_dataset(dataset).records) >= 4


def test_train_world_needs_standalone(flat):
    result = CliRunner().invoke(train, ["--world", str(flat)])
    assert result.exit_code == 2 and "--world needs --standalone" in result.output

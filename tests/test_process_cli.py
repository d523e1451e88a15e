"""``brain process`` on tiny datasets of a 2 x 2 grid seen by a 64 x 48 camera and
driven with compass actions (neither the Pioneer's camera nor its actions)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from brain.commands.process import process
from brain.extraction import FeatureExtractor
from brain.learning.errors import LearningError
from brain.model_store import load_model
from brain.learning.navigator import Navigator
from brain.learning.phog import PhogSettings
from brain.learning.states import count_lattice_poses
from brain.processing import explored_lattice_poses
from memory.dataset import DatasetError, DatasetWriter, read_dataset

MOVES = {"north": (0, 1), "south": (0, -1), "east": (1, 0), "west": (-1, 0)}
PLACE_ANGLES_DEG = [0.0, 45.0, 90.0, 135.0]  # place = y * 2 + x


def place_picture(place: int, rng: np.random.Generator) -> np.ndarray:
    ys, xs = np.mgrid[0:48, 0:64]
    direction = np.deg2rad(PLACE_ANGLES_DEG[place] + rng.uniform(-3, 3))
    phase = (xs * np.cos(direction) + ys * np.sin(direction)) / 5.0 + rng.uniform(0, 2 * np.pi)
    grey = (np.sin(phase) > 0) * 170.0 + 40 + rng.normal(0, 5, xs.shape)
    return cv2.cvtColor(np.clip(grey, 0, 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)


def record_walk(folder, steps, seed, crash_after=None, bump_every=None):
    """A random compass walk; ``crash_after``: a picture whose row was never written
    (the process died mid-action); ``bump_every``: an enforced obstacle escape."""
    rng = np.random.default_rng(seed)
    x = y = 0
    with DatasetWriter(folder) as writer:
        for i in range(steps):
            picture = place_picture(y * 2 + x, rng)
            if i == crash_after:
                writer.begin(picture, float(i), (0.0, 0.0, 0.0))
                continue
            if bump_every and i % bump_every == bump_every - 1:
                writer.record(picture, float(i), (0.0, 0.0, 0.0), "obstacle", "done")
                continue
            action = list(MOVES)[rng.integers(4)]
            writer.record(picture, float(i), (x * 500.0, y * 500.0, 0.0), action, "done")
            dx, dy = MOVES[action]
            x, y = min(max(x + dx, 0), 1), min(max(y + dy, 0), 1)


@pytest.fixture()
def two_days(tmp_path):
    record_walk(tmp_path / "day1", 30, seed=1, bump_every=7)
    record_walk(tmp_path / "day2", 20, seed=2, crash_after=10)
    return tmp_path / "day1", tmp_path / "day2"


def hand_counted(model, folders):
    """C(s, a, s') recounted from the pictures with the model's own states."""
    extractor = FeatureExtractor(model.settings, cache_dir=None, workers=1)
    expected = np.zeros((model.counts.n_actions * model.n_states, model.n_states))
    for folder in folders:
        records = read_dataset(folder).records
        states = model.quantizer.assign(extractor.extract(records))
        for now, then, s, s2 in zip(records, records[1:], states, states[1:]):
            if then.seq == now.seq + 1 and then.session == now.session:
                expected[model.counts.action_index(now.action) * model.n_states + s, s2] += 1
    return expected


def test_process_writes_a_model_the_navigator_loads(two_days, tmp_path):
    model_folder = tmp_path / "model"
    result = CliRunner().invoke(process, [*map(str, two_days), "-o", str(model_folder),
                                          "--method", "kmeans", "--clusters", "4", "--seed", "3"])
    assert result.exit_code == 0, result.output
    # 49 rows; day1: 29 steps, day2: 19 rows of which one follows the crash gap
    assert "pictures     49" in result.output
    assert "states       4" in result.output
    assert "transitions  46 over 5 actions" in result.output
    assert "obstacle (enforced)" in result.output
    model = load_model(model_folder, expected_settings=PhogSettings())
    assert model.enforced_actions == ("obstacle",)
    assert sorted(model.selectable_actions) == sorted(MOVES)
    assert np.array_equal(model.counts.stacked_counts().toarray(), hand_counted(model, two_days))
    assert [d["rows"] for d in model.provenance["datasets"]] == [30, 19]
    assert model.clustering["method"] == "kmeans"
    navigator = Navigator(load_model(model_folder), epsilon=0.0, rng=np.random.default_rng(0))
    navigator.set_goal_picture(place_picture(3, np.random.default_rng(9)))
    navigator.observe(place_picture(0, np.random.default_rng(10)))
    assert navigator.next_action().name in MOVES


def test_a_restart_inside_a_dataset_is_a_boundary_no_transition_crosses(tmp_path):
    from brain.model_store import load_pose_model

    day1, day2 = tmp_path / "day1", tmp_path / "day2"
    record_walk(day1, 12, seed=1)
    record_walk(day1, 12, seed=4)  # the brain restarted at the start place: seq continues 13..24
    record_walk(day2, 10, seed=2)
    records = read_dataset(day1).records
    assert [r.seq for r in records] == list(range(1, 25))
    assert [r.session for r in records] == [1] * 12 + [2] * 12
    result = CliRunner().invoke(process, [str(day1), str(day2), "-o", str(tmp_path / "model"),
                                          "--method", "kmeans", "--clusters", "4", "--seed", "3"],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "transitions  31 over" in result.output, result.output  # 11 + 11 + 9: none from row 12 to row 13
    model = load_model(tmp_path / "model", expected_settings=PhogSettings())
    assert np.array_equal(model.counts.stacked_counts().toarray(), hand_counted(model, (day1, day2)))
    pose_model = load_pose_model(tmp_path / "model")
    assert pose_model.provenance["segments"] == 3  # day1 before and after the restart, day2
    closed, refused = pose_model.provenance["loops_closed"], pose_model.provenance["loops_refused"]
    assert f"({closed} loops closed by a vote, {refused} votes refused" in result.output, result.output


def test_auto_cluster_count_from_area_and_step(two_days, tmp_path):
    result = CliRunner().invoke(process, [str(two_days[0]), "-o", str(tmp_path / "m"),
                                          "--method", "kmeans", "--area-m2", "1",
                                          "--step-mm", "500"])
    assert result.exit_code == 0, result.output
    # 1 m^2 / (0.5 m)^2 x 4 headings
    assert "states       16" in result.output
    # the thesis arena's 16 m^2 / (0.5 m)^2 x 4 = 256 is more than this day has
    thesis = CliRunner().invoke(process, [str(two_days[0]), "-o", str(tmp_path / "m2"), "--area-m2", "16"])
    assert isinstance(thesis.exception, LearningError)
    assert "256 states asked for" in str(thesis.exception)


def test_auto_cluster_count_from_the_explored_extent(two_days, tmp_path):
    """Without --area-m2 the states are the cells x headings the data stands on,
    by the pose map (else by odometry), at most a quarter of the pictures."""
    day = read_dataset(two_days[0])
    explored, source = explored_lattice_poses([day], 500.0)
    assert source == "odometry"
    poses = np.array([(r.odom_x_mm, r.odom_y_mm, np.radians(r.odom_theta_deg)) for r in day.records])
    assert explored == count_lattice_poses(poses, 500.0) >= 2
    default = CliRunner().invoke(process, [str(two_days[0]), "-o", str(tmp_path / "m"), "--method", "kmeans",
                                           "--no-pose-map"], catch_exceptions=False)
    assert default.exit_code == 0, default.output
    states = min(explored, len(day.records) // 4)
    assert f"states       {states} " in default.output and "states from  " in default.output
    assert load_model(tmp_path / "m", expected_settings=PhogSettings()).clustering["clusters_from"][
        "explored_poses"] == states


def test_lattice_poses_count_cells_and_headings():
    turn = np.pi / 2
    poses = [(0, 0, 0), (40, -30, 0.1), (0, 0, turn), (500, 0, 0), (510, 20, 2 * np.pi), (1000, 0, -turn)]
    assert count_lattice_poses(np.array(poses, dtype=float), 500.0) == 4
    assert count_lattice_poses(np.array(poses, dtype=float), 2000.0) == 3
    assert count_lattice_poses(np.zeros((0, 3)), 500.0) == 0


def test_too_many_clusters_for_the_pictures(two_days, tmp_path):
    result = CliRunner().invoke(process, [str(two_days[1]), "-o", str(tmp_path / "m"),
                                          "--clusters", "500"])
    assert isinstance(result.exception, LearningError)
    assert "only 19 usable pictures" in str(result.exception)


def test_a_corrupt_picture_stops_or_is_skipped(two_days, tmp_path):
    day1 = two_days[0]
    (day1 / "pictures" / "000005.png").write_bytes(b"not a png")
    stopped = CliRunner().invoke(process, [str(day1), "-o", str(tmp_path / "m"),
                                           "--method", "kmeans", "--clusters", "4"])
    assert isinstance(stopped.exception, DatasetError)
    message = str(stopped.exception)
    assert "log.csv:6" in message and "000005.png" in message and "\n" not in message
    skipped = CliRunner().invoke(process, [str(day1), "-o", str(tmp_path / "m"), "--method",
                                           "kmeans", "--clusters", "4", "--on-bad", "skip"])
    assert skipped.exit_code == 0, skipped.output
    assert "skipped:" in skipped.output and "000005.png" in skipped.output
    assert "pictures     29 (1 skipped)" in skipped.output
    # the steps into and out of the bad picture are gone
    assert "transitions  27 over" in skipped.output


def test_process_builds_a_pose_map_and_map_show_draws_it(tmp_path):
    from brain.commands.mapview import map_group
    from brain.model_store import load_pose_model

    record_walk(tmp_path / "day1", 60, seed=1)
    result = CliRunner().invoke(process, [str(tmp_path / "day1"), "-o", str(tmp_path / "model"),
                                          "--clusters", "4"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "pose map" in result.output
    model = load_pose_model(tmp_path / "model")
    assert len(model.poses) == 60 and model.actions[:1] != []
    shown = CliRunner().invoke(map_group, ["show", str(tmp_path / "model"), "-o", str(tmp_path / "map.png")],
                               catch_exceptions=False)
    assert shown.exit_code == 0, shown.output
    assert "no ground truth" in shown.output
    assert cv2.imread(str(tmp_path / "map.png")) is not None


def test_process_without_the_pose_map_writes_none(tmp_path):
    from brain.model_store import has_pose_model

    record_walk(tmp_path / "day1", 30, seed=2)
    result = CliRunner().invoke(process, [str(tmp_path / "day1"), "-o", str(tmp_path / "model"),
                                          "--clusters", "4", "--no-pose-map"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert not has_pose_model(tmp_path / "model")


def test_the_config_chooses_the_navigator(tmp_path):
    from brain.config import BrainConfig, ConfigError
    from brain.learning.pose_navigator import PoseNavigator
    from brain.navigators import open_navigator

    record_walk(tmp_path / "day1", 40, seed=3)
    CliRunner().invoke(process, [str(tmp_path / "day1"), "-o", str(tmp_path / "both"), "--clusters", "4"],
                       catch_exceptions=False)
    CliRunner().invoke(process, [str(tmp_path / "day1"), "-o", str(tmp_path / "clusters-only"), "--clusters", "4",
                                 "--no-pose-map"], catch_exceptions=False)
    config = BrainConfig()
    assert isinstance(open_navigator(config, tmp_path / "both"), PoseNavigator)
    assert isinstance(open_navigator(config.with_overrides(navigation={"navigator": "clusters"}),
                                     tmp_path / "clusters-only"), Navigator)
    with pytest.raises(LearningError, match="no pose map"):
        open_navigator(config, tmp_path / "clusters-only")
    with pytest.raises(ConfigError, match="clusters"):
        open_navigator(config, tmp_path / "both", planner="policy-iteration")


def test_a_pose_map_whose_feature_settings_were_changed_names_its_folder_and_the_settings(tmp_path):
    import json

    from brain.learning.errors import ModelMismatchError
    from brain.model_store import POSE_MODEL_FILE, load_pose_model

    record_walk(tmp_path / "day1", 30, seed=3)
    CliRunner().invoke(process, [str(tmp_path / "day1"), "-o", str(tmp_path / "model"), "--clusters", "4"],
                       catch_exceptions=False)
    path = tmp_path / "model" / POSE_MODEL_FILE
    description = json.loads(path.read_text())
    description["appearance"]["phog"]["pyramid_levels"] = 2
    path.write_text(json.dumps(description))
    with pytest.raises(ModelMismatchError, match=rf"^{tmp_path / 'model'}: posemap.json says feature settings "
                                                 r"bins=8, pyramid_levels=2, .* the vectors fit pyramid_levels=3"):
        load_pose_model(tmp_path / "model")


@pytest.fixture()
def small_model(tmp_path):
    record_walk(tmp_path / "day1", 30, seed=5)
    result = CliRunner().invoke(process, [str(tmp_path / "day1"), "-o", str(tmp_path / "model"), "--clusters", "4"],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return tmp_path / "model"


def test_a_goal_picture_of_another_size_is_refused_in_one_line_naming_both_sizes(small_model, tmp_path):
    import subprocess
    import sys

    goal = tmp_path / "goal.png"
    cv2.imwrite(str(goal), np.zeros((4, 4, 3), np.uint8))
    done = subprocess.run([sys.executable, "-c", "from brain.cli import main; main()", "navigate", "--standalone",
                           "--goal", str(goal), "--model", str(small_model)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"error: {goal}: the goal picture is 4 x 4 px but the model {small_model} was learnt from 64 x 48 px "
        f"pictures; take it with the training camera or scale it to 64 x 48"]


def test_a_larger_goal_picture_of_the_same_shape_is_scaled_down_with_a_notice(small_model, tmp_path):
    import json

    from brain.errors import GoalPictureError
    from brain.model_store import MODEL_FILE, POSE_MODEL_FILE
    from brain.navigators import load_goal_picture

    picture = place_picture(2, np.random.default_rng(4))
    cv2.imwrite(str(tmp_path / "same.png"), picture)
    cv2.imwrite(str(tmp_path / "large.png"), cv2.resize(picture, (128, 96)))
    cv2.imwrite(str(tmp_path / "wide.png"), cv2.resize(picture, (128, 48)))
    image, notice = load_goal_picture(tmp_path / "same.png", small_model)
    assert image.shape == (48, 64, 3) and notice is None
    image, notice = load_goal_picture(tmp_path / "large.png", small_model)
    assert image.shape == (48, 64, 3)
    assert notice == f"{tmp_path / 'large.png'}: the goal picture is 128 x 96 px, the model's pictures 64 x 48 px: " \
                     f"scaled down to 64 x 48"
    with pytest.raises(GoalPictureError, match="is 128 x 48 px but the model .* 64 x 48 px pictures"):
        load_goal_picture(tmp_path / "wide.png", small_model)
    for name in (MODEL_FILE, POSE_MODEL_FILE):  # a model from before the size was recorded
        path = small_model / name
        description = json.loads(path.read_text())
        del description["provenance"]["picture_size_px"]
        path.write_text(json.dumps(description))
    with pytest.raises(GoalPictureError, match="64 x 48 px pictures"):  # read from its dataset's pictures
        load_goal_picture(tmp_path / "wide.png", small_model)


def test_the_daemon_refuses_a_goal_picture_of_another_size_naming_both(small_model, tmp_path):
    from brain.config import BrainConfig
    from brain.daemon import BrainDaemon, QueuedCommand
    from brain.session import RobotSession

    goal = tmp_path / "goal.png"
    cv2.imwrite(str(goal), np.zeros((480, 640, 3), np.uint8)[:, :600])
    config = BrainConfig()
    daemon = BrainDaemon(config, session=RobotSession(config))
    command = QueuedCommand({"command": "navigate", "goal": str(goal), "model": str(small_model)})
    daemon._commands.put(command)
    daemon._drain_commands()
    assert command.reply["ok"] is False
    assert command.reply["error"].startswith(f"{goal}: the goal picture is 600 x 480 px but the model "
                                             f"{small_model} was learnt from 64 x 48 px pictures")


def test_the_feature_cache_is_on_by_default_beside_the_model(tmp_path):
    record_walk(tmp_path / "data" / "day", 12, seed=3)
    model_folder = tmp_path / "models" / "first"
    result = CliRunner().invoke(process, [str(tmp_path / "data" / "day"), "-o", str(model_folder),
                                          "--clusters", "4", "--workers", "1", "--no-pose-map"])
    assert result.exit_code == 0, result.output
    cache = tmp_path / "models" / "features-cache"
    assert cache.is_dir() and any(cache.rglob("*"))

    other = tmp_path / "elsewhere" / "second"
    result = CliRunner().invoke(process, [str(tmp_path / "data" / "day"), "-o", str(other), "--clusters", "4",
                                          "--workers", "1", "--no-pose-map", "--no-cache"])
    assert result.exit_code == 0, result.output
    assert not (tmp_path / "elsewhere" / "features-cache").exists()

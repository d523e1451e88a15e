"""The experiment command behind `brain demo`, shrunk: a short wander, processing,
every scenario start once per planner, the tables, the trail pictures and the JSON."""

import json

import click
import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from brain.commands.demo import benchmark


@pytest.mark.timeout(300)
def test_benchmark_navigation_end_to_end(tmp_path):
    config = tmp_path / "robot.yaml"
    config.write_text("robot: {port: 'fakepioneer://demo-cli'}\nnavigation: {max_actions: 6}\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(benchmark, [
        "navigation", "--config", str(config), "--steps", "60", "--runs", "1", "--out", str(out),
        "--method", "kmeans", "--json", str(tmp_path / "summary.json"), "--workers", "1",
    ], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "Value Iteration with NG" in result.output and "Random Search" in result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["totals"]) == {"pose-map", "value-iteration", "random", "oracle"}
    assert summary["pose_map"]["placed"] > 0 and summary["pose_map"]["ate_rmse_mm"] >= 0
    runs = json.loads((out / "results.json").read_text())["runs"]
    assert len(runs) == 16  # 4 scenario starts x 4 methods x 1 run
    assert all(r["actions"] <= 6 for r in runs)
    for r in runs:  # the belief's error at every picture, for the methods that localize on the pose map
        assert "beliefs" not in r
        assert len(r["belief_error_mm"]) == (len(r["localized"]) if r["method"] == "pose-map" else 0)
        assert all((e <= 500.0) >= ok for e, ok in zip(r["belief_error_mm"], r["localized"]))
        # every action reported to the navigator and how it ended; the enforced back-offs are no chosen action
        assert sum(not step.startswith("obstacle:") for step in r["steps"]) == r["actions"]
        assert all(step.partition(":")[2] in ("done", "stalled", "obstacle", "timeout") for step in r["steps"])
    trails = sorted((out / "trails").glob("*.png"))
    assert len(trails) == 16 and cv2.imread(str(trails[0])) is not None
    assert (out / "dataset" / "truth.csv").exists()
    assert "Scoreboard" in result.output and "median shortest path" in result.output
    assert [row["method"] for row in summary["scoreboard"]] == ["pose-map", "value-iteration", "random", "oracle"]
    assert all(n is not None and n > 0 for n in summary["shortest_actions"].values())
    assert "training (frontier)" not in result.output  # no progress bars off a terminal

    # the processed model again, without training or processing
    again = CliRunner().invoke(benchmark, [
        "navigation", "--config", str(config), "--runs", "1", "--out", str(tmp_path / "again"),
        "--model", str(out / "model"), "--planner", "random", "--planner", "oracle", "--planner", "pose-map",
        "--workers", "2",
    ], catch_exceptions=False)
    assert again.exit_code == 0, again.output
    assert "trained:" not in again.output and "processed:" not in again.output
    rerun = json.loads((tmp_path / "again" / "results.json").read_text())
    assert rerun["model"] == str(out / "model") and len(rerun["runs"]) == 12

    # every (start, run) has its own seeded world: a method's runs do not depend on
    # which methods ran before it (here in another order, without value iteration,
    # spread over two worker processes)
    def runs_of(results, method):
        return [(r["start"], r["actions"], r["reason"], r["final_error_mm"], round(r["time_s"], 3))
                for r in results if r["method"] == method]

    for method in ("random", "oracle", "pose-map"):
        assert runs_of(rerun["runs"], method) == runs_of(runs, method)

    # the map from the simulator's truth: the same dataset, every picture where it was taken
    truthful = CliRunner().invoke(benchmark, [
        "navigation", "--config", str(config), "--runs", "1", "--out", str(tmp_path / "truthful"),
        "--dataset", str(out / "dataset"), "--planner", "oracle", "--method", "kmeans", "--map-from-truth",
        "--map-option", "window=25",
        "--json", str(tmp_path / "truthful.json"), "--workers", "1",
    ], catch_exceptions=False)
    assert truthful.exit_code == 0, truthful.output
    assert "made from the simulator's truth" in truthful.output
    mapped = json.loads((tmp_path / "truthful.json").read_text())["pose_map"]
    assert mapped["map_from"] == "truth" and mapped["placed"] == summary["pose_map"]["placed"]
    assert mapped["ate_rmse_mm"] < 1e-6 and summary["pose_map"]["ate_rmse_mm"] > 1.0
    from brain.model_store import load_pose_model
    assert load_pose_model(tmp_path / "truthful" / "model").map_settings.window == 25

    refused = CliRunner().invoke(benchmark, [
        "navigation", "--config", str(config), "--out", str(tmp_path / "refused"), "--model", str(out / "model"),
        "--map-from-truth"])
    assert refused.exit_code == 2 and "--map-from-truth or --map-option with --model" in refused.output

    # a model whose pictures' truth cannot be found (run from elsewhere than where it was made): the oracle
    # cannot run, and says so before any navigation
    (out / "dataset" / "truth.csv").rename(tmp_path / "truth.csv")
    blind = CliRunner().invoke(benchmark, [
        "navigation", "--config", str(config), "--runs", "1", "--out", str(tmp_path / "blind"),
        "--model", str(out / "model"), "--planner", "oracle", "--workers", "1"])
    assert type(blind.exception).__name__ == "LearningError"
    assert "the oracle row needs the simulator's truth" in str(blind.exception)
    assert not (tmp_path / "blind" / "results.json").exists()

    # training again into the same folder starts an empty dataset, so the same seed prints the same table
    # (a recorder appends: a second demo once trained on twice the pictures); one the simulator did not
    # record (no truth.csv beside) is never deleted
    rows = (out / "dataset" / "log.csv").read_text().count("\n")
    again_args = ["navigation", "--config", str(config), "--steps", "60", "--runs", "1", "--out", str(out),
                  "--method", "kmeans", "--planner", "random", "--workers", "1"]
    kept = CliRunner().invoke(benchmark, again_args)
    assert type(kept.exception).__name__ == "DatasetError" and "did not record" in str(kept.exception)
    assert str(out / "dataset") in str(kept.exception)
    assert (out / "dataset" / "log.csv").read_text().count("\n") == rows
    (tmp_path / "truth.csv").rename(out / "dataset" / "truth.csv")
    anew = CliRunner().invoke(benchmark, again_args, catch_exceptions=False)
    assert anew.exit_code == 0, anew.output
    assert "an earlier simulated run's dataset, replaced" in anew.output
    assert (out / "dataset" / "log.csv").read_text().count("\n") == rows
    replayed = json.loads((out / "results.json").read_text())["runs"]
    assert runs_of(replayed, "random") == runs_of(runs, "random")


def test_map_options_are_read_as_their_settings_types():
    from brain.commands.demo import _map_options

    assert _map_options(["global_guess=false", "window=30", "gate_mm=800"]) == \
        {"global_guess": False, "window": 30, "gate_mm": 800.0}
    for bad in ("nonsense=1", "window=thirty", "global_guess=maybe"):
        with pytest.raises(click.BadParameter, match="is not a pose-map setting|expected"):
            _map_options([bad])


def test_a_map_from_the_truth_needs_a_dataset_with_truth(tmp_path):
    from brain.learning.errors import LearningError
    from brain.map_report import truth_as_map

    (tmp_path / "day" / "pictures").mkdir(parents=True)
    with pytest.raises(LearningError, match="no truth.csv beside the dataset"):
        truth_as_map(None, [str(tmp_path / "day" / "pictures" / f"{k:06d}.png") for k in range(5)])
    (tmp_path / "day" / "truth.csv").write_text(
        "picture,true_x_mm,true_y_mm,true_theta_deg\n" +
        "".join(f"pictures/{k:06d}.png,{100.0 * k},{-50.0 * k},90.0\n" for k in range(4)))
    result = truth_as_map(None, [str(tmp_path / "day" / "pictures" / f"{k:06d}.png") for k in range(5)])
    assert result.placed.tolist() == [True, True, True, True, False]
    assert result.poses[3].tolist() == pytest.approx([300.0, -150.0, np.pi / 2])
    assert len(result.loop_closures) == 0

"""The experiment command behind `brain demo`, shrunk: a short wander, processing,
every scenario start once per planner, the tables, the trail pictures and the JSON."""

import json

import cv2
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

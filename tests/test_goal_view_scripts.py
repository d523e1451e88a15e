"""The two scripts that look at navigation near a goal: ``goal_views`` (today's
picture against the goal picture, offline) and ``compare_runs`` (two benchmarks,
run by run)."""

from __future__ import annotations

import json
import sys

import pytest

from tests.scripts import loaded_script


def _run(method, scenario, run, success, reached, actions, error_mm):
    return {"method": method, "scenario": scenario, "start": f"{scenario}-start", "run": run, "success": success,
            "reached": reached, "actions": actions, "final_error_mm": error_mm}


def test_compare_runs_prints_the_runs_a_change_fixed_and_broke(tmp_path, capsys, monkeypatch):
    before = [_run("pose-map", "s1", 0, True, True, 12, 100.0), _run("pose-map", "s1", 1, False, True, 9, 600.0),
              _run("pose-map", "s1", 2, True, True, 20, 300.0), _run("random", "s1", 0, False, False, 100, 2000.0)]
    after = [_run("pose-map", "s1", 0, True, True, 12, 100.0), _run("pose-map", "s1", 1, True, True, 15, 80.0),
             _run("pose-map", "s1", 2, False, False, 100, 900.0), _run("random", "s1", 0, True, True, 40, 100.0)]
    (tmp_path / "a.json").write_text(json.dumps({"runs": before}))
    (tmp_path / "b.json").write_text(json.dumps({"runs": after}))
    with loaded_script("compare_runs") as script:
        monkeypatch.setattr(sys, "argv", ["compare_runs", str(tmp_path / "a.json"), str(tmp_path / "b.json")])
        script.main()
    lines = capsys.readouterr().out.splitlines()
    assert lines == ["s1 s1-start run 1: false stop after 9 actions, 600 mm -> arrived after 15, 80 mm",
                     "s1 s1-start run 2: arrived after 20 actions, 300 mm -> gave up after 100, 900 mm",
                     "3 runs: arrived 2 -> 2 (1 fixed, 1 broken), false stops 1 -> 0"]


def test_compare_runs_refuses_a_file_that_is_no_benchmark_in_one_line(tmp_path, monkeypatch):
    (tmp_path / "a.json").write_text("{not json")
    with loaded_script("compare_runs") as script:
        monkeypatch.setattr(sys, "argv", ["compare_runs", str(tmp_path / "a.json"), str(tmp_path / "a.json")])
        with pytest.raises(SystemExit) as stop:
            script.main()
    assert str(stop.value).startswith(f"error: {tmp_path / 'a.json'}: not a benchmark's results.json")


def test_goal_views_measures_each_picture_against_its_goal_picture():
    with loaded_script("goal_views") as script:
        rows = script.views("default", 2, 5)
    assert {r["goal"] for r in rows} == {"scenario1-goal", "scenario2-goal", "scenario3-goal"}
    for row in rows:
        assert row["shared"] >= 0 and abs(row["turned_deg"]) <= 15.0 and abs(row["along_mm"]) <= 100.0
        if "turn_error_deg" in row:
            assert abs(row["turn_error_deg"]) < 45.0 and "aside_cue_deg" in row
    assert script.views("default", 2, 5) == rows  # seeded


def test_place_days_bins_pictures_by_their_best_compass_distance():
    rows = [{"compass": 0.15, "first_right": True, "weight_right": 0.9},
            {"compass": 0.18, "first_right": False, "weight_right": 0.5},
            {"compass": 0.62, "first_right": False, "weight_right": 0.1}]
    with loaded_script("place_days") as script:
        bins = script.by_compass(rows)
    assert [(b["from"], b["to"], b["pictures"]) for b in bins] == [(0.1, 0.2, 2), (0.6, 0.7, 1)]
    assert bins[0]["first_right"] == 0.5 and bins[0]["weight_right"] == pytest.approx(0.7)
    assert bins[1]["first_right"] == 0.0


def test_place_days_sums_up_where_goal_pictures_were_placed():
    rows = [{"placed": True, "first_right": True, "any_right": True, "unverified": False},
            {"placed": True, "first_right": False, "any_right": True, "unverified": False},
            {"placed": True, "first_right": False, "any_right": False, "unverified": True},
            {"placed": False, "first_right": False, "any_right": False, "unverified": False}]
    with loaded_script("place_days") as script:
        summary = script.goal_summary(rows)
    assert summary == {"placed": 0.75, "first_right": 0.25, "any_right": 0.5, "unverified": 0.25}

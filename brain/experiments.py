"""The thesis's experiments on the simulator (sections 5.3-5.4): train by wandering,
process, then navigate the three scenarios with the learned model and with random
search, and tell the results the way tables 4 and 5 do.

Success is reported twice, because both matter: the brain's own "goal reached"
(it localized the goal's state and stopped, as in the thesis) and whether the
robot really stands at the goal (ground truth from the simulator, within a step
and 45 degrees). The ground truth is read here, by the experimenter, never by the
brain.

The pieces live beside this file: ``brain.training`` (wander and record),
``brain.navigation_run`` (one run and the experimenter's navigators),
``brain.experiment_results`` (tables, totals, trails, results.json); this module
holds the whole run (``run_experiment``) and re-exports the pieces' names.
"""

from __future__ import annotations

import shutil
import sys
import time
from contextlib import nullcontext
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

from brain.config import BrainConfig
from brain.learning.errors import LearningError
from brain.experiment_results import (METHOD_LABELS, method_totals, results_table, wilson_interval,
                                      write_results_json, write_trails)
from brain.navigation_run import (AT_GOAL_DEG, AT_GOAL_MM, OracleNavigator, RunResult, TrackedNavigator,
                                  navigate_once, pose_error, scenario_runs)
from brain.session import RobotSession
from brain.ground_truth import true_pose_at, write_ground_truth
from brain.training import train
from memory.dataset import DatasetError

__all__ = ["AT_GOAL_DEG", "AT_GOAL_MM", "METHOD_LABELS", "ExperimentConsole", "OracleNavigator", "RunResult",
           "TrackedNavigator", "method_totals", "missing_pose_map", "navigate_once", "pose_error", "results_table",
           "run_experiment", "scenario_runs", "train", "true_pose_at", "wilson_interval", "write_ground_truth",
           "write_results_json", "write_trails"]


def _no_progress(label: str, total: int):
    return nullcontext(lambda n_steps, item_line=None: None)


@dataclass(frozen=True)
class ExperimentConsole:
    """Where an experiment tells what it does: ``show`` the results (tables, the
    scoreboard), ``note`` how it goes (one line each), ``progress(label, total)`` a
    context manager whose value is advance(n_steps, item_line=None)."""

    show: Callable[[str], None] = print
    note: Callable[[str], None] = lambda message: print(message, file=sys.stderr)
    progress: Callable = _no_progress


def missing_pose_map(model: Path, methods: list[str]) -> bool:
    """A processed model folder without the pose map that ``methods`` need."""
    from brain.model_store import has_pose_model

    return bool({"pose-map", "oracle"} & set(methods)) and not has_pose_model(model)


def run_experiment(config: BrainConfig, out: Path, steps: int, runs: int, methods: list[str],
                   test_world: str | None, clusters: str, method: str, pca: int, seed: int,
                   dataset: Path | None = None, goal_tolerance: float = 0.0,
                   pose_options: dict | None = None, model: Path | None = None,
                   console: ExperimentConsole = ExperimentConsole(), workers: int = 1,
                   map_from_truth: bool = False, map_options: dict | None = None) -> dict:
    """Train (unless ``dataset`` or ``model`` is given: reuse it), process (unless
    ``model`` is given), navigate every scenario ``runs`` times per planner in
    ``methods`` (in ``workers`` processes, each a fixed share of the runs:
    ``brain.navigation_pool``); show the tables and the scoreboard on ``console``.
    ``map_from_truth``: the pose map is where the simulator says the pictures were
    taken (``map_report.truth_as_map``), the ceiling of mapping; ``map_options``:
    ``MapSettings`` fields the pose map is built with."""
    from brain.learning.states import estimate_cluster_count
    from brain.map_report import describe_pose_map, map_truth, truth_as_map, truth_frame
    from brain.processing import ProcessOptions, ProcessSummary, build_model
    from brain.model_store import save_model, save_pose_model
    from brain.learning.pose_map import MapSettings
    from brain.processing import PoseMapOptions, build_pose_model
    from memory.dataset import read_datasets

    pose_options = dict(pose_options or {})
    out.mkdir(parents=True, exist_ok=True)
    if model is not None:
        return _navigate(config, out, steps, runs, methods, test_world, clusters, method, seed, goal_tolerance,
                         pose_options, Path(model), {}, _load_built(Path(model), methods, console),
                         {"model": str(model)}, console, workers)
    model_folder = out / "model"
    timings = {}

    began = time.perf_counter()
    if dataset is None:
        dataset = out / "dataset"
        _start_afresh(dataset, console)
        with RobotSession(config) as session:
            with console.progress(f"training ({config.training.explore})", steps) as advance:
                train(session, steps, dataset, advance)
            timings["train_s"] = time.perf_counter() - began
            console.note(f"trained: {steps} actions in {session.clock.now():.0f} s of robot time "
                         f"({timings['train_s']:.0f} s real)")

    began = time.perf_counter()
    datasets = read_datasets([dataset], on_bad="skip", report=console.note)
    n_clusters = None if clusters == "auto" else int(clusters)
    pictures = sum(len(d.records) for d in datasets)
    estimate = estimate_cluster_count(config.processing.arena_m2 * 1e6, config.training.step_mm)
    if n_clusters is None and estimate > pictures // 8:
        n_clusters = max(2, pictures // 8)
        console.note(f"{pictures} pictures are too few for {estimate} states (area / step^2 x 4): "
                     f"using {n_clusters}; train longer for the thesis's estimate")
    options = ProcessOptions(method=method, clusters=n_clusters,
                             pca=pca or None, seed=seed, area_m2=config.processing.arena_m2,
                             step_mm=config.training.step_mm, on_bad="skip", cache_dir=out / "features-cache")

    model = build_model(datasets, options, progress=console.progress, report=console.note)
    save_model(model_folder, model)
    timings["process_s"] = time.perf_counter() - began
    summary = ProcessSummary.of(model)
    console.note(f"processed: {summary.pictures} pictures -> {summary.states} states "
                 f"({summary.empty_states} empty), {summary.transitions} transitions "
                 f"in {timings['process_s']:.0f} s")
    map_report = {}
    frame = None
    if {"pose-map", "oracle"} & set(methods):
        began = time.perf_counter()
        map_settings = replace(MapSettings(), **(map_options or {}))
        pose_model = build_pose_model(datasets, options, PoseMapOptions(map_settings=map_settings),
                                      progress=console.progress, report=console.note,
                                      map_from=truth_as_map if map_from_truth else None)
        save_pose_model(model_folder, pose_model)
        timings["pose_map_s"] = time.perf_counter() - began
        truth = map_truth(pose_model)
        map_report = describe_pose_map(pose_model, truth)
        console.note(f"pose map: {map_report['line']} in {timings['pose_map_s']:.1f} s")
        frame = truth_frame(pose_model, truth)

    return _navigate(config, out, steps, runs, methods, test_world, clusters, method, seed, goal_tolerance,
                     pose_options, model_folder, timings, (model, map_report, frame), {"dataset": str(dataset)}, console,
                     workers)


def _start_afresh(dataset: Path, console) -> None:
    """A new training run records into an empty dataset: appended to an earlier run's (a recorder appends,
    so that days merge), the same seed printed another table (a second ``scripts/demo`` trained on 5274
    pictures). Only a simulated run's dataset (its truth.csv beside) is replaced; any other stops the run."""
    if not dataset.is_dir() or not any(dataset.iterdir()):
        return
    if not (dataset / "truth.csv").is_file():
        raise DatasetError(f"{dataset} holds a dataset the simulator did not record (no truth.csv): pass "
                           f"--dataset {dataset} to navigate on it, or --out another folder")
    shutil.rmtree(dataset)
    console.note(f"{dataset}: an earlier simulated run's dataset, replaced (--dataset reuses one instead)")


def _load_built(folder: Path, methods: list[str], console: ExperimentConsole):
    """(model, pose-map report, the truth carried into its map: ``TruthFrame``) of a processed model folder
    (one with a pose map if ``methods`` need it: see ``missing_pose_map``)."""
    from brain.model_store import load_model, load_pose_model
    from brain.map_report import describe_pose_map, map_truth, truth_frame

    model = load_model(folder)
    if not {"pose-map", "oracle"} & set(methods):
        return model, {}, None
    pose_model = load_pose_model(folder)
    truth = map_truth(pose_model)
    report = describe_pose_map(pose_model, truth)
    console.note(f"pose map: {report['line']}")
    return model, report, truth_frame(pose_model, truth)


def _navigate(config: BrainConfig, out: Path, steps: int, runs: int, methods: list[str], test_world: str | None,
              clusters: str, method: str, seed: int, goal_tolerance: float, pose_options: dict,
              model_folder: Path, timings: dict, built, source: dict, console: ExperimentConsole,
              workers: int = 1) -> dict:
    """Navigate every scenario start ``runs`` times per method with the model in
    ``model_folder``; show the per-start tables and the scoreboard; write trails
    and results.json."""
    from brain.navigation_pool import PlannedRun, RunSetting, run_plan
    from brain.scoreboard import scoreboard, scoreboard_table, shortest_action_path
    from brain.worlds import with_world

    model, map_report, frame = built
    if "oracle" in methods and frame is None:
        raise LearningError(f"{model_folder}: the oracle row needs the simulator's truth of the model's pictures "
                            "(truth.csv beside each dataset) and none was found: run from the folder the model was "
                            "made in (its picture paths are relative to it), or drop --planner oracle")
    navigation_config = with_world(config, test_world)
    shortest: dict[tuple[str, str], int | None] = {}
    began = time.perf_counter()
    with RobotSession(navigation_config) as session:
        world = session.arena.world
        for _scenario, start, goal in scenario_runs(world):
            path = shortest_action_path(world, world.places[start].pose, world.places[goal].pose,
                                        config.training.step_mm, config.training.turn_deg, body=session.arena.body)
            shortest[(start, goal)] = None if path is None else len(path)

        # Every (start, run) its own seed, the same for every method: they meet the same world.
        plan = [PlannedRun(sc, st, g, m, r, (seed, k, r)) for k, (sc, st, g) in enumerate(scenario_runs(world))
                for m in methods for r in range(runs)]
        setting = RunSetting(config, navigation_config, model_folder, goal_tolerance, pose_options, frame)
        with console.progress("navigating", len(plan)) as advance:
            results, wall_s = run_plan(setting, plan, workers, session, advance)
    timings["navigate_s"] = time.perf_counter() - began

    table = results_table(results)
    rows = scoreboard(results, shortest, wall_s)
    board = scoreboard_table(rows)
    trails = write_trails(results, world, out / "trails")
    summary = {
        "training_actions": steps,
        "states": int(model.n_states),
        "clusters_setting": clusters,
        "method": method,
        "test_world": test_world or config.sim.world,
        **source,
        "seed": seed,
        "epsilon": config.navigation.epsilon,
        "action_selection": config.navigation.action_selection,
        "repeat_unchanged": config.navigation.repeat_unchanged,
        "goal_tolerance": goal_tolerance,
        "pose_options": dict(pose_options),
        "timings_s": timings,
        "totals": method_totals(results),
        "scoreboard": [dict(vars(row), label=METHOD_LABELS.get(row.method, row.method)) for row in rows],
        "shortest_actions": {f"{start} -> {goal}": n for (start, goal), n in shortest.items()},
        "pose_map": {k: v for k, v in map_report.items() if k != "line"},
    }
    write_results_json(results, out / "results.json", summary)
    console.show(table)
    console.show("")
    console.show(f"Scoreboard: every method on the same {len(shortest)} starts, {runs} run(s) each, seed {seed}")
    console.show(board)
    for name, total in summary["totals"].items():
        if total.get("localized_rate") is not None:
            console.show(f"{METHOD_LABELS.get(name, name)}: belief within 500 mm and 45 deg of the truth at "
                         f"{100 * total['localized_rate']:.0f}% of pictures")
    console.show(f"trails: {len(trails)} pictures in {out / 'trails'}; results: {out / 'results.json'}")
    return summary

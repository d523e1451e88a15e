"""The thesis's experiments on the simulator (sections 5.3-5.4): train by wandering,
process, then navigate the three scenarios with the learned model and with random
search, and tell the results the way tables 4 and 5 do.

Success is reported twice, because both matter: the brain's own "goal reached"
(it localized the goal's state and stopped, as in the thesis) and whether the
robot really stands at the goal (ground truth from the simulator, within a step
and 45 degrees). The ground truth is read here, by the experimenter, never by the
brain.
"""

from __future__ import annotations

import bisect
import csv
import json
import math
import sys
import time
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from behaviors.base import Status
from brain.learning.errors import LearningError
from brain.learning.pose_graph import compose
from brain.config import BrainConfig
from brain.session import RobotSession
from memory.dataset import read_dataset

AT_GOAL_MM = 500.0  # [mm] ground-truth tolerance: one step
AT_GOAL_DEG = 45.0  # [deg]


@dataclass
class RunResult:
    scenario: str
    start: str
    goal: str
    method: str
    run: int
    reached: bool  # the brain stopped, believing it is at the goal
    truly_at_goal: bool  # ground truth at the moment it stopped (or gave up)
    actions: int
    time_s: float  # [s] simulated
    reason: str
    final_error_mm: float
    trail: list = field(default_factory=list)  # true (x_mm, y_mm, theta_deg) along the run
    localized: list = field(default_factory=list)  # per picture: the belief within 500 mm and 45 deg of the truth
    goal_error: tuple | None = None  # (mm, deg) of the goal pose the navigator took from the goal picture

    @property
    def success(self) -> bool:
        return self.reached and self.truly_at_goal


def pose_error(pose, goal) -> tuple[float, float]:
    distance = math.hypot(pose[0] - goal[0], pose[1] - goal[1])
    heading = abs((pose[2] - goal[2] + 180.0) % 360.0 - 180.0)
    return distance, heading


def true_pose_at(truth_log, times: list[float], t_s: float):
    """The simulator's true pose at time ``t_s`` (the last one logged before it);
    ``times`` are the log's timestamps."""
    index = max(0, bisect.bisect_right(times, t_s) - 1)
    return truth_log[index][1:]


def write_ground_truth(dataset: Path, truth_log) -> Path:
    """``truth.csv`` beside the log: where each picture was really taken. For
    evaluation only: nothing in the brain reads it."""
    rows = read_dataset(dataset).records
    times = [row[0] for row in truth_log]
    path = Path(dataset) / "truth.csv"
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(("picture", "true_x_mm", "true_y_mm", "true_theta_deg"))
        for record in rows:
            x, y, theta = true_pose_at(truth_log, times, record.timestamp_s)
            writer.writerow((record.picture, f"{x:.1f}", f"{y:.1f}", f"{theta:.2f}"))
    return path


def train(session: RobotSession, steps: int, dataset: Path, progress: Callable[[int], None] | None = None) -> int:
    """Wander ``steps`` actions, recording pictures and actions into ``dataset``
    (and, on the simulator, where each picture was really taken: truth.csv);
    ``TrainingError`` if it stopped before."""
    explore = session.start_training(steps, dataset)
    done = [0]

    def tick() -> None:
        if progress is not None and explore.done_steps != done[0]:
            progress(explore.done_steps - done[0])
            done[0] = explore.done_steps

    session.run_mode(on_cycle=tick)
    session.set_recording(False)
    if session.arena is not None and session.arena.body.truth_log is not None:
        write_ground_truth(dataset, session.arena.body.truth_log)
    session.check_training(explore)
    return explore.done_steps


def navigate_once(session: RobotSession, navigator_factory, scenario: str, start: str, goal: str,
                  method: str, run: int, goal_tolerance: float = 0.0, map_to_world=None) -> RunResult:
    """One run: the robot is put at ``start``, shown a picture taken at ``goal``, and
    navigates with a fresh navigator from ``navigator_factory()``. With
    ``map_to_world`` (a pose navigator's map frame in the world), every belief is
    checked against the truth."""
    arena = session.arena
    places = arena.world.places
    goal_pose = (places[goal].x_mm, places[goal].y_mm, places[goal].theta_deg)
    start_pose = (places[start].x_mm, places[start].y_mm, places[start].theta_deg)
    # The experimenter shows the robot its goal: a picture taken there, now.
    arena.place_robot(goal_pose)
    goal_picture = session.take_picture()
    arena.place_robot(start_pose)
    session.take_picture()  # the next picture the brain sees is from the start
    navigator = navigator_factory()
    try:
        if isinstance(navigator, OracleNavigator):
            navigator.set_goal_world_pose(goal_pose)
        else:
            navigator.set_goal_picture(goal_picture, goal_tolerance)
    except LearningError as exc:  # the model cannot aim there: a failed run, not a failed benchmark
        error_mm, _ = pose_error(start_pose, goal_pose)
        return RunResult(scenario, start, goal, method, run, False, False, 0, 0.0, f"no plan: {exc}", error_mm)
    truth = arena.body.truth_log
    first = len(truth) if truth is not None else 0
    tracked = TrackedNavigator(navigator, arena.body, map_to_world) if map_to_world is not None else navigator
    goal_error = None
    if map_to_world is not None and getattr(navigator, "goal_pose", None) is not None:
        x, y, theta = compose(np.asarray(map_to_world, dtype=np.float64), navigator.goal_pose)
        goal_error = tuple(round(v, 1) for v in pose_error((x, y, math.degrees(theta)), goal_pose))
    behaviour = session.start_navigation(tracked)
    session.run_mode()
    trail = [tuple(p[1:]) for p in truth[first:]] if truth is not None else []
    error_mm, error_deg = pose_error(arena.body.true_pose, goal_pose)
    return RunResult(scenario, start, goal, method, run, behaviour.status is Status.SUCCESS,
                     error_mm <= AT_GOAL_MM and error_deg <= AT_GOAL_DEG, behaviour.actions_taken,
                     behaviour.elapsed_s, behaviour.reason, error_mm, trail,
                     list(getattr(tracked, "localized", [])), goal_error)


def scenario_runs(world) -> list[tuple[str, str, str]]:
    """(scenario, start, goal) for every start of every scenario in the world."""
    return [(s.name, start, s.goal) for s in world.scenarios for start in s.starts]


METHOD_LABELS = {"pose-map": "Pose map (vision + odometry)", "value-iteration": "Value Iteration with NG",
                 "random": "Random Search", "oracle": "Oracle (true pose, pose-map plan)"}


class _PassThrough:
    """Hands the goal test, the action choice and the reports to the navigator
    inside; a subclass changes what ``observe`` does."""

    def __init__(self, navigator, body) -> None:
        self.navigator = navigator
        self.body = body

    @property
    def at_goal(self) -> bool:
        return self.navigator.at_goal

    def next_action(self):
        return self.navigator.next_action()

    def report(self, action: str, outcome: str) -> None:
        self.navigator.report(action, outcome)


class OracleNavigator(_PassThrough):
    """The experimenter's ceiling: a ``PoseNavigator`` fed the simulator's true pose
    (carried into the map frame) instead of localizing from pictures, and aimed at
    the goal's true pose. What it fails, the training data and the plan fail; what
    only the pose-map row fails, perception does."""

    def __init__(self, navigator, body, world_to_map) -> None:
        super().__init__(navigator, body)
        self.world_to_map = np.asarray(world_to_map, dtype=np.float64)

    def _in_map(self, pose) -> np.ndarray:
        x, y, theta_deg = pose
        return compose(self.world_to_map, np.array([x, y, math.radians(theta_deg)]))

    def set_goal_world_pose(self, pose) -> None:
        self.navigator.set_goal_pose(self._in_map(pose))

    def observe(self, image, odom_pose=None):
        return self.navigator.observe_true_pose(self._in_map(self.body.true_pose))


class TrackedNavigator(_PassThrough):
    """The experimenter's notebook: passes everything to the navigator and, after
    each picture, writes down whether the belief (carried into the world frame)
    lies within 500 mm and 45 deg of where the robot truly is."""

    def __init__(self, navigator, body, map_to_world) -> None:
        super().__init__(navigator, body)
        self.map_to_world = np.asarray(map_to_world, dtype=np.float64)
        self.localized: list[bool] = []

    def observe(self, image, odom_pose=None):
        estimate = self.navigator.observe(image, odom_pose)
        x, y, theta = compose(self.map_to_world, np.asarray(estimate.pose, dtype=np.float64))
        error_mm, error_deg = pose_error((x, y, math.degrees(theta)), self.body.true_pose)
        self.localized.append(bool(error_mm <= AT_GOAL_MM and error_deg <= AT_GOAL_DEG))
        return estimate


def results_table(results: list[RunResult]) -> str:
    """Tables 4 and 5 of the thesis: per scenario and start, per method."""
    lines = []
    keys = []
    for r in results:
        if (r.scenario, r.start) not in keys:
            keys.append((r.scenario, r.start))
    header = f"{'':34} {'Success':>8} {'Reached*':>9} {'Avg actions':>12} {'Avg time to goal':>17}"
    for scenario, start in keys:
        lines.append(f"{scenario}, start {start}, goal {next(r.goal for r in results if r.scenario == scenario)}")
        lines.append(header)
        for method in dict.fromkeys(r.method for r in results):
            runs = [r for r in results if (r.scenario, r.start, r.method) == (scenario, start, method)]
            if not runs:
                continue
            wins = [r for r in runs if r.success]
            rate = 100.0 * len(wins) / len(runs)
            believed = 100.0 * sum(r.reached for r in runs) / len(runs)
            actions = f"{sum(r.actions for r in wins) / len(wins):.1f}" if wins else "N/A"
            time_s = f"{sum(r.time_s for r in wins) / len(wins):.0f}s" if wins else "N/A"
            label = METHOD_LABELS.get(method, method)
            lines.append(f"  {label:32} {rate:7.0f}% {believed:8.0f}% {actions:>12} {time_s:>17}")
        lines.append("")
    lines.append("Success: the brain stopped at the goal and really is within "
                 f"{AT_GOAL_MM:.0f} mm and {AT_GOAL_DEG:.0f} deg of it (ground truth).")
    lines.append("Reached*: the brain stopped believing it was at the goal (the thesis's criterion).")
    return "\n".join(lines)


def wilson_interval(successes: int, runs: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate (Wilson 1927): honest at
    0 and 100 %, where the normal approximation claims certainty."""
    if runs == 0:
        return 0.0, 1.0
    p = successes / runs
    centre = (p + z * z / (2 * runs)) / (1 + z * z / runs)
    half = z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs)) / (1 + z * z / runs)
    return max(0.0, centre - half), min(1.0, centre + half)


def method_totals(results: list[RunResult]) -> dict:
    """Per method over all scenarios: success and reached rates, mean actions and
    time of the successful runs."""
    totals = {}
    for method in dict.fromkeys(r.method for r in results):
        runs = [r for r in results if r.method == method]
        wins = [r for r in runs if r.success]
        false_reached = [r for r in runs if r.reached and not r.truly_at_goal]
        beliefs = [ok for r in runs for ok in r.localized]
        totals[method] = {
            "runs": len(runs),
            "success_rate": len(wins) / len(runs),
            "success_interval": wilson_interval(len(wins), len(runs)),
            "false_reached_rate": len(false_reached) / len(runs),
            "localized_rate": sum(beliefs) / len(beliefs) if beliefs else None,
            "reached_rate": sum(r.reached for r in runs) / len(runs),
            "mean_actions": sum(r.actions for r in wins) / len(wins) if wins else None,
            "mean_time_s": sum(r.time_s for r in wins) / len(wins) if wins else None,
        }
    return totals


def write_trails(results: list[RunResult], world, folder: Path) -> list[Path]:
    """One picture per run, like the thesis's figure 15: the map with the true trail."""
    from sim.mapview import draw_map

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for r in results:
        image = draw_map(world, trails=[r.trail] if r.trail else ())
        verdict = "reached" if r.success else ("believed" if r.reached else "failed")
        text = f"{r.scenario} {r.start} -> {r.goal} | {r.method} run {r.run} | {verdict}, {r.actions} actions"
        cv2.putText(image, text, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        path = folder / f"{r.scenario}_{r.start}_{r.method}_run{r.run}.png"
        cv2.imwrite(str(path), image)
        paths.append(path)
    return paths


def write_results_json(results: list[RunResult], path: Path, extra: dict | None = None) -> None:
    rows = []
    for r in results:
        row = asdict(r)
        row.pop("trail")
        row["success"] = r.success
        rows.append(row)
    path.write_text(json.dumps({"runs": rows, **(extra or {})}, indent=2))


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
                   console: ExperimentConsole = ExperimentConsole()) -> dict:
    """Train (unless ``dataset`` or ``model`` is given: reuse it), process (unless
    ``model`` is given), navigate every scenario ``runs`` times per planner in
    ``methods``; show the tables and the scoreboard on ``console``."""
    from brain.learning.states import estimate_cluster_count
    from brain.map_report import describe_pose_map, map_truth, world_to_map
    from brain.processing import ProcessOptions, ProcessSummary, build_model
    from brain.model_store import save_model, save_pose_model
    from brain.processing import build_pose_model
    from memory.dataset import read_datasets

    pose_options = dict(pose_options or {})
    out.mkdir(parents=True, exist_ok=True)
    if model is not None:
        return _navigate(config, out, steps, runs, methods, test_world, clusters, method, seed, goal_tolerance,
                         pose_options, Path(model), {}, _load_built(Path(model), methods, console),
                         {"model": str(model)}, console)
    model_folder = out / "model"
    timings = {}

    began = time.perf_counter()
    if dataset is None:
        dataset = out / "dataset"
        with RobotSession(config) as session:
            with console.progress("training (random wander)", steps) as advance:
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
    w2m = None
    if {"pose-map", "oracle"} & set(methods):
        began = time.perf_counter()
        pose_model = build_pose_model(datasets, options, progress=console.progress, report=console.note)
        save_pose_model(model_folder, pose_model)
        timings["pose_map_s"] = time.perf_counter() - began
        truth = map_truth(pose_model)
        map_report = describe_pose_map(pose_model, truth)
        console.note(f"pose map: {map_report['line']} in {timings['pose_map_s']:.1f} s")
        w2m = world_to_map(pose_model, truth)

    return _navigate(config, out, steps, runs, methods, test_world, clusters, method, seed, goal_tolerance,
                     pose_options, model_folder, timings, (model, map_report, w2m), {"dataset": str(dataset)}, console)


def _load_built(folder: Path, methods: list[str], console: ExperimentConsole):
    """(model, pose-map report, world-to-map transform) of a processed model folder
    (one with a pose map if ``methods`` need it: see ``missing_pose_map``)."""
    from brain.model_store import load_model, load_pose_model
    from brain.map_report import describe_pose_map, map_truth, world_to_map

    model = load_model(folder)
    if not {"pose-map", "oracle"} & set(methods):
        return model, {}, None
    pose_model = load_pose_model(folder)
    truth = map_truth(pose_model)
    report = describe_pose_map(pose_model, truth)
    console.note(f"pose map: {report['line']}")
    return model, report, world_to_map(pose_model, truth)


def _navigate(config: BrainConfig, out: Path, steps: int, runs: int, methods: list[str], test_world: str | None,
              clusters: str, method: str, seed: int, goal_tolerance: float, pose_options: dict,
              model_folder: Path, timings: dict, built, source: dict, console: ExperimentConsole) -> dict:
    """Navigate every scenario start ``runs`` times per method with the model in
    ``model_folder``; show the per-start tables and the scoreboard; write trails
    and results.json."""
    from brain.learning.pose_graph import inverse
    from brain.navigators import open_navigator
    from brain.scoreboard import scoreboard, scoreboard_table, shortest_action_path
    from brain.worlds import with_world

    model, map_report, w2m = built
    navigation_config = with_world(config, test_world)
    results = []
    wall_s: dict[str, float] = {}
    shortest: dict[tuple[str, str], int | None] = {}
    began = time.perf_counter()
    with RobotSession(navigation_config) as session:
        world = session.arena.world
        plan = [(sc, st, g, m, r) for sc, st, g in scenario_runs(world) for m in methods for r in range(runs)]
        for _scenario, start, goal in scenario_runs(world):
            path = shortest_action_path(world, world.places[start].pose, world.places[goal].pose,
                                        config.training.step_mm, config.training.turn_deg, body=session.arena.body)
            shortest[(start, goal)] = None if path is None else len(path)

        with console.progress("navigating", len(plan)) as advance:
            for index, (scenario, start, goal, nav_method, run) in enumerate(plan):
                def factory(planner=nav_method, run_seed=seed * 1000 + index):
                    rng = np.random.default_rng(run_seed)
                    if planner in ("pose-map", "oracle"):
                        pose_config = config.with_overrides(navigation={"navigator": "pose-map"})
                        navigator = open_navigator(pose_config, model_folder, "value-iteration", rng, **pose_options)
                        if planner == "oracle":
                            return OracleNavigator(navigator, session.arena.body, w2m)
                        return navigator
                    cluster_config = config.with_overrides(navigation={"navigator": "clusters"})
                    return open_navigator(cluster_config, model_folder, planner, rng)

                tracked = inverse(w2m) if (w2m is not None and nav_method == "pose-map") else None
                run_began = time.perf_counter()
                results.append(navigate_once(session, factory, scenario, start, goal, nav_method, run,
                                             goal_tolerance, tracked))
                wall_s[nav_method] = wall_s.get(nav_method, 0.0) + time.perf_counter() - run_began
                advance(1, f"{scenario} {start} {nav_method} run {run + 1}")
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

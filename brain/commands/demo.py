"""``brain demo`` and ``brain benchmark navigation``: the thesis's experiments, end to end,
on the built-in simulated arena."""

from __future__ import annotations

import json
import os
import sys
import time
from contextlib import contextmanager, nullcontext
from pathlib import Path

import click
import numpy as np

from brain.config import BrainConfig, load_config
from brain.worlds import with_world


class _Quiet:
    """A progress bar that shows nothing (not a terminal, or CI)."""

    def update(self, n_steps: int, current_item=None) -> None:
        pass


def show_progress() -> bool:
    """Progress bars on a terminal only: quiet when stderr is not a TTY or CI=true."""
    if os.environ.get("CI", "").strip().lower() in ("1", "true", "yes"):
        return False
    return sys.stderr.isatty()


def _progress(label: str, length: int, item_show_func=None):
    if not show_progress():
        return nullcontext(_Quiet())
    return click.progressbar(length=length, label=label, show_pos=True, show_eta=True, file=sys.stderr,
                             item_show_func=item_show_func)


def run_experiment(config: BrainConfig, out: Path, steps: int, runs: int, methods: list[str],
                   test_world: str | None, clusters: str, method: str, pca: int, seed: int,
                   dataset: Path | None = None, goal_tolerance: float = 0.0,
                   pose_options: dict | None = None, model: Path | None = None) -> dict:
    """Train (unless ``dataset`` or ``model`` is given: reuse it), process (unless
    ``model`` is given), navigate every scenario ``runs`` times per planner in
    ``methods``; print the tables and the scoreboard."""
    from brain.learning.states import estimate_cluster_count
    from brain.map_report import describe_pose_map, map_truth, world_to_map
    from brain.processing import ProcessOptions, ProcessSummary, build_model
    from brain.learning.model_store import save_model, save_pose_model
    from brain.processing import build_pose_model
    from brain.session import RobotSession
    from memory.dataset import read_datasets

    pose_options = dict(pose_options or {})
    out.mkdir(parents=True, exist_ok=True)
    if model is not None:
        return _navigate(config, out, steps, runs, methods, test_world, clusters, method, seed, goal_tolerance,
                         pose_options, Path(model), {}, _load_built(Path(model), methods), {"model": str(model)})
    model_folder = out / "model"
    timings = {}

    began = time.perf_counter()
    if dataset is None:
        dataset = out / "dataset"
        with RobotSession(config) as session:
            from brain.experiments import train

            with _progress("training (random wander)", steps) as bar:
                train(session, steps, dataset, bar.update)
            timings["train_s"] = time.perf_counter() - began
            click.echo(f"trained: {steps} actions in {session.clock.now():.0f} s of robot time "
                       f"({timings['train_s']:.0f} s real)", err=True)

    began = time.perf_counter()
    datasets = read_datasets([dataset], on_bad="skip", report=lambda m: click.echo(m, err=True))
    n_clusters = None if clusters == "auto" else int(clusters)
    pictures = sum(len(d.records) for d in datasets)
    estimate = estimate_cluster_count(config.processing.arena_m2 * 1e6, config.training.step_mm)
    if n_clusters is None and estimate > pictures // 8:
        n_clusters = max(2, pictures // 8)
        click.echo(f"{pictures} pictures are too few for {estimate} states (area / step^2 x 4): "
                   f"using {n_clusters}; train longer for the thesis's estimate", err=True)
    options = ProcessOptions(method=method, clusters=n_clusters,
                             pca=pca or None, seed=seed, area_m2=config.processing.arena_m2,
                             step_mm=config.training.step_mm, on_bad="skip", cache_dir=out / "features-cache")

    @contextmanager
    def progress(label: str, total: int):
        with _progress(label, total) as bar:
            yield bar.update

    model = build_model(datasets, options, progress=progress, report=lambda m: click.echo(m, err=True))
    save_model(model_folder, model)
    timings["process_s"] = time.perf_counter() - began
    summary = ProcessSummary.of(model)
    click.echo(f"processed: {summary.pictures} pictures -> {summary.states} states "
               f"({summary.empty_states} empty), {summary.transitions} transitions "
               f"in {timings['process_s']:.0f} s", err=True)
    map_report = {}
    w2m = None
    if {"pose-map", "oracle"} & set(methods):
        began = time.perf_counter()
        pose_model = build_pose_model(datasets, options, progress=progress, report=lambda m: click.echo(m, err=True))
        save_pose_model(model_folder, pose_model)
        timings["pose_map_s"] = time.perf_counter() - began
        truth = map_truth(pose_model)
        map_report = describe_pose_map(pose_model, truth)
        click.echo(f"pose map: {map_report['line']} in {timings['pose_map_s']:.1f} s", err=True)
        w2m = world_to_map(pose_model, truth)

    return _navigate(config, out, steps, runs, methods, test_world, clusters, method, seed, goal_tolerance,
                     pose_options, model_folder, timings, (model, map_report, w2m), {"dataset": str(dataset)})


def _load_built(folder: Path, methods: list[str]):
    """(model, pose-map report, world-to-map transform) of a processed model folder."""
    from brain.learning.model_store import has_pose_model, load_model, load_pose_model
    from brain.map_report import describe_pose_map, map_truth, world_to_map

    model = load_model(folder)
    if not {"pose-map", "oracle"} & set(methods):
        return model, {}, None
    if not has_pose_model(folder):
        raise click.UsageError(f"--model {folder}: no pose map there (processed with --no-pose-map); "
                               "drop the pose-map and oracle planners or process it again")
    pose_model = load_pose_model(folder)
    truth = map_truth(pose_model)
    report = describe_pose_map(pose_model, truth)
    click.echo(f"pose map: {report['line']}", err=True)
    return model, report, world_to_map(pose_model, truth)


def _navigate(config: BrainConfig, out: Path, steps: int, runs: int, methods: list[str], test_world: str | None,
              clusters: str, method: str, seed: int, goal_tolerance: float, pose_options: dict,
              model_folder: Path, timings: dict, built, source: dict) -> dict:
    """Navigate every scenario start ``runs`` times per method with the model in
    ``model_folder``; print the per-start tables and the scoreboard; write trails
    and results.json."""
    from brain.experiments import (
        OracleNavigator,
        METHOD_LABELS,
        method_totals,
        navigate_once,
        results_table,
        scenario_runs,
        write_results_json,
        write_trails,
    )
    from brain.learning.pose_graph import inverse
    from brain.navigators import open_navigator
    from brain.scoreboard import scoreboard, scoreboard_table, shortest_action_path
    from brain.session import RobotSession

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

        def describe(item):
            return None if item is None else f"{item[0]} {item[1]} {item[3]} run {item[4] + 1}"

        with _progress("navigating", len(plan), describe) as bar:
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
                bar.update(1, (scenario, start, goal, nav_method, run))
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
    click.echo(table)
    click.echo("")
    click.echo(f"Scoreboard: every method on the same {len(shortest)} starts, {runs} run(s) each, seed {seed}")
    click.echo(board)
    for name, total in summary["totals"].items():
        if total.get("localized_rate") is not None:
            click.echo(f"{METHOD_LABELS.get(name, name)}: belief within 500 mm and 45 deg of the truth at "
                       f"{100 * total['localized_rate']:.0f}% of pictures")
    click.echo(f"trails: {len(trails)} pictures in {out / 'trails'}; results: {out / 'results.json'}")
    return summary


_COMMON = [
    click.option("--config", "config_path", type=click.Path(dir_okay=False), default=None,
                 help="YAML config (default: the built-in simulator)."),
    click.option("--out", type=click.Path(file_okay=False), default="robot-brain-data/demo", show_default=True,
                 help="Folder for the dataset, model, trails and results."),
    click.option("--steps", type=click.IntRange(min=50), default=2500, show_default=True,
                 help="Training actions (random wander)."),
    click.option("--runs", type=click.IntRange(min=1), default=5, show_default=True,
                 help="Runs per scenario start and method (the thesis: 5)."),
    click.option("--seed", type=int, default=1, show_default=True),
]


def common(f):
    for option in reversed(_COMMON):
        f = option(f)
    return f


@click.command()
@common
def demo(config_path, out, steps, runs, seed):
    """Train, process and navigate the thesis's three scenarios on the simulator."""
    config = load_config(config_path)
    config = with_world(config.with_overrides(sim={"seed": seed}, training={"seed": seed},
                                              navigation={"max_time_s": 500.0, "max_actions": 200}))
    run_experiment(config, Path(out), steps, runs, ["pose-map", "value-iteration", "random", "oracle"], None,
                   config.processing.clusters, config.processing.method, config.processing.pca, seed)


@click.group()
def benchmark():
    """Experiments with every knob exposed."""


@benchmark.command()
@common
@click.option("--method", type=click.Choice(["neural-gas", "kmeans"]), default="neural-gas", show_default=True)
@click.option("--clusters", default="auto", show_default=True, help="A number, or auto.")
@click.option("--pca", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--epsilon", type=click.FloatRange(0, 1), default=0.1, show_default=True)
@click.option("--planner", "planners", multiple=True, default=["pose-map", "value-iteration", "random", "oracle"], show_default=True,
              type=click.Choice(["pose-map", "oracle", "value-iteration", "prioritized-sweeping", "policy-iteration", "random"]))
@click.option("--world", default=None, metavar="NAME|FILE",
              help="Training world: a shipped name (brain sim worlds) or a world YAML file (default: the config's).")
@click.option("--test-world", default=None, metavar="NAME|FILE",
              help="World for navigation, a name or a file: 'another day', e.g. default-changed (default: the training world).")
@click.option("--dataset", type=click.Path(file_okay=False, exists=True), default=None,
              help="Reuse a recorded dataset instead of training (--steps is then ignored).")
@click.option("--model", "model_folder", type=click.Path(file_okay=False, exists=True), default=None,
              help="Reuse a processed model folder (brain process, or a benchmark's OUT/model): "
                   "no training, no processing.")
@click.option("--action-selection", type=click.Choice(["belief", "most-probable"]), default="belief",
              show_default=True, help="QMDP over the belief, or the most probable state's plan (the thesis).")
@click.option("--repeat-unchanged/--no-repeat-unchanged", default=False, show_default=True,
              help="Plan a move that kept the same view as not done yet.")
@click.option("--goal-tolerance", type=click.FloatRange(min=0), default=0.0, show_default=True,
              help="Also accept states this fraction farther from the goal picture than its own state.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None,
              help="Also write the summary here (results.json is always written in --out).")
@click.option("--pose-option", "pose_option_values", multiple=True, metavar="NAME=NUMBER",
              help="A PoseNavigator setting for the pose-map and oracle rows, e.g. arrive_mm=300.")
def navigation(config_path, out, steps, runs, seed, method, clusters, pca, epsilon, planners, world, test_world,
               dataset, model_folder, action_selection, repeat_unchanged, goal_tolerance, json_path,
               pose_option_values):
    """The navigation experiment with every knob exposed; results also as JSON."""
    if dataset and model_folder:
        raise click.UsageError("--dataset and --model: give one (a model already holds what its dataset taught)")
    config = load_config(config_path)
    config = with_world(config.with_overrides(sim={"seed": seed}, training={"seed": seed}), world)
    config = config.with_overrides(navigation={"epsilon": epsilon, "action_selection": action_selection,
                                               "repeat_unchanged": repeat_unchanged},
                                   processing={"method": method, "clusters": clusters, "pca": pca})
    summary = run_experiment(config, Path(out), steps, runs, list(planners), test_world, clusters, method, pca, seed,
                             Path(dataset) if dataset else None, goal_tolerance, _pose_options(pose_option_values),
                             Path(model_folder) if model_folder else None)
    if json_path:
        Path(json_path).write_text(json.dumps(summary, indent=2))


def _pose_options(values) -> dict:
    import inspect

    from brain.learning.pose_navigator import PoseNavigator

    known = set(inspect.signature(PoseNavigator.__init__).parameters) - {"self", "model", "rng", "epsilon", "planner"}
    options = {}
    for value in values:
        name, _, number = value.partition("=")
        if name not in known:
            raise click.BadParameter(f"{name!r} is not a PoseNavigator setting ({', '.join(sorted(known))})",
                                     param_hint="--pose-option")
        try:
            options[name] = int(number) if name in ("particles", "matches", "goal_hypotheses") else float(number)
        except ValueError:
            raise click.BadParameter(f"{value!r}: expected NAME=NUMBER", param_hint="--pose-option") from None
    return options

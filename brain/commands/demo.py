"""``brain demo`` and ``brain benchmark navigation``: the thesis's experiments, end to end,
on the built-in simulated arena."""

from __future__ import annotations

import json
import os
import sys
from contextlib import contextmanager
from pathlib import Path

import click

from brain.config import load_config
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


@contextmanager
def _progress(label: str, total: int):
    """``brain.processing``'s progress convention on a click progress bar: the
    advance takes a step count and, optionally, a line naming the item."""
    if not show_progress():
        yield _Quiet().update
        return
    with click.progressbar(length=total, label=label, show_pos=True, show_eta=True, file=sys.stderr,
                           item_show_func=lambda item: item) as bar:
        yield bar.update


def _console():
    from brain.experiments import ExperimentConsole

    return ExperimentConsole(show=click.echo, note=lambda message: click.echo(message, err=True), progress=_progress)


_COMMON = [
    click.option("--config", "config_path", type=click.Path(dir_okay=False), default=None,
                 help="YAML config (default: the built-in simulator)."),
    click.option("--out", type=click.Path(file_okay=False), default="robot-brain-data/demo", show_default=True,
                 help="Folder for the dataset, model, trails and results."),
    click.option("--steps", type=click.IntRange(min=50), default=2500, show_default=True,
                 help="Training actions (the config's training.explore)."),
    click.option("--runs", type=click.IntRange(min=1), default=5, show_default=True,
                 help="Runs per scenario start and method (the thesis: 5)."),
    click.option("--seed", type=int, default=1, show_default=True),
    click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True,
                 help="Processes for the navigation runs, each with a simulator of its own and a fixed share of "
                      "the runs: the same number gives the same table on one machine, under any load."),
]


def common(f):
    for option in reversed(_COMMON):
        f = option(f)
    return f


@click.command()
@common
def demo(config_path, out, steps, runs, seed, workers):
    """Train, process and navigate the thesis's three scenarios on the simulator."""
    config = load_config(config_path)
    config = with_world(config.with_overrides(sim={"seed": seed}, training={"seed": seed},
                                              navigation={"max_time_s": 500.0, "max_actions": 200}))
    from brain.experiments import run_experiment

    run_experiment(config, Path(out), steps, runs, ["pose-map", "value-iteration", "random", "oracle"], None,
                   config.processing.clusters, config.processing.method, config.processing.pca, seed,
                   console=_console(), workers=workers)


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
@click.option("--map-option", "map_option_values", multiple=True, metavar="NAME=VALUE",
              help="A pose-map setting (brain.learning.pose_map.MapSettings), e.g. global_guess=false.")
@click.option("--map-from-truth", is_flag=True,
              help="Put every picture where the simulator says it was taken instead of building the pose map: "
                   "what still fails is localization or planning.")
def navigation(config_path, out, steps, runs, seed, workers, method, clusters, pca, epsilon, planners, world, test_world,
               dataset, model_folder, action_selection, repeat_unchanged, goal_tolerance, json_path,
               pose_option_values, map_option_values, map_from_truth):
    """The navigation experiment with every knob exposed; results also as JSON."""
    from brain.experiments import missing_pose_map, run_experiment

    if dataset and model_folder:
        raise click.UsageError("--dataset and --model: give one (a model already holds what its dataset taught)")
    if model_folder and (map_from_truth or map_option_values):
        raise click.UsageError("--map-from-truth or --map-option with --model: the model already holds its map; "
                               "give --dataset (or train) to map it anew")
    if model_folder and missing_pose_map(Path(model_folder), list(planners)):
        raise click.UsageError(f"--model {model_folder}: no pose map there (processed with --no-pose-map); "
                               "drop the pose-map and oracle planners or process it again")
    config = load_config(config_path)
    config = with_world(config.with_overrides(sim={"seed": seed}, training={"seed": seed}), world)
    config = config.with_overrides(navigation={"epsilon": epsilon, "action_selection": action_selection,
                                               "repeat_unchanged": repeat_unchanged},
                                   processing={"method": method, "clusters": clusters, "pca": pca})
    summary = run_experiment(config, Path(out), steps, runs, list(planners), test_world, clusters, method, pca, seed,
                             Path(dataset) if dataset else None, goal_tolerance, _pose_options(pose_option_values),
                             Path(model_folder) if model_folder else None, _console(), workers, map_from_truth,
                             _map_options(map_option_values))
    if json_path:
        Path(json_path).write_text(json.dumps(summary, indent=2))


def _map_options(values) -> dict:
    """``NAME=VALUE`` pairs as ``MapSettings`` fields, each VALUE read as its field's type."""
    from dataclasses import fields

    from brain.learning.pose_map import MapSettings

    readers = {f.name: type(getattr(MapSettings(), f.name)) for f in fields(MapSettings)}
    return _named_values(values, {name: _boolean if kind is bool else kind for name, kind in readers.items()},
                         "a pose-map setting", "--map-option")


def _pose_options(values) -> dict:
    import inspect

    from brain.learning.pose_navigator import PoseNavigator

    known = set(inspect.signature(PoseNavigator.__init__).parameters) - {"self", "model", "rng", "epsilon", "planner"}
    readers = {name: int if name in ("particles", "matches", "goal_hypotheses") else float for name in known}
    return _named_values(values, readers, "a PoseNavigator setting", "--pose-option")


def _named_values(values, readers: dict, what: str, flag: str) -> dict:
    """``NAME=VALUE`` pairs read by ``readers[NAME]``; a one-line error naming ``flag`` otherwise."""
    options = {}
    for value in values:
        name, _, text = value.partition("=")
        if name not in readers:
            raise click.BadParameter(f"{name!r} is not {what} ({', '.join(sorted(readers))})", param_hint=flag)
        try:
            options[name] = readers[name](text)
        except ValueError:
            kind = readers[name].__name__.lstrip("_")
            raise click.BadParameter(f"{value!r}: expected {name}={kind}", param_hint=flag) from None
    return options


def _boolean(text: str) -> bool:
    if text.lower() not in ("true", "false", "1", "0"):
        raise ValueError(text)
    return text.lower() in ("true", "1")

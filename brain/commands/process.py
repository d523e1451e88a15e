"""``brain process``: turn recorded datasets into a model folder the navigator loads.

    brain process DAY1 DAY2 -o MODEL [--clusters auto|N] [--area-m2 16 --step-mm 500]

reads the datasets (merged, transitions never crossing from one into another),
describes every picture (parallel, cached with --cache), clusters the descriptors
into states, counts the transitions and writes MODEL (see
``brain.model_store``). Bad rows or pictures stop it with one line naming
the file and row, or, with --on-bad skip, are reported and left out.
"""

from __future__ import annotations

import dataclasses
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator

import click

from brain.extraction import default_cache_dir
from brain.map_report import describe_pose_map
from brain.model_store import save_model, save_pose_model
from brain.learning.states import METHODS
from brain.processing import ProcessOptions, ProcessSummary, build_model, build_pose_model, explored_lattice_poses
from memory.clock import RealClock
from memory.dataset import read_datasets


def _cluster_count(value: str) -> int | None:
    if value == "auto":
        return None
    try:
        return int(value)
    except ValueError:
        raise click.BadParameter(f"{value!r} is neither a whole number nor 'auto'") from None


@click.command("process")
@click.argument("datasets", nargs=-1, required=True,
                type=click.Path(file_okay=False, path_type=Path))
@click.option("-o", "--output", "model_folder", required=True,
              type=click.Path(file_okay=False, path_type=Path),
              help="Model folder to write (created; an existing model there is replaced).")
@click.option("--method", type=click.Choice(METHODS), default="neural-gas", show_default=True,
              help="Clustering method.")
@click.option("--clusters", default="auto", show_default=True,
              help="Number of states, or 'auto': the 500 mm cells x 4 headings the data covers (by the pose "
                   "map, else by odometry), at most a quarter of the pictures; with --area-m2, the thesis's "
                   "area / step^2 x 4 headings (4.3.1).")
@click.option("--pca", type=click.IntRange(min=1), default=None,
              help="Project onto this many principal components before clustering.")
@click.option("--area-m2", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Explored floor area [m^2], for --clusters auto by the thesis's formula (its arena: 16) "
                   "instead of the extent measured from the data.")
@click.option("--step-mm", type=click.FloatRange(min=0, min_open=True), default=500.0, show_default=True,
              help="Exploration step length [mm], for --clusters auto.")
@click.option("--on-bad", type=click.Choice(["stop", "skip"]), default="stop", show_default=True,
              help="A bad row or picture stops processing, or is reported and left out.")
@click.option("--seed", type=int, default=0, show_default=True, help="Clustering seed.")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Feature cache folder [default: features-cache beside the model folder].")
@click.option("--no-cache", is_flag=True, help="Describe every picture again; read and write no cache.")
@click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True,
              help="Feature extraction processes.")
@click.option("--pose-map/--no-pose-map", default=True, show_default=True,
              help="Also build the pose map (vision + odometry) the default navigator uses.")
def process(datasets, model_folder, method, clusters, pca, area_m2, step_mm, on_bad, seed,
            cache_dir, no_cache, workers, pose_map) -> None:
    """Learn a model (states + transition counts) from DATASET folders."""
    cache_dir = None if no_cache else (cache_dir or default_cache_dir(model_folder))
    clock = RealClock()
    started_s = clock.now()
    options = ProcessOptions(method=method, clusters=_cluster_count(clusters), pca=pca,
                             area_m2=area_m2, step_mm=step_mm, on_bad=on_bad, seed=seed,
                             cache_dir=cache_dir, workers=workers)
    report = _report_skipped
    read = read_datasets(datasets, on_bad=on_bad, report=report)
    pose_model = build_pose_model(read, options, progress=_progress_bar, report=report) if pose_map else None
    states_line = None
    if options.clusters is None and area_m2 is None:
        options, states_line = _states_from_the_data(read, options, pose_model)
    model = build_model(read, options, progress=_progress_bar, report=report)
    save_model(model_folder, model)
    map_line = None
    if pose_model is not None:
        save_pose_model(model_folder, pose_model)
        map_line = describe_pose_map(pose_model)["line"]
    summary = ProcessSummary.of(model)
    _print_summary(model_folder, summary, model.enforced_actions, clock.now() - started_s)
    if states_line:
        click.echo(f"  states from  {states_line}")
    if map_line:
        click.echo(f"  pose map     {map_line}")


def _states_from_the_data(read, options: ProcessOptions, pose_model) -> tuple[ProcessOptions, str]:
    """``--clusters auto`` without ``--area-m2``: one state per cell x heading the data
    covers, at most a quarter of the pictures (a state wants a few of them)."""
    explored, source = explored_lattice_poses(read, options.step_mm, options.headings, pose_model)
    pictures = sum(len(d.records) for d in read)
    cap = max(1, pictures // 4)
    states = min(max(explored, 1), cap)
    line = f"{explored} cells x headings covered ({source}, {options.step_mm:.0f} mm cells)"
    if states < explored:
        line += f"; {states} states, a quarter of the {pictures} pictures"
    return dataclasses.replace(options, explored_poses=states), line


def _report_skipped(message: str) -> None:
    click.echo(f"skipped: {message}", err=True)


@contextmanager
def _progress_bar(label: str, total: int) -> Iterator[Callable[[int], None]]:
    with click.progressbar(length=total, label=label, file=sys.stderr,
                           show_pos=True) as bar:
        yield bar.update


def _print_summary(folder: Path, summary: ProcessSummary, enforced: tuple[str, ...],
                   elapsed_s: float) -> None:
    actions = ", ".join(f"{a} (enforced)" if a in enforced else a for a in summary.actions)
    click.echo(f"wrote model {folder}")
    click.echo(f"  pictures     {summary.pictures}" +
               (f" ({summary.skipped} skipped)" if summary.skipped else ""))
    click.echo(f"  states       {summary.states} ({summary.empty_states} without a picture)")
    click.echo(f"  transitions  {summary.transitions} over {len(summary.actions)} actions: {actions}")
    click.echo(f"  time         {elapsed_s:.1f} s")

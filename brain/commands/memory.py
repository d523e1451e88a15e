"""``brain memory``: look into the memory log a brain writes while it runs.

The log (``memory.log``) holds every named, timestamped value put into the robot's
memory. By default it is ``robot-brain-data/memory/memory.sqlite`` under the current
folder; ``--log PATH`` or the ``ROBOT_BRAIN_MEMORY_LOG`` environment variable point
elsewhere. Each process that wrote is a *run* with its own clock; commands look at
the newest run unless ``--run`` says otherwise.

TIME (``--since`` / ``--until``) is one of

* seconds on the run's clock: ``125.5``;
* before the newest entry of the run: ``-10m``, ``-2h``, ``-30s``, ``-1.5d`` (a
  bare ``-20`` is seconds);
* an ISO datetime, local time unless it carries a zone: ``2024-05-01T14:03:00``
  (only for runs stamped by the real clock; simulated seconds are not wall time).
"""

from __future__ import annotations

import json
import math
import re
from datetime import datetime
from pathlib import Path

import click

from memory.log import DEFAULT_LOG_PATH, LogRow, MemoryLogArchive

LOG_PATH_ENV = "ROBOT_BRAIN_MEMORY_LOG"
VALUE_WIDTH = 160  # [characters] of a value shown per line without --json
_RELATIVE = re.compile(r"^-(\d+(?:\.\d*)?|\.\d+)([smhd]?)$")
_UNIT_S = {"": 1.0, "s": 1.0, "m": 60.0, "h": 3600.0, "d": 86400.0}

log_option = click.option(
    "--log",
    "log_path",
    type=click.Path(dir_okay=False, path_type=Path),
    default=DEFAULT_LOG_PATH,
    envvar=LOG_PATH_ENV,
    show_default=True,
    help=f"The memory log file (rotated files next to it are read too); env {LOG_PATH_ENV}.",
)
run_option = click.option(
    "--run",
    "run_choice",
    metavar="N|newest|all",
    default="newest",
    show_default=True,
    help="Which run: its number, 'newest' or 'all' (times of different runs are on different clocks).",
)


def parse_time(text: str, newest_s: float | None, wall_offset_s: float | None) -> float:
    """TIME as seconds [s] on the run's clock (see the module docstring).

    ``newest_s``: the newest timestamp, for relative times; ``wall_offset_s``: the
    run's Unix time minus its clock time, None when the clock was simulated.
    """
    text = text.strip()
    relative = _RELATIVE.match(text)
    if relative:
        if newest_s is None:
            return math.inf  # nothing logged yet: no entry can be that recent
        return newest_s - float(relative.group(1)) * _UNIT_S[relative.group(2)]
    try:
        seconds = float(text)
    except ValueError:
        pass
    else:
        if math.isfinite(seconds):
            return seconds
    try:
        moment = datetime.fromisoformat(text)
    except ValueError:
        raise click.BadParameter(
            f"{text!r} is not a TIME: give seconds on the log's clock (125.5), a time before the "
            "newest entry (-10m, -2h, -30s) or an ISO datetime (2024-05-01T14:03:00)"
        ) from None
    if wall_offset_s is None:
        raise click.BadParameter(
            f"{text!r} is a datetime, but this run's clock was not wall-clock time: "
            "give seconds (125.5) or a relative time (-10m)"
        )
    return moment.timestamp() - wall_offset_s


def _selected_run(archive: MemoryLogArchive, choice: str) -> tuple[int | None, float | None]:
    """(run number or None for all, that run's wall offset [s])."""
    runs = archive.runs()
    choice = choice.strip().lower()
    if choice == "all":
        return None, None
    if not runs:
        raise click.BadParameter(f"{archive.path} holds no run yet", param_hint="--run")
    if choice == "newest":
        return runs[-1].run, runs[-1].wall_offset_s
    known = {run.run: run for run in runs}
    if not choice.isdigit() or int(choice) not in known:
        raise click.BadParameter(
            f"{choice!r}: the log holds runs {runs[0].run}..{runs[-1].run}; give one of them, 'newest' or 'all'",
            param_hint="--run",
        )
    return int(choice), known[int(choice)].wall_offset_s


def _wall_text(wall_s: float | None) -> str:
    if wall_s is None or not math.isfinite(wall_s):
        return ""
    return datetime.fromtimestamp(wall_s).isoformat(timespec="milliseconds")


def _shown_value(row: LogRow) -> str:
    if row.kind == "picture":
        return str(row.picture_path)
    if row.kind == "repr":
        return json.loads(row.text)
    return row.text


def _row_json(row: LogRow) -> str:
    return json.dumps(
        {
            "run": row.run,
            "id": row.id,
            "name": row.name,
            "timestamp_s": row.timestamp,
            "wall_time": _wall_text(row.wall_time_s) or None,
            "kind": row.kind,
            "type": row.type,
            "value": str(row.picture_path) if row.kind == "picture" else json.loads(row.text),
        }
    )


def _row_line(row: LogRow, with_name: bool, with_run: bool) -> str:
    value = _shown_value(row)
    if len(value) > VALUE_WIDTH:
        value = value[: VALUE_WIDTH - 3] + "..."
    fields = [f"{row.timestamp:14.3f}"]
    wall = _wall_text(row.wall_time_s)
    if wall:
        fields.append(wall)
    if with_run:
        fields.append(f"run {row.run}")
    if with_name:
        fields.append(row.name)
    fields.append(value)
    return "  ".join(fields)


@click.group("memory")
def memory() -> None:
    """Look into the memory log: every named, timestamped value a brain stored."""


@memory.command("query")
@click.argument("name")
@log_option
@run_option
@click.option("--since", metavar="TIME", help="Only entries at or after TIME (125.5, -10m, 2024-05-01T14:03).")
@click.option("--until", metavar="TIME", help="Only entries at or before TIME.")
@click.option("--limit", type=click.IntRange(min=1), metavar="N", help="At most N entries (the oldest; see --newest).")
@click.option("--newest", is_flag=True, help="With --limit: the newest N entries instead of the oldest.")
@click.option("--json", "as_json", is_flag=True, help="One JSON object per line, values in full.")
def query_command(
    name: str,
    log_path: Path,
    run_choice: str,
    since: str | None,
    until: str | None,
    limit: int | None,
    newest: bool,
    as_json: bool,
) -> None:
    """Print the entries called NAME (a glob such as 'sonar.*' matches several), oldest first.

    Each line: the timestamp [s] on the run's clock, the wall time when the run used
    the real clock, and the value as JSON (pictures as the path of their PNG file);
    long values are cut to 160 characters unless --json.

    TIME: seconds on the run's clock (125.5), a time before the newest entry
    (-10m, -2h, -30s), or an ISO datetime (2024-05-01T14:03:00) for runs stamped
    by the real clock.
    """
    archive = MemoryLogArchive(log_path)
    run, offset = _selected_run(archive, run_choice)
    if run is None and any(_is_datetime(text) for text in (since, until) if text):
        raise click.BadParameter("a datetime needs one run: add --run N or --run newest", param_hint="--since/--until")
    newest_s = archive.newest_timestamp(run) if any(text and _RELATIVE.match(text.strip()) for text in (since, until)) else None
    since_s = _option_time(since, "--since", newest_s, offset)
    until_s = _option_time(until, "--until", newest_s, offset)
    rows = archive.query(name, since=since_s, until=until_s, limit=limit, run=run, newest=newest)
    with_name = any(c in name for c in "*?[")
    shown = 0
    for row in rows:
        click.echo(_row_json(row) if as_json else _row_line(row, with_name, run is None))
        shown += 1
    if shown == 0:
        where = "in any run" if run is None else f"in run {run}"
        click.echo(f"no entries named {name!r} {where} of {log_path} (try: brain memory names)", err=True)


def _option_time(text: str | None, option: str, newest_s: float | None, offset: float | None) -> float | None:
    if not text:
        return None
    try:
        return parse_time(text, newest_s, offset)
    except click.BadParameter as exc:
        exc.param_hint = option
        raise


def _is_datetime(text: str) -> bool:
    text = text.strip()
    if _RELATIVE.match(text):
        return False
    try:
        float(text)
        return False
    except ValueError:
        return True


@memory.command("names")
@log_option
@run_option
def names_command(log_path: Path, run_choice: str) -> None:
    """List the names in the log with their counts and time ranges [s]."""
    archive = MemoryLogArchive(log_path)
    run, _ = _selected_run(archive, run_choice)
    summaries = archive.names(run)
    scope = "all runs" if run is None else f"run {run}"
    total = sum(item.count for item in summaries)
    click.echo(f"{log_path} ({scope}): {len(summaries)} names, {total} entries")
    if not summaries:
        return
    width = max(len(item.name) for item in summaries)
    click.echo(f"{'name':<{width}}  {'count':>8}  {'first_s':>14}  {'last_s':>14}  {'span_s':>10}")
    for item in summaries:
        click.echo(
            f"{item.name:<{width}}  {item.count:>8}  {item.first_s:>14.3f}  {item.last_s:>14.3f}"
            f"  {item.last_s - item.first_s:>10.3f}"
        )


@memory.command("runs")
@log_option
def runs_command(log_path: Path) -> None:
    """List the runs (one per process that wrote the log) and their clocks."""
    archive = MemoryLogArchive(log_path)
    runs = archive.runs()
    click.echo(f"{log_path}: {len(runs)} runs in {len(archive.files())} files")
    for run in runs:
        span = "no entries" if run.first_s is None else f"{run.first_s:.3f} .. {run.last_s:.3f} s"
        click.echo(f"run {run.run:>4}  started {_wall_text(run.started_wall_s) or '?'}  {run.clock:<14}  {run.count:>8} entries  {span}")

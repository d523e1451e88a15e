"""The navigation scoreboard: every method on the same starts and seeds, in one table.

Columns, per method: runs; success by ground truth with its 95% Wilson interval;
false "reached" (the brain stopped, believing it arrived, where it was not);
stops within half the tolerance (250 mm of the goal: how precisely it stops, as
a robot that stops one lattice step off and drifts inside 500 mm still counts
as a success); median actions when it arrives; the median length of the shortest action path
from each run's start (what a robot that knew where it stood could do: the yardstick
for the column before); median robot time when it arrives; wall time spent.

The shortest path is a breadth-first search over the poses noise-free actions reach
from the start (a step ahead, a quarter turn either way: a 500 mm x 90 deg lattice
anchored at the start pose), each move and turn swept through the simulator's own
collision test (``SimBody.collides``), until a pose within the ground-truth tolerance
of the goal. It reads the world, so it belongs to the experimenter, never the brain.
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from dataclasses import dataclass
from typing import Sequence

from brain.experiment_results import METHOD_LABELS, wilson_interval
from brain.navigation_run import AT_GOAL_DEG, AT_GOAL_MM, RunResult, pose_error

SWEEP_MM = 50.0  # [mm] a move is checked for collisions every this far
SWEEP_DEG = 15.0  # [deg] a turn is checked every this many degrees
MAX_POSES = 100_000  # search bound: a lattice pose budget no 16 m^2 arena comes near


def shortest_action_path(world, start_pose: Sequence[float], goal_pose: Sequence[float],
                         step_mm: float = 500.0, turn_deg: float = 90.0,
                         at_goal_mm: float = AT_GOAL_MM, at_goal_deg: float = AT_GOAL_DEG,
                         body=None) -> list[str] | None:
    """The fewest actions ("move", "left", "right") that take a noise-free robot from
    ``start_pose`` to within ``at_goal_mm`` and ``at_goal_deg`` of ``goal_pose``
    (poses (x_mm, y_mm, theta_deg)) without touching the world; None if no path.
    ``body``: a ``sim.motion.SimBody`` of ``world`` to test collisions with (one is
    built otherwise)."""
    if body is None:
        from sim.motion import SimBody

        body = SimBody(world, start=tuple(start_pose))
    x0, y0, theta0 = (float(v) for v in start_pose)
    turns = max(1, round(360.0 / turn_deg))

    def pose_of(i: int, j: int, k: int) -> tuple[float, float, float]:
        # i steps along the start heading, j steps to its left; heading k quarter turns
        c, s = math.cos(math.radians(theta0)), math.sin(math.radians(theta0))
        return (x0 + step_mm * (i * c - j * s), y0 + step_mm * (i * s + j * c),
                (theta0 + k * turn_deg + 180.0) % 360.0 - 180.0)

    def arrived(state) -> bool:
        distance, heading = pose_error(pose_of(*state), goal_pose)
        return distance <= at_goal_mm and heading <= at_goal_deg

    def move_is_free(state) -> bool:
        x, y, theta = pose_of(*state)
        c, s = math.cos(math.radians(theta)), math.sin(math.radians(theta))
        samples = max(1, math.ceil(step_mm / SWEEP_MM))
        return not any(body.collides((x + c * step_mm * n / samples, y + s * step_mm * n / samples, theta), 0.0)
                       for n in range(1, samples + 1))

    def turn_is_free(state, sign: int) -> bool:
        x, y, theta = pose_of(*state)
        samples = max(1, math.ceil(turn_deg / SWEEP_DEG))
        return not any(body.collides((x, y, theta + sign * turn_deg * n / samples), 0.0)
                       for n in range(1, samples + 1))

    start = (0, 0, 0)
    if arrived(start):
        return []
    came_from: dict[tuple[int, int, int], tuple[tuple[int, int, int], str] | None] = {start: None}
    frontier = deque([start])
    while frontier and len(came_from) < MAX_POSES:
        state = frontier.popleft()
        i, j, k = state
        heading = k % turns
        di = round(math.cos(math.radians(heading * turn_deg)))
        dj = round(math.sin(math.radians(heading * turn_deg)))
        steps = [("move", (i + di, j + dj, k), lambda: move_is_free(state)),
                 ("left", (i, j, (k + 1) % turns), lambda: turn_is_free(state, +1)),
                 ("right", (i, j, (k - 1) % turns), lambda: turn_is_free(state, -1))]
        for action, after, free in steps:
            if after in came_from or not free():
                continue
            came_from[after] = (state, action)
            if arrived(after):
                path = []
                node = after
                while came_from[node] is not None:
                    node, step = came_from[node]
                    path.append(step)
                return path[::-1]
            frontier.append(after)
    return None


@dataclass(frozen=True)
class ScoreRow:
    method: str
    runs: int
    successes: int
    interval: tuple[float, float]  # 95% Wilson interval of the success rate
    false_reached: int
    close_stops: int  # stopped within CLOSE_STOP_MM of the goal (by ground truth)
    median_actions: float | None  # of the runs that arrived
    median_shortest: float | None  # shortest action path from each run's start
    median_time_s: float | None  # [s] robot time, of the runs that arrived
    wall_s: float | None  # [s] real time spent on this method's runs


CLOSE_STOP_MM = 250.0  # half the ground-truth tolerance


def scoreboard(results: list[RunResult], shortest: dict[tuple[str, str], int | None],
               wall_s: dict[str, float] | None = None) -> list[ScoreRow]:
    """One row per method, in the order the methods first ran. ``shortest`` maps
    (start, goal) to the shortest path's length (None: none found)."""
    rows = []
    for method in dict.fromkeys(r.method for r in results):
        runs = [r for r in results if r.method == method]
        wins = [r for r in runs if r.success]
        paths = [shortest.get((r.start, r.goal)) for r in runs]
        paths = [p for p in paths if p is not None]
        rows.append(ScoreRow(
            method=method, runs=len(runs), successes=len(wins), interval=wilson_interval(len(wins), len(runs)),
            false_reached=sum(r.reached and not r.truly_at_goal for r in runs),
            close_stops=sum(r.reached and r.final_error_mm <= CLOSE_STOP_MM for r in runs),
            median_actions=statistics.median(r.actions for r in wins) if wins else None,
            median_shortest=statistics.median(paths) if paths else None,
            median_time_s=statistics.median(r.time_s for r in wins) if wins else None,
            wall_s=(wall_s or {}).get(method)))
    return rows


def _number(value: float | None, digits: int = 1) -> str:
    if value is None:
        return "-"
    return f"{value:.0f}" if float(value).is_integer() else f"{value:.{digits}f}"


def scoreboard_table(rows: list[ScoreRow]) -> str:
    """The rows as a Markdown table (paste it into the README as it is)."""
    lines = ["| method | runs | success by ground truth (95% Wilson interval) | false \"reached\" "
             f"| stopped within {CLOSE_STOP_MM:.0f} mm | median actions when it arrives "
             "| median shortest path [actions] | median robot time when it arrives [s] | wall time [s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        low, high = row.interval
        rate = 100.0 * row.successes / row.runs if row.runs else 0.0
        false_rate = 100.0 * row.false_reached / row.runs if row.runs else 0.0
        lines.append(
            f"| {METHOD_LABELS.get(row.method, row.method)} | {row.runs} "
            f"| {row.successes} ({rate:.0f}%, {100 * low:.0f}-{100 * high:.0f}%) "
            f"| {row.false_reached} ({false_rate:.0f}%) | {row.close_stops} | {_number(row.median_actions)} "
            f"| {_number(row.median_shortest)} | {_number(row.median_time_s, 0)} | {_number(row.wall_s, 0)} |")
    return "\n".join(lines)

"""An experiment's results told the thesis's way: the per-start tables (4 and 5),
per-method totals with Wilson intervals, one trail picture per run (figure 15),
and ``results.json``."""

from __future__ import annotations

import json
import math
from dataclasses import fields
from pathlib import Path

import cv2

from brain.navigation_run import AT_GOAL_DEG, AT_GOAL_MM, RunResult

METHOD_LABELS = {"pose-map": "Pose map (vision + odometry)", "value-iteration": "Value Iteration with NG",
                 "random": "Random Search", "oracle": "Oracle (true pose, pose-map plan)"}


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
    """One picture per run, like the thesis's figure 15: the map with the true trail
    (blue) and, for a method that localizes, where it believed itself at each
    picture (orange)."""
    from sim.mapview import draw_map

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for r in results:
        image = draw_map(world, trails=[t for t in (r.trail, r.beliefs) if t])
        verdict = "reached" if r.success else ("believed" if r.reached else "failed")
        text = f"{r.scenario} {r.start} -> {r.goal} | {r.method} run {r.run} | {verdict}, {r.actions} actions"
        if r.beliefs:
            text += " | orange: the belief"
        cv2.putText(image, text, (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        path = folder / f"{r.scenario}_{r.start}_{r.method}_run{r.run}.png"
        cv2.imwrite(str(path), image)
        paths.append(path)
    return paths


def write_results_json(results: list[RunResult], path: Path, extra: dict | None = None) -> None:
    """Every run's numbers; of its trail (the truth at every 10 ms physics step) only
    where it stopped. The beliefs are drawn in the trail pictures; the JSON keeps
    belief_error_mm. Read field by field, not by ``dataclasses.asdict``, which
    deep-copies every trail first (seconds for a demo's 80 runs)."""
    rows = []
    for r in results:
        row = {f.name: getattr(r, f.name) for f in fields(r) if f.name not in ("trail", "beliefs")}
        row["final_pose"] = list(r.trail[-1]) if r.trail else None  # the truth where it stopped (x_mm, y_mm, theta_deg)
        row["success"] = r.success
        rows.append(row)
    path.write_text(json.dumps({"runs": rows, **(extra or {})}, indent=2))

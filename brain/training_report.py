"""What a training recorded, for its summary: the explorer's own account (strategy,
escapes, the longest run of blocked outcomes) and, on the simulator, the
experimenter's: the share of the reachable lattice poses the pictures photographed
(``sim.coverage``) and after how many actions it reached 50, 90 and 95%. The
simulator's truth is read here, after the fact, never by the brain.
"""

from __future__ import annotations

import bisect
from typing import Sequence

from memory.dataset import read_dataset
from memory.outcome import BLOCKED_OUTCOMES

SHARES = (0.5, 0.9, 0.95)


def longest_blocked_run(outcomes: Sequence[str]) -> int:
    """The most consecutive blocked outcomes ("stalled", "obstacle")."""
    run = best = 0
    for outcome in outcomes:
        run = run + 1 if outcome in BLOCKED_OUTCOMES else 0
        best = max(best, run)
    return best


def true_poses_at(truth_log, times_s: Sequence[float]) -> list[tuple[float, float, float]]:
    """The simulator's true pose (x_mm, y_mm, theta_deg) at each time: the last one
    logged before it."""
    stamps = [row[0] for row in truth_log]
    return [tuple(truth_log[max(0, bisect.bisect_right(stamps, t) - 1)][1:]) for t in times_s]


def simulated_coverage(arena, times_s: Sequence[float], step_mm: float) -> dict | None:
    """Coverage of the pictures taken at ``times_s`` (simulated time) in the
    arena's world, on the lattice anchored at the first picture's true pose; None
    without the simulator's truth."""
    from sim.coverage import coverage, reachable_lattice

    truth = getattr(getattr(arena, "body", None), "truth_log", None)
    if not truth or not times_s:
        return None
    poses = true_poses_at(truth, times_s)
    body = arena.body
    lattice = reachable_lattice(lambda pose: body.collides(pose, 0.0), poses[0], step_mm)
    curve = coverage(lattice, poses)
    summary = curve.summary(SHARES)
    summary["after"] = {str(n): round(curve.share_after(n), 4) for n in (500, 1000, 2500) if n <= len(poses)}
    return summary


def training_summary(session, explore) -> dict:
    """The summary of the training ``explore`` just ran in ``session``."""
    summary = explore.summary()
    recorder = session.recorder
    if recorder is None:
        return summary
    records = [r for r in read_dataset(recorder.folder, on_bad="skip").records if r.session == recorder.session]
    summary["records"] = len(records)
    summary["longest_blocked_run_logged"] = longest_blocked_run([r.outcome for r in records])
    if session.arena is not None:
        covered = simulated_coverage(session.arena, [r.timestamp_s for r in records], session.config.training.step_mm)
        if covered is not None:
            summary["coverage"] = covered
    return summary


def summary_lines(summary: dict) -> list[str]:
    """The summary as the lines ``brain train`` prints."""
    lines = [f"exploration: {summary['strategy']}; {summary.get('escapes', 0)} wedges, "
             f"{summary.get('escaped', 0)} escaped; {summary.get('blocked_outcomes', 0)} blocked outcomes, "
             f"longest run {summary.get('longest_blocked_run_logged', summary.get('longest_blocked_run'))}"]
    if summary.get("heading_corrections") is not None:
        lines[0] += (f"; heading corrected by the walls at {summary['heading_corrections']} of "
                     f"{summary['compass_readings']} standstills")
    covered = summary.get("coverage")
    if covered:
        reached = ", ".join(f"{share} after {n} actions" if n is not None else f"{share} not reached"
                            for share, n in covered["actions_to"].items())
        lines.append(f"coverage (simulator's truth): {covered['photographed']} of {covered['reachable_poses']} "
                     f"reachable poses photographed ({covered['share']:.0%}); {reached}")
    return lines

#!/usr/bin/env python3
"""How much of the world a training run photographs, per exploration strategy.

Each strategy trains through the full stack (behaviours, ARCOS bytes, the fake
Pioneer, the rendered camera) on the simulator from the same start with the same
seed, for ``--steps`` explorer actions. Then, by the simulator's truth (which the
brain never reads), the share of the reachable lattice poses (500 mm cells x 4
headings, reachable from the start by 500 mm moves and 90 deg turns without
collision) photographed at least once (within 250 mm and 45 deg), after 500, 1000
and 2500 recorded actions (the enforced back-offs count: every record is an action
the robot took), and how many actions it took to reach 50, 90 and 95%. Also the
longest run of blocked outcomes and the escapes from wedges.

The baseline, in the same run: the thesis's random wander as it was (no escape);
then the same wander with the escape, and the frontier explorer (the default).
Target: the frontier explorer photographs >= 95% of the default arena's reachable
poses within 2500 actions.

    python scripts/bench_coverage.py [--steps 2500] [--seed 1] [--world default] [--start PLACE] [--json FILE]
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import click

from brain.config import BrainConfig
from brain.session import RobotSession
from brain.training_report import training_summary

TARGET_SHARE = 0.95
TARGET_ACTIONS = 2500
STRATEGIES = (("random (thesis, no escape)", "random", 0), ("random + escape", "random", 2),
              ("frontier + escape", "frontier", 2))


def run_one(label: str, strategy: str, escape_after: int, steps: int, seed: int, world: str,
            start: str | None, folder: Path) -> dict:
    sim = {"world": world, "seed": seed, **({"start": start} if start else {})}
    config = BrainConfig().with_overrides(
        sim=sim, training={"seed": seed, "explore": strategy, "escape_after": escape_after,
                           "dataset": str(folder / strategy / str(escape_after))})
    started = time.perf_counter()
    with RobotSession(config) as session:
        explore = session.start_training(steps)
        session.run_mode()
        summary = training_summary(session, explore)
    summary["label"] = label
    summary["escape_after"] = escape_after
    summary["wall_s"] = round(time.perf_counter() - started, 1)
    return summary


@click.command()
@click.option("--steps", type=click.IntRange(min=1), default=TARGET_ACTIONS, show_default=True,
              help="Explorer actions per strategy (the back-offs come on top).")
@click.option("--seed", type=int, default=1, show_default=True)
@click.option("--world", default="default", show_default=True)
@click.option("--start", default=None, help="Start place (default: the config's).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path), default=None)
def main(steps: int, seed: int, world: str, start: str | None, json_path: Path | None) -> None:
    results = []
    with tempfile.TemporaryDirectory(prefix="bench-coverage-") as tmp:
        for label, strategy, escape_after in STRATEGIES:
            results.append(run_one(label, strategy, escape_after, steps, seed, world, start, Path(tmp)))
            row = results[-1]
            covered = row.get("coverage") or {}
            click.echo(f"{label:28s} {row['records']:5d} records in {row['wall_s']:6.1f} s; "
                       f"coverage {covered.get('after')} final {covered.get('share')}; "
                       f"actions to {covered.get('actions_to')}; longest blocked run "
                       f"{row['longest_blocked_run_logged']}, escapes {row['escapes']}")
    frontier = results[-1].get("coverage") or {}
    reached = frontier.get("actions_to", {}).get("95%")
    verdict = reached is not None and reached <= TARGET_ACTIONS
    click.echo(f"target (frontier >= {TARGET_SHARE:.0%} within {TARGET_ACTIONS} actions): "
               f"{'met' if verdict else 'missed'} ({reached} actions)")
    if json_path is not None:
        json_path.write_text(json.dumps({"steps": steps, "seed": seed, "world": world, "start": start,
                                         "target_met": verdict, "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()

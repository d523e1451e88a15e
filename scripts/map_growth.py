#!/usr/bin/env python3
"""Where a pose map breaks as its dataset grows: the map of every prefix, against the truth.

A map that is right from 2,500 pictures and wrong from 20,000 was broken by
something the later pictures brought: a look-alike matched, a stretch of drift
the loop closures could not bend back. This builds the pose map (as ``brain
process`` does, the same settings) from the first N pictures of the datasets
for several N and prints, per prefix, how far it lies from the simulator's truth
(ATE after a rigid alignment, heading RMS, the share within a step) and how
many of its candidate place matches are false (the two pictures truly more than
``FALSE_MM`` or 45 deg apart), so the prefix where it breaks, and what came
with it, can be found without building the whole map again and again by hand.

The datasets need the simulator's truth (``truth.csv`` beside them, as every
recording on the simulator writes). Features come from the cache beside the
first dataset (``features-cache``, the benchmark's layout) or ``--cache``.

    python scripts/map_growth.py DATASET [DATASET ...] [--sizes 3000,6000,9000] [--cache DIR] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

FALSE_MM = 1000.0
FALSE_DEG = 45.0


def prefix(data, n: int):
    """The map input of the first ``n`` pictures."""
    from brain.learning.pose_map import MapInput

    return MapInput(data.appearances[:n], data.odometry[:n], data.segment[:n], data.actions[:n],
                    data.blocked[:n], data.appearance)


def false_matches(i: np.ndarray, j: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """True where the pictures of a candidate match truly stood farther apart than a match may."""
    from brain.learning.pose_graph import wrap

    apart = np.hypot(truth[i, 0] - truth[j, 0], truth[i, 1] - truth[j, 1])
    turned = np.abs(wrap(truth[i, 2] - truth[j, 2]))
    return (apart > FALSE_MM) | (turned > math.radians(FALSE_DEG))


def default_sizes(n: int, count: int = 6) -> list[int]:
    """``count`` prefixes evenly spaced up to all ``n`` pictures."""
    return sorted({max(1, int(round(n * (k + 1) / count))) for k in range(count)})


def prefix_row(data, truth: np.ndarray, n: int, settings) -> dict:
    """The map of the first ``n`` pictures: its error and its candidate matches' false share."""
    from brain.learning.map_quality import trajectory_error
    from brain.learning.pose_map import build_pose_map, candidate_matches

    part = prefix(data, n)
    mi, mj, _ = candidate_matches(part, settings)
    result = build_pose_map(part, settings)
    placed = result.placed
    error = trajectory_error(result.poses[placed], truth[:n][placed])
    wrong = false_matches(mi, mj, truth)
    kept = result.loop_closures
    kept_wrong = false_matches(kept[:, 0], kept[:, 1], truth) if len(kept) else np.zeros(0, bool)
    return {"pictures": n, "placed": int(placed.sum()), "ate_mm": round(error.rmse_mm, 1),
            "median_mm": round(error.median_mm, 1), "heading_deg": round(error.heading_rmse_deg, 2),
            "within_step": round(error.within_step, 4), "candidate_matches": int(len(mi)),
            "false_candidates": int(wrong.sum()), "loop_closures": int(len(kept)),
            "false_loop_closures": int(kept_wrong.sum())}


def first_broken(rows: list[dict], least_within: float = 0.5) -> int | None:
    """The smallest prefix whose map has fewer than ``least_within`` of its pictures within a step."""
    return next((r["pictures"] for r in rows if r["within_step"] < least_within), None)


def load(folders: list[str], cache: Path | None):
    """The datasets' map input and true poses, as ``brain process`` reads them."""
    from brain.errors import user_facing_errors
    from brain.map_report import pictures_truth, truth_as_map
    from brain.processing import PoseMapOptions, ProcessOptions, build_pose_model
    from memory.dataset import read_dataset

    kept = {}

    def keep(data, pictures):
        kept.update(data=data, pictures=pictures)
        return truth_as_map(data, pictures)

    try:
        datasets = [read_dataset(folder) for folder in folders]
        build_pose_model(datasets, ProcessOptions(cache_dir=cache), PoseMapOptions(), map_from=keep)
    except user_facing_errors() as error:
        sys.exit(f"error: {error}")
    truth = pictures_truth(kept["pictures"])
    if truth is None or not truth[1].all():
        sys.exit(f"error: {', '.join(folders)}: some pictures have no truth.csv row: "
                 "map growth needs datasets the simulator recorded")
    return kept["data"], truth[0]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("datasets", nargs="+", help="dataset folders (with truth.csv)")
    parser.add_argument("--sizes", help="prefix sizes in pictures, comma-separated [default: six, evenly spaced]")
    parser.add_argument("--cache", type=Path, help="feature cache [default: features-cache beside the first dataset]")
    parser.add_argument("--json", type=Path, help="write the rows here too")
    args = parser.parse_args(argv)
    from brain.learning.pose_map import MapSettings

    cache = args.cache or Path(args.datasets[0]).resolve().parent / "features-cache"
    data, truth = load(args.datasets, cache)
    n = len(data.segment)
    try:
        sizes = default_sizes(n) if not args.sizes else sorted({min(n, int(s)) for s in args.sizes.split(",")})
    except ValueError:
        sys.exit(f"error: --sizes {args.sizes!r}: give picture counts separated by commas, such as 3000,6000")
    if not sizes or sizes[0] < 2:
        sys.exit("error: --sizes: every prefix needs at least two pictures")
    print(f"{n} pictures; the pose map of the first N, against the truth (false: more than "
          f"{FALSE_MM:.0f} mm or {FALSE_DEG:.0f} deg apart)")
    print("| pictures | ATE [mm] | median [mm] | heading [deg] | within a step | candidate matches (false) "
          "| loop closures (false) |")
    print("|---|---|---|---|---|---|---|")
    rows = []
    for size in sizes:
        row = prefix_row(data, truth, size, MapSettings())
        rows.append(row)
        print(f"| {row['pictures']} | {row['ate_mm']:.0f} | {row['median_mm']:.0f} | {row['heading_deg']:.1f} "
              f"| {100 * row['within_step']:.1f}% | {row['candidate_matches']} ({row['false_candidates']}) "
              f"| {row['loop_closures']} ({row['false_loop_closures']}) |", flush=True)
    broken = first_broken(rows)
    print("the map holds at every prefix" if broken is None else
          f"the map breaks by {broken} pictures (fewer than half within a step)")
    if args.json:
        args.json.write_text(json.dumps({"pictures": n, "rows": rows, "first_broken": broken}, indent=2) + "\n")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""How well a pose model's pictures place fresh pictures on the same day and on others, offline.

For each world (the model's own and its "another day" variants), ``--pictures``
fresh pictures are rendered at random free poses of the arena, each at its own
time and camera noise, and placed as the navigator's localization places every
picture it sees (``PictureMatcher.find``, the strip compass over every training
picture, with no belief to narrow it). For each world it prints how often the
first match, and what share of the matches' weight, lies within 500 mm and 45 deg
of the truth; then, over every world together, the same by the picture's best
compass distance: how far a match can be trusted when the day has changed.

The model's pictures need the simulator's truth (``truth.csv`` beside their
datasets): run it from the folder the model was made in.

    python scripts/place_days.py MODEL [--worlds default,default-changed] [--pictures 200] [--seed 5] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

WITHIN_MM, WITHIN_DEG = 500.0, 45.0
DAYS = "default,default-day2,default-people,default-dim,default-warm,default-changed"
BINS = np.round(np.arange(0.0, 1.01, 0.1), 1)


def place_pictures(model, world_name: str, pictures: int, seed: int) -> list[dict]:
    """One row per fresh picture: its best compass distance, whether the first match is
    right, and the share of the matches' weight that is."""
    from brain.learning.pose_graph import compose, inverse, wrap
    from brain.learning.pose_navigator import PoseNavigator
    from brain.map_report import map_truth, world_to_map
    from sim.motion import NO_NOISE, SimBody
    from sim.render import Renderer
    from sim.world import load_world

    to_map = world_to_map(model, map_truth(model))
    if to_map is None:
        sys.exit("error: the model's pictures have no truth.csv beside their datasets: "
                 "run from the folder the model was made in")
    to_world = inverse(to_map)
    matcher = PoseNavigator(model).pictures
    world = load_world(world_name)
    renderer = Renderer(world, 320, 240, seed=seed)
    start = world.places[world.scenarios[0].starts[0]].pose
    body = SimBody(replace(world, people=()), start=start, noise=NO_NOISE)
    x0, y0, x1, y1 = world.arena
    rng = np.random.default_rng([seed, pictures])
    rows = []
    while len(rows) < pictures:
        pose = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(rng.uniform(-180.0, 180.0)))
        if body.collides(pose):
            continue
        image = renderer.render(pose, t_s=float(rng.uniform(0.0, 3000.0)), rng=np.random.default_rng([seed, len(rows)]))
        found, weights, _ = matcher.find(model.appearance.describe(image))
        placed = compose(to_world, found)
        right = ((np.hypot(placed[:, 0] - pose[0], placed[:, 1] - pose[1]) <= WITHIN_MM)
                 & (np.abs(wrap(placed[:, 2] - math.radians(pose[2]))) <= math.radians(WITHIN_DEG)))
        rows.append({"world": world_name, "compass": float(matcher.last_compass),
                     "first_right": bool(right[int(np.argmax(weights))]),
                     "weight_right": float(weights[right].sum() / weights.sum())})
    return rows


def by_compass(rows: list[dict]) -> list[dict]:
    compass = np.array([r["compass"] for r in rows])
    out = []
    for low, high in zip(BINS[:-1], BINS[1:]):
        mine = [r for r, c in zip(rows, compass) if low <= c < high]
        if mine:
            out.append({"from": float(low), "to": float(high), "pictures": len(mine),
                        "first_right": float(np.mean([r["first_right"] for r in mine])),
                        "weight_right": float(np.mean([r["weight_right"] for r in mine]))})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path)
    parser.add_argument("--worlds", default=DAYS, help=f"comma-separated shipped worlds [default: {DAYS}]")
    parser.add_argument("--pictures", type=int, default=200)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    from brain.learning.errors import LearningError
    from brain.model_store import load_pose_model

    try:
        model = load_pose_model(args.model)
    except LearningError as exc:
        sys.exit(f"error: {exc}")
    rows, worlds = [], []
    print(f"{args.pictures} fresh pictures at random free poses per world against {len(model.poses)} "
          f"training pictures (first match / share of the weight within {WITHIN_MM:.0f} mm and {WITHIN_DEG:.0f} deg)")
    for name in args.worlds.split(","):
        mine = place_pictures(model, name, args.pictures, args.seed)
        rows += mine
        summary = {"world": name, "first_right": float(np.mean([r["first_right"] for r in mine])),
                   "weight_right": float(np.mean([r["weight_right"] for r in mine])),
                   "median_compass": float(np.median([r["compass"] for r in mine]))}
        worlds.append(summary)
        print(f"  {name:18s} first {100 * summary['first_right']:5.1f}%  weight {100 * summary['weight_right']:5.1f}%"
              f"  median best compass distance {summary['median_compass']:.2f}")
    bins = by_compass(rows)
    print("by the best compass distance, every world together:")
    for b in bins:
        print(f"  {b['from']:.1f}-{b['to']:.1f}: {b['pictures']:4d} pictures, first {100 * b['first_right']:5.1f}%"
              f"  weight {100 * b['weight_right']:5.1f}%")
    if args.json:
        args.json.write_text(json.dumps({"model": str(args.model), "seed": args.seed, "pictures": args.pictures,
                                         "worlds": worlds, "by_compass": bins}, indent=2))


if __name__ == "__main__":
    main()

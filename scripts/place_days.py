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

With ``--goals`` each fresh picture is shown as a goal picture instead (``PoseNavigator.set_goal_picture``):
how often its first goal place, and any of its up to four, lies within 500 mm and 45 deg of where it was
taken, and how many no training picture verifies by its keypoints.

    python scripts/place_days.py MODEL [--worlds default,default-changed] [--pictures 200] [--seed 5] [--goals] [--json FILE]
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


def fresh_pictures(model, world_name: str, pictures: int, seed: int):
    """(true pose (x_mm, y_mm, theta_deg), picture) at ``pictures`` random free poses of the world,
    each at its own time and camera noise, seeded; and the map-to-world transform."""
    from brain.learning.pose_graph import inverse
    from brain.map_report import map_truth, world_to_map
    from sim.motion import NO_NOISE, SimBody
    from sim.render import Renderer
    from sim.world import load_world

    to_map = world_to_map(model, map_truth(model))
    if to_map is None:
        sys.exit("error: the model's pictures have no truth.csv beside their datasets: "
                 "run from the folder the model was made in")
    world = load_world(world_name)
    renderer = Renderer(world, 320, 240, seed=seed)
    start = world.places[world.scenarios[0].starts[0]].pose
    body = SimBody(replace(world, people=()), start=start, noise=NO_NOISE)
    x0, y0, x1, y1 = world.arena
    rng = np.random.default_rng([seed, pictures])
    made = []
    while len(made) < pictures:
        pose = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(rng.uniform(-180.0, 180.0)))
        if body.collides(pose):
            continue
        image = renderer.render(pose, t_s=float(rng.uniform(0.0, 3000.0)), rng=np.random.default_rng([seed, len(made)]))
        made.append((pose, image))
    return made, inverse(to_map)


def _right(placed: np.ndarray, pose) -> np.ndarray:
    """Which map poses (N, 3), put in the world, lie within WITHIN_MM and WITHIN_DEG of ``pose``."""
    from brain.learning.pose_graph import wrap

    return ((np.hypot(placed[:, 0] - pose[0], placed[:, 1] - pose[1]) <= WITHIN_MM)
            & (np.abs(wrap(placed[:, 2] - math.radians(pose[2]))) <= math.radians(WITHIN_DEG)))


def place_pictures(model, world_name: str, pictures: int, seed: int) -> list[dict]:
    """One row per fresh picture: its best compass distance, whether the first match is
    right, and the share of the matches' weight that is."""
    from brain.learning.pose_graph import compose
    from brain.learning.pose_navigator import PoseNavigator

    matcher = PoseNavigator(model).pictures
    made, to_world = fresh_pictures(model, world_name, pictures, seed)
    rows = []
    for pose, image in made:
        found, weights, _ = matcher.find(model.appearance.describe(image))
        right = _right(compose(to_world, found), pose)
        rows.append({"world": world_name, "compass": float(matcher.last_compass),
                     "first_right": bool(right[int(np.argmax(weights))]),
                     "weight_right": float(weights[right].sum() / weights.sum())})
    return rows


def place_goals(model, world_name: str, pictures: int, seed: int) -> list[dict]:
    """One row per fresh picture shown as a goal picture (``PoseNavigator.set_goal_picture``):
    whether its first goal place is right, whether any of its goal places is, and whether no
    training picture verified it by its keypoints."""
    from brain.learning.errors import LearningError
    from brain.learning.pose_graph import compose
    from brain.learning.pose_navigator import PoseNavigator

    navigator = PoseNavigator(model)
    made, to_world = fresh_pictures(model, world_name, pictures, seed)
    rows = []
    for pose, image in made:
        try:
            navigator.set_goal_picture(image)
        except LearningError:  # matches nothing well, or lies where no training robot went
            rows.append({"world": world_name, "placed": False, "first_right": False, "any_right": False,
                         "unverified": False})
            continue
        right = _right(compose(to_world, np.array(navigator._hypotheses)), pose)
        rows.append({"world": world_name, "placed": True, "first_right": bool(right[0]),
                     "any_right": bool(right.any()), "unverified": bool(navigator.pictures.unverified)})
    return rows


def goal_summary(rows: list[dict]) -> dict:
    """The shares of goal pictures placed at all, right first, right among their goal places, unverified."""
    return {key: float(np.mean([r[key] for r in rows])) for key in ("placed", "first_right", "any_right", "unverified")}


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
    parser.add_argument("--goals", action="store_true",
                        help="show each fresh picture as a goal picture: are its goal places right?")
    args = parser.parse_args()
    from brain.learning.errors import LearningError
    from brain.model_store import load_pose_model

    try:
        model = load_pose_model(args.model)
    except LearningError as exc:
        sys.exit(f"error: {exc}")
    if args.goals:
        _goals(model, args)
        return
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


def _goals(model, args) -> None:
    print(f"{args.pictures} fresh pictures at random free poses per world, each shown as a goal picture, against "
          f"{len(model.poses)} training pictures (goal places within {WITHIN_MM:.0f} mm and {WITHIN_DEG:.0f} deg)")
    worlds = []
    for name in args.worlds.split(","):
        summary = {"world": name, **goal_summary(place_goals(model, name, args.pictures, args.seed))}
        worlds.append(summary)
        print(f"  {name:18s} placed {100 * summary['placed']:5.1f}%  first right {100 * summary['first_right']:5.1f}%"
              f"  any right {100 * summary['any_right']:5.1f}%  unverified {100 * summary['unverified']:5.1f}%")
    if args.json:
        args.json.write_text(json.dumps({"model": str(args.model), "seed": args.seed, "pictures": args.pictures,
                                         "goals": worlds}, indent=2))


if __name__ == "__main__":
    main()

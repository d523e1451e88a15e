#!/usr/bin/env python3
"""What today's picture and the goal picture say about each other near a goal, offline.

For every scenario goal of a world, the goal picture is rendered at the goal, and
``--pictures`` fresh pictures around it (a step aside or not: -500, -250, 0, 0, 250
or 500 mm, each within 60 mm; within ``--along-mm`` along the view; turned within ``--turn-deg``),
each at its own time and camera noise. Against the goal picture, each one gives:

* the keypoints the two share under one homography (``LocalFeatures.inliers``),
  at the goal (within 100 mm aside) and a step aside (400 mm or more);
* the turn between the two cameras by that homography (``local_features.camera_turn``)
  against the true turn;
* the step aside left once that turn is taken out of how the keypoints shift (the cue
  ``GoalKeypoints`` homes on), against the same with the true turn.

    python scripts/goal_views.py [--world default] [--pictures 40] [--seed 5] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

WIDTH, HEIGHT, HFOV_DEG = 320, 240, 60.0
ASIDE_MM = (-500, -250, 0, 0, 250, 500)


def views(world_name: str, pictures: int, seed: int, along_mm: float = 100.0, turn_deg: float = 15.0) -> list[dict]:
    from brain.learning.local_features import LocalFeatures
    from sim.motion import NO_NOISE, SimBody
    from sim.render import Renderer
    from sim.world import load_world

    world = load_world(world_name)
    focal_px = WIDTH / 2.0 / math.tan(math.radians(HFOV_DEG) / 2.0)
    features = LocalFeatures()
    renderer = Renderer(world, WIDTH, HEIGHT, seed=9)
    anywhere = world.places[world.scenarios[0].starts[0]]
    body = SimBody(replace(world, people=()), start=(anywhere.x_mm, anywhere.y_mm, anywhere.theta_deg),
                   noise=NO_NOISE)
    rng = np.random.default_rng(seed)
    rows = []
    for goal_name in sorted({s.goal for s in world.scenarios}):
        goal = world.places[goal_name]
        goal_keypoints = features.describe(renderer.render((goal.x_mm, goal.y_mm, goal.theta_deg), t_s=500.0,
                                                           rng=np.random.default_rng(1)))
        heading = math.radians(goal.theta_deg)
        ahead = np.array([math.cos(heading), math.sin(heading)])
        left = np.array([-ahead[1], ahead[0]])
        for k in range(pictures):
            aside = float(rng.choice(ASIDE_MM)) + rng.uniform(-60.0, 60.0)
            along, turned_deg = rng.uniform(-along_mm, along_mm), rng.uniform(-turn_deg, turn_deg)
            x, y = np.array([goal.x_mm, goal.y_mm]) + along * ahead + aside * left
            pose = (float(x), float(y), goal.theta_deg + turned_deg)
            if body.collides(pose):
                continue
            picture = renderer.render(pose, t_s=float(rng.uniform(0.0, 3000.0)), rng=np.random.default_rng(k + 10))
            today = features.describe(picture)
            change = features.view_change(today, goal_keypoints, WIDTH, HEIGHT, focal_px)
            row = {"goal": goal_name, "aside_mm": aside, "along_mm": along, "turned_deg": turned_deg,
                   "shared": features.inliers(today, goal_keypoints)}
            if change is not None:
                shift_deg = math.degrees(math.atan2(change.shift_px, focal_px))
                true_turn = -turned_deg  # the goal camera's heading less today's
                row["aside_cue_true_turn_deg"] = shift_deg - true_turn
                if change.turn_rad is not None:
                    row["turn_error_deg"] = math.degrees(change.turn_rad) - true_turn
                    row["aside_cue_deg"] = shift_deg - math.degrees(change.turn_rad)
            rows.append(row)
    return rows


def _percentiles(values, *q) -> str:
    values = np.asarray(values, dtype=np.float64)
    return "-" if not len(values) else "/".join(f"{np.percentile(values, p):.1f}" for p in q)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="default")
    parser.add_argument("--pictures", type=int, default=40, help="fresh pictures per goal")
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--along-mm", type=float, default=100.0, help="how far along the view the pictures lie")
    parser.add_argument("--turn-deg", type=float, default=15.0, help="how far they are turned")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    rows = views(args.world, args.pictures, args.seed, args.along_mm, args.turn_deg)
    errors = [abs(r["turn_error_deg"]) for r in rows if "turn_error_deg" in r]
    print(f"{args.world}: {len(rows)} pictures around {len({r['goal'] for r in rows})} goals; the homography told "
          f"the turn for {len(errors)}: off by {_percentiles(errors, 50, 80, 90)} deg (median/p80/p90)")
    for goal in sorted({r["goal"] for r in rows}):
        at = [r["shared"] for r in rows if r["goal"] == goal and abs(r["aside_mm"]) <= 100.0]
        aside = [r["shared"] for r in rows if r["goal"] == goal and abs(r["aside_mm"]) >= 400.0]
        print(f"  {goal}: keypoints shared with the goal picture at the goal {_percentiles(at, 10, 90)}, "
              f"a step aside {_percentiles(aside, 10, 90)} (10th-90th percentiles)")
    for key, label in (("aside_cue_deg", "the homography's turn"), ("aside_cue_true_turn_deg", "the true turn")):
        at = [abs(r[key]) for r in rows if key in r and abs(r["aside_mm"]) <= 100.0]
        aside = [abs(r[key]) for r in rows if key in r and abs(r["aside_mm"]) >= 400.0]
        print(f"  the shift less {label}: over 5 deg for {sum(a > 5.0 for a in aside)} of {len(aside)} a step aside, "
              f"{sum(a > 5.0 for a in at)} of {len(at)} at the goal")
    if args.json:
        args.json.write_text(json.dumps({"world": args.world, "seed": args.seed, "pictures": rows}, indent=1))


if __name__ == "__main__":
    main()

"""Benchmark the pose map and its navigator against the thesis's navigator.

For N = 2,000 and 20,000 training pictures (a seeded random wander on a 500 mm /
90 deg grid with turn slip, each picture a random appearance vector of the real
length that varies smoothly with the true pose), this measures in one run:

* building the pose map (place recognition with the compass, placement,
  relaxation) from the pictures' appearances and odometry (features excluded:
  they come from the cache), and how far the map lies from the wander's truth
  (ATE: a fast build of a broken map is no win);
* the peak memory of that build (ru_maxrss of a child process per size);
* the same build with scipy's SuperLU in place of CHOLMOD for every sparse
  solve, the baseline of the solver choice in the same run;
* localization + next action per picture of the pose navigator, next to the
  thesis navigator (``Navigator``, 256 cluster states, belief filter) in the same
  run, both on appearance vectors (PHOG excluded, as in the issue's target).

Run: python scripts/bench_navigation.py [--sizes 2000,20000] [--json bench_navigation.json]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import resource
import subprocess
import sys
import time

import numpy as np

from brain.learning.map_quality import trajectory_error
from brain.learning.place_recognition import AppearanceSettings
from brain.learning.pose_graph import compose
from brain.learning.pose_map import MapInput, MapSettings, build_pose_map
from brain.learning.pose_segments import action_motions, segments_of
from brain.learning.pose_model import PoseModel

ACTIONS = ["move", "left", "right"]
MOTIONS = np.array([[500.0, 0.0, 0.0], [0.0, 0.0, math.pi / 2], [0.0, 0.0, -math.pi / 2]])


def synthetic_run(n: int, seed: int = 0, size_mm: float = 12000.0):
    """Odometry, truth, actions, outcomes and appearances of a wander."""
    rng = np.random.default_rng(seed)
    settings = AppearanceSettings()
    weights = rng.normal(size=(settings.descriptor_length, 4)) * [1 / 1500, 1 / 1500, 2, 2]
    phase = rng.uniform(0, 2 * math.pi, settings.descriptor_length)
    true, odom = np.array([500.0, 500.0, 0.0]), np.zeros(3)
    truth, odometry, actions, blocked = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n, np.int64), np.zeros(n, bool)
    for k in range(n):
        truth[k], odometry[k] = true, odom
        a = int(rng.choice(3, p=[0.5, 0.25, 0.25]))
        actions[k] = a
        ahead = compose(true, MOTIONS[a])
        if a == 0 and not (400 <= ahead[0] <= size_mm - 400 and 400 <= ahead[1] <= size_mm - 400):
            blocked[k] = True
            continue
        slip = [1 + rng.normal(0, 0.01), 0, 1 + rng.normal(0, 0.02)]
        true = compose(true, MOTIONS[a] * slip)
        odom = compose(odom, MOTIONS[a])
    features = np.column_stack([truth[:, 0], truth[:, 1], np.cos(truth[:, 2]), np.sin(truth[:, 2])])
    raw = np.cos(features @ weights.T + phase)
    split = settings.phog.descriptor_length
    raw[:, :split] += 1.0
    for part in (slice(0, split), slice(split, None)):
        raw[:, part] /= np.linalg.norm(raw[:, part], axis=1, keepdims=True)
    return odometry, truth, actions, blocked, raw.astype(np.float32)


def build(n: int, solver: str = "cholmod") -> dict:
    if solver == "superlu":
        from brain.learning import sparse_cholesky
        sparse_cholesky.SpdSolver.solve = lambda self, H, rhs: sparse_cholesky.lu_solve(H, rhs)
    odometry, truth, actions, blocked, appearances = synthetic_run(n)
    segment = segments_of(np.zeros(n), np.arange(n))
    data = MapInput(appearances, odometry, segment, actions, blocked, AppearanceSettings())
    began = time.perf_counter()
    result = build_pose_map(data, MapSettings())
    seconds = time.perf_counter() - began
    error = trajectory_error(result.poses, truth)
    return {"pictures": n, "build_s": seconds, "placed": int(result.placed.sum()),
            "loop_closures": int(len(result.loop_closures)),
            "map_ate_mm": error.rmse_mm, "map_heading_deg": error.heading_rmse_deg,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def per_picture(n: int, steps: int = 200) -> dict:
    from brain.model_store import Model
    from brain.learning.navigator import Navigator
    from brain.learning.phog import PhogSettings
    from brain.learning.pose_navigator import PoseNavigator
    from brain.learning.states import cluster_states
    from brain.learning.transitions import TransitionCounts

    odometry, truth, actions, blocked, appearances = synthetic_run(n)
    segment = segments_of(np.zeros(n), np.arange(n))
    data = MapInput(appearances, odometry, segment, actions, blocked, AppearanceSettings())
    result = build_pose_map(data, MapSettings())
    motions = action_motions(odometry, segment, actions, blocked, 3, np.ones(n, bool))
    pose_model = PoseModel(AppearanceSettings(), MapSettings(), result.poses, appearances,
                           [f"p{i}" for i in range(n)], segment, actions, blocked, ACTIONS, motions,
                           match_scales=(0.05, 0.2))
    pose_navigator = PoseNavigator(pose_model, rng=np.random.default_rng(0))
    pose_navigator.set_goal_pose(result.poses[n // 2])
    # the thesis navigator on the PHOG halves of the same pictures
    phog = appearances[:, :PhogSettings().descriptor_length]
    quantizer = cluster_states(phog, method="kmeans", k=256, seed=0)
    labels = quantizer.assign(phog)
    counts = TransitionCounts(256, ACTIONS)
    counts.add_many(labels[:-1], actions[:-1], labels[1:])
    thesis = Navigator(Model(PhogSettings(), quantizer, counts), rng=np.random.default_rng(0))
    thesis.set_goal_state(int(labels[n // 2]))
    rows = np.arange(0, n, max(1, n // steps))[:steps]
    timings = {}
    for name, step in (("pose_navigator", lambda k: pose_navigator.observe_features(
            appearances[k], (odometry[k, 0], odometry[k, 1], math.degrees(odometry[k, 2])))),
                       ("thesis_navigator", lambda k: thesis.observe_features(phog[k]))):
        nav = pose_navigator if name == "pose_navigator" else thesis
        began = time.perf_counter()
        for k in rows:
            step(k)
            choice = nav.next_action()
            nav.report(choice.name, "done")
        timings[f"{name}_ms"] = 1000.0 * (time.perf_counter() - began) / len(rows)
    return {"pictures": n, **timings}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="2000,20000")
    parser.add_argument("--json", default=None)
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        kind, n = args.child.split(":")
        if kind == "step":
            print(json.dumps(per_picture(int(n))))
        else:
            print(json.dumps(build(int(n), solver=kind.split("-")[1])))
        return
    rows = []
    for n in (int(s) for s in args.sizes.split(",")):
        row = {}
        for kind in ("build-cholmod", "build-superlu", "step"):
            done = subprocess.run([sys.executable, __file__, "--child", f"{kind}:{n}"], capture_output=True,
                                  text=True, check=True)
            measured = json.loads(done.stdout.strip().splitlines()[-1])
            if kind == "build-superlu":
                measured = {"superlu_build_s": measured["build_s"], "superlu_peak_rss_mb": measured["peak_rss_mb"],
                            "superlu_map_ate_mm": measured["map_ate_mm"]}
            row.update(measured)
        rows.append(row)
        print(f"{n:6d} pictures: map built in {row['build_s']:.1f} s (peak {row['peak_rss_mb']:.0f} MB, "
              f"{row['loop_closures']} loop closures, ATE {row['map_ate_mm']:.0f} mm, "
              f"heading {row['map_heading_deg']:.1f} deg; with SuperLU in CHOLMOD's place {row['superlu_build_s']:.1f} s, "
              f"peak {row['superlu_peak_rss_mb']:.0f} MB, ATE {row['superlu_map_ate_mm']:.0f} mm); "
              f"per picture: pose navigator {row['pose_navigator_ms']:.2f} ms, "
              f"thesis navigator {row['thesis_navigator_ms']:.2f} ms "
              f"({row['pose_navigator_ms'] / row['thesis_navigator_ms']:.1f}x)")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"machine": platform.platform(), "python": platform.python_version(), "rows": rows},
                      handle, indent=2)


if __name__ == "__main__":
    main()

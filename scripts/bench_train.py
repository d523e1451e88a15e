#!/usr/bin/env python3
"""How fast a simulated training runs through the whole stack, against its floor.

Trains ``--steps`` random-wander actions on the built-in simulator exactly as
``brain benchmark navigation`` does (behaviours, the Brain loop, ARCOS bytes, the
fake Pioneer, the simulated camera, the dataset writer, on the virtual clock), and
reports actions per second, wall and CPU seconds, and robot time per real second.

The floor, measured in the same run on the same pictures: rendering every recorded
picture again at the pose and time it was taken, and describing it (PHOG), plus
writing it as PNG; what no simulator that records a dataset can go under. The ratio
says what the rest of the stack (threads, protocol, physics, sonar) costs on top.

Target: 2500 actions in at most 30 s on two cores.

    python scripts/bench_train.py [--steps 2500] [--seed 1] [--json bench_train.json] [--profile 30]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

TARGET_S_2500 = 30.0  # [s] wall time for 2500 actions


class ThreadProfiles:
    """cProfile on every thread (CPU time), not only the main one: in the simulated
    training the fake Pioneer, the serial reader and the picture writer do most of
    the work. Threads started while it is on are profiled from their first call."""

    def __init__(self) -> None:
        import cProfile
        import threading

        self._new = lambda: cProfile.Profile(time.thread_time)
        self._threading = threading
        self.by_thread: dict[str, object] = {}

    def _start_in_thread(self, frame, event, arg) -> None:
        profile = self._new()
        self.by_thread[self._threading.current_thread().name] = profile
        profile.enable()

    def __enter__(self) -> "ThreadProfiles":
        self._threading.setprofile(self._start_in_thread)
        self.by_thread["main"] = main = self._new()
        main.enable()
        return self

    def __exit__(self, *exc) -> None:
        self._threading.setprofile(None)
        self.by_thread["main"].disable()

    def report(self, rows: int) -> str:
        """CPU seconds per thread, then the top ``rows`` functions of all threads
        together by their own time."""
        import io
        import pstats

        text = io.StringIO()
        combined = None
        for name, profile in self.by_thread.items():
            stats = pstats.Stats(profile, stream=text)
            text.write(f"thread {name}: {stats.total_tt:.2f} s CPU\n")
            combined = stats if combined is None else combined.add(profile)
        combined.sort_stats("tottime").print_stats(rows)
        return text.getvalue()


def train_once(steps: int, seed: int, folder: Path, profile_rows: int = 0) -> dict:
    from contextlib import nullcontext

    from brain.config import BrainConfig
    from brain.training import train
    from brain.session import RobotSession

    config = BrainConfig().with_overrides(robot={"port": "fakepioneer://bench-train"}, sim={"seed": seed},
                                          training={"seed": seed})
    profiles = ThreadProfiles() if profile_rows else None
    wall0, cpu0 = time.perf_counter(), time.process_time()
    with profiles or nullcontext(), RobotSession(config) as session:
        recorded = train(session, steps, folder)
        robot_s = session.clock.now()
    wall_s, cpu_s = time.perf_counter() - wall0, time.process_time() - cpu0
    result = {"actions": recorded, "wall_s": wall_s, "cpu_s": cpu_s, "robot_s": robot_s,
              "actions_per_s": recorded / wall_s, "robot_time_ratio": robot_s / wall_s,
              "pictures": sum(1 for _ in (folder / "pictures").iterdir())}
    if profiles is not None:
        result["profile"] = profiles.report(profile_rows)
    return result


def floor_once(folder: Path, seed: int) -> dict:
    """Render, describe and write every recorded picture again, from truth.csv."""
    from brain.learning.phog import phog_descriptor
    from sim.render import Renderer
    from sim.world import load_world

    rows = list(csv.DictReader(open(folder / "truth.csv", newline="")))
    stamps = {r["picture"]: float(r["timestamp_s"]) for r in csv.DictReader(open(folder / "log.csv", newline=""))}
    renderer = Renderer(load_world("default"), 320, 240, seed=seed)
    render_s = describe_s = write_s = 0.0
    with tempfile.TemporaryDirectory() as scratch:
        for index, row in enumerate(rows):
            pose = (float(row["true_x_mm"]), float(row["true_y_mm"]), float(row["true_theta_deg"]))
            t0 = time.perf_counter()
            image = renderer.render(pose, stamps.get(row["picture"], 0.0), 0.0, rng=np.random.default_rng([seed, index]))
            t1 = time.perf_counter()
            phog_descriptor(image)
            t2 = time.perf_counter()
            cv2.imwrite(os.path.join(scratch, "p.png"), image)
            t3 = time.perf_counter()
            render_s, describe_s, write_s = render_s + t1 - t0, describe_s + t2 - t1, write_s + t3 - t2
    return {"pictures": len(rows), "render_s": render_s, "describe_s": describe_s, "png_s": write_s,
            "render_describe_s": render_s + describe_s, "floor_s": render_s + describe_s + write_s}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2500)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--profile", type=int, default=0, metavar="ROWS",
                        help="also profile every thread of the training (CPU time) and print this many rows")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch) / "dataset"
        training = train_once(args.steps, args.seed, folder, args.profile)
        floor = floor_once(folder, args.seed)
    target_s = TARGET_S_2500 * args.steps / 2500
    figures = {"steps": args.steps, "seed": args.seed, "cores": os.cpu_count(), "training": training,
               "floor": floor, "ratio_to_render_describe": training["wall_s"] / floor["render_describe_s"],
               "ratio_to_floor": training["wall_s"] / floor["floor_s"], "target_s": target_s,
               "meets_target": training["wall_s"] <= target_s}
    print(f"training: {training['actions']} actions ({training['pictures']} pictures) in {training['wall_s']:.1f} s "
          f"wall, {training['cpu_s']:.1f} s CPU: {training['actions_per_s']:.1f} actions/s, "
          f"{training['robot_s']:.0f} s of robot time ({training['robot_time_ratio']:.0f}x real time)")
    print(f"floor (same pictures): render {floor['render_s']:.1f} s + PHOG {floor['describe_s']:.1f} s "
          f"= {floor['render_describe_s']:.1f} s; with PNG writing {floor['floor_s']:.1f} s")
    print(f"training / (render + describe) = {figures['ratio_to_render_describe']:.1f}x; "
          f"training / floor with PNG = {figures['ratio_to_floor']:.1f}x; "
          f"target {target_s:.0f} s: {'met' if figures['meets_target'] else 'not met'}")
    if args.profile:
        print(training["profile"])
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""How fast the simulated camera renders, on one core.

Renders a fixed tour of poses in a sim world at 320x240 and 640x480 and reports
milliseconds per frame and frames per second, in CPU time of this one-threaded
process (what one core spends: other programs on a shared machine do not count). The baseline, measured in the same
run on the same pictures, is the floor no renderer of this design can go under: one
bare ``cv2.remap`` of a whole frame from the texture atlas plus the sensor-noise
step. The ratio says how much the ray casting and texture mapping cost on top.

Target: at least 200 frames/s at 320x240 (5 ms per frame).

    python scripts/bench_sim.py [--json bench_sim.json] [--rounds 5] [--views docs] [--world office ...]

``--world`` adds a world (a shipped name or a YAML file) measured in the same run
as the default world, its rounds interleaved with the default's.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from sim.motion import NO_NOISE, SimBody
from sim.render import Renderer
from sim.world import load_world

TARGET_FPS_320 = 200.0
SIZES = ((320, 240), (640, 480))
VIEW_PLACES = ("sw-corner-north", "se-corner-west", "nw-corner-east")


def tour(world) -> list[tuple[float, float, float]]:
    """Every named place, then a 5 x 5 grid over the arena with 8 headings each,
    leaving out the poses where the robot would stand in a wall or on furniture."""
    poses = [p.pose for p in world.places.values()]
    x0, y0, x1, y1 = world.arena
    for i in range(5):
        for j in range(5):
            x = x0 + (i + 0.5) * (x1 - x0) / 5
            y = y0 + (j + 0.5) * (y1 - y0) / 5
            poses.extend((x, y, 45.0 * k + 10.0 * i) for k in range(8))
    static = replace(world, people=())
    body = SimBody(static, start=poses[0], noise=NO_NOISE)
    return [p for p in poses if not body.collides(p, t_s=0.0)]


def per_frame_ms(jobs: dict, n: int, rounds: int, clock=time.perf_counter) -> dict[str, list[float]]:
    """Milliseconds per call of each ``job(i)``, one figure per round of n calls,
    on ``clock`` (wall time, or ``time.process_time``: the CPU this process used,
    which other programs on a shared machine do not inflate). The jobs take turns
    round by round, so a busy machine slows them alike."""
    figures: dict[str, list[float]] = {name: [] for name in jobs}
    for job in jobs.values():
        job(0)
    for _ in range(rounds):
        for name, job in jobs.items():
            start = clock()
            for i in range(n):
                job(i)
            figures[name].append((clock() - start) * 1000.0 / n)
    return figures


def floor_job(renderer: Renderer):
    """One bare remap of a whole frame from the atlas, the colour conversion and
    the noise: what every frame pays whatever the scene."""
    h, w = renderer.camera.height_px, renderer.camera.width_px
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    map_x, map_y = xs + 0.37, ys + 0.61
    rng = np.random.default_rng(0)

    def job(i: int) -> None:
        frame = cv2.cvtColor(cv2.remap(renderer._atlas, map_x, map_y, cv2.INTER_LINEAR), cv2.COLOR_BGRA2BGR)
        renderer._sensor.apply(frame, rng)

    return job


def bench_worlds(names: list[str], size: tuple[int, int], rounds: int) -> list[dict]:
    """Every world at one picture size, their rounds interleaved so that a busy
    machine slows them alike (the figures compare within one run)."""
    w, h = size
    renderers, poses, bake = {}, {}, {}
    for name in names:
        world = load_world(name)
        poses[name] = tour(world)
        start = time.perf_counter()
        renderers[name] = Renderer(world, w, h, seed=1)
        bake[name] = time.perf_counter() - start
    jobs = {name: (lambda i, r=renderers[name], p=poses[name]: r.render(p[i % len(p)], t_s=0.1 * i)) for name in names}
    jobs["floor"] = floor_job(renderers[names[0]])
    figures = per_frame_ms(jobs, max(len(p) for p in poses.values()), rounds, clock=time.process_time)
    floor = statistics.median(figures["floor"])
    rows = []
    for name in names:
        render_ms = figures[name]
        median = statistics.median(render_ms)
        world = renderers[name].world
        rows.append({
            "world": name, "size": f"{w}x{h}", "frames_per_round": max(len(p) for p in poses.values()),
            "tour_poses": len(poses[name]), "rounds": rounds, "faces": len(world.faces()),
            "bake_s": round(bake[name], 3),
            "render_ms_median": round(median, 3), "render_ms_best": round(min(render_ms), 3),
            "fps_median": round(1000.0 / median, 1), "fps_best": round(1000.0 / min(render_ms), 1),
            "floor_ms_median": round(floor, 3), "floor_fps_median": round(1000.0 / floor, 1),
            "ratio_to_floor": round(median / floor, 2),
        })
        print(f"{name:16s} {w}x{h}: {median:6.2f} ms/frame ({1000 / median:6.1f} fps, best {1000 / min(render_ms):6.1f}); "
              f"floor {floor:5.2f} ms ({1000 / floor:6.1f} fps); x{median / floor:4.2f} the floor; "
              f"{len(world.faces())} faces; bake {bake[name]:.2f} s")
    return rows


def write_views(folder: Path) -> list[str]:
    """Three views of the default arena for the README, noise-free to keep the
    files small (the sensor noise is invisible at that size anyway)."""
    world = load_world("default")
    renderer = Renderer(world, noise=None)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for k, place in enumerate(VIEW_PLACES, start=1):
        path = folder / f"view_{k}_{place}.png"
        cv2.imwrite(str(path), renderer.render(world.place(place).pose), [cv2.IMWRITE_PNG_COMPRESSION, 9])
        written.append(str(path))
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", default="bench_sim.json", help="where to write the figures (JSON)")
    parser.add_argument("--rounds", type=int, default=5, help="timed rounds over the tour, per size")
    parser.add_argument("--views", type=Path, default=None, help="also write three example frames into this folder")
    parser.add_argument("--world", dest="worlds", action="append", default=[],
                        help="also measure this world (name or YAML file) beside the default one, e.g. office")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    print(f"one core (cv2.setNumThreads(1)), CPU time of this process; load average {load[0]:.2f} on {os.cpu_count()} cores")
    extra = [w for w in args.worlds if w != "default"]
    rows = bench_worlds(["default", "default-people", *extra], SIZES[0], args.rounds)
    for size in SIZES[1:]:
        rows += bench_worlds(["default", *extra], size, args.rounds)
    small = [r for r in rows if r["size"] == "320x240"]
    met = all(r["fps_median"] >= TARGET_FPS_320 for r in small)
    print(f"target >= {TARGET_FPS_320:.0f} fps at 320x240: {'met' if met else 'NOT met'} ("
          + ", ".join(f"{r['world']} {r['fps_median']} fps" for r in small) + " median)")
    for r in small[2:]:
        print(f"{r['world']} against default at 320x240: x{small[0]['render_ms_median'] / r['render_ms_median']:.2f} "
              f"the frame rate (same run)")
    report = {"target_fps_320x240": TARGET_FPS_320, "target_met": met, "threads": 1, "clock": "process CPU time",
              "load_average_1min": round(load[0], 2), "cpu_count": os.cpu_count(), "results": rows}
    if args.views is not None:
        report["views"] = write_views(args.views)
        print("wrote " + ", ".join(report["views"]))
    Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

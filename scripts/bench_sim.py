#!/usr/bin/env python3
"""How fast the simulated camera renders, on one core.

Renders a fixed tour of poses in a sim world at 320x240 and 640x480 and reports
milliseconds per frame and frames per second. The baseline, measured in the same
run on the same pictures, is the floor no renderer of this design can go under: one
bare ``cv2.remap`` of a whole frame from the texture atlas plus the sensor-noise
step. The ratio says how much the ray casting and texture mapping cost on top.

Target: at least 200 frames/s at 320x240 (5 ms per frame).

    python scripts/bench_sim.py [--json bench_sim.json] [--rounds 5] [--views docs]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from pathlib import Path

import cv2
import numpy as np

from sim.render import Renderer
from sim.world import load_world

TARGET_FPS_320 = 200.0
SIZES = ((320, 240), (640, 480))
VIEW_PLACES = ("sw-corner-north", "se-corner-west", "nw-corner-east")


def tour(world) -> list[tuple[float, float, float]]:
    """Every named place, then a 5 x 5 grid over the arena with 8 headings each."""
    poses = [p.pose for p in world.places.values()]
    x0, y0, x1, y1 = world.arena
    for i in range(5):
        for j in range(5):
            x = x0 + (i + 0.5) * (x1 - x0) / 5
            y = y0 + (j + 0.5) * (y1 - y0) / 5
            poses.extend((x, y, 45.0 * k + 10.0 * i) for k in range(8))
    return poses


def per_frame_ms(jobs: dict, n: int, rounds: int) -> dict[str, list[float]]:
    """Milliseconds per call of each ``job(i)``, one figure per round of n calls.
    The jobs take turns round by round, so a busy machine slows them alike."""
    figures: dict[str, list[float]] = {name: [] for name in jobs}
    for job in jobs.values():
        job(0)
    for _ in range(rounds):
        for name, job in jobs.items():
            start = time.perf_counter()
            for i in range(n):
                job(i)
            figures[name].append((time.perf_counter() - start) * 1000.0 / n)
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


def bench_world(name: str, sizes, rounds: int) -> list[dict]:
    world = load_world(name)
    poses = tour(world)
    rows = []
    for w, h in sizes:
        start = time.perf_counter()
        renderer = Renderer(world, w, h, seed=1)
        bake_s = time.perf_counter() - start
        figures = per_frame_ms({"render": lambda i: renderer.render(poses[i % len(poses)], t_s=0.1 * i),
                                "floor": floor_job(renderer)}, len(poses), rounds)
        render_ms, floor_ms = figures["render"], figures["floor"]
        median, floor = statistics.median(render_ms), statistics.median(floor_ms)
        rows.append({
            "world": name, "size": f"{w}x{h}", "frames_per_round": len(poses), "rounds": rounds,
            "bake_s": round(bake_s, 3),
            "render_ms_median": round(median, 3), "render_ms_best": round(min(render_ms), 3),
            "fps_median": round(1000.0 / median, 1), "fps_best": round(1000.0 / min(render_ms), 1),
            "floor_ms_median": round(floor, 3), "floor_fps_median": round(1000.0 / floor, 1),
            "ratio_to_floor": round(median / floor, 2),
        })
        print(f"{name:16s} {w}x{h}: {median:6.2f} ms/frame ({1000 / median:6.1f} fps, best {1000 / min(render_ms):6.1f}); "
              f"floor {floor:5.2f} ms ({1000 / floor:6.1f} fps); x{median / floor:4.2f} the floor; bake {bake_s:.2f} s")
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
    args = parser.parse_args()
    cv2.setNumThreads(1)
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    print(f"one core (cv2.setNumThreads(1)); load average {load[0]:.2f} on {os.cpu_count()} cores")
    rows = bench_world("default", SIZES, args.rounds)
    rows += bench_world("default-people", SIZES[:1], args.rounds)
    small = rows[0]
    met = small["fps_median"] >= TARGET_FPS_320
    print(f"target >= {TARGET_FPS_320:.0f} fps at 320x240: {'met' if met else 'NOT met'} "
          f"({small['fps_median']} fps median)")
    report = {"target_fps_320x240": TARGET_FPS_320, "target_met": met, "threads": 1,
              "load_average_1min": round(load[0], 2), "cpu_count": os.cpu_count(), "results": rows}
    if args.views is not None:
        report["views"] = write_views(args.views)
        print("wrote " + ", ".join(report["views"]))
    Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

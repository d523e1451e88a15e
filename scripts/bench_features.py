"""How fast is the PHOG descriptor, and how good? Figures for issue "Seeing and learning".

Measured in one run, on the same pictures, single-threaded (cv2.setNumThreads(1)):

* floor: the bare OpenCV calls any PHOG pipeline needs (cvtColor, equalizeHist,
  GaussianBlur 5x5, Canny, Sobel x and y as float32, cartToPolar); the pipeline's
  per-picture time is reported as a ratio to it (target <= 1.25 at 320x240 and 640x480);
* straightforward: the same maths written plainly (full-image polar gradients, one
  masked bincount per cell of every level), the baseline our vectorised voting
  replaces;
* scikit-image: ``skimage.feature.hog`` run once per pyramid level (three times),
  if scikit-image is installed (target: ours >= 15x faster);
* OpenCV threads: Canny with OpenCV's default thread count vs one thread, optionally
  while ``--busy-cores`` extra processes keep cores busy, as on the robot;
* extraction: a folder of pictures through FeatureExtractor with 1 and 2 worker
  processes, then again from the cache;
* quality: for both gradient sources ("smoothed", Bosch; "edges", the thesis read
  literally), how often a picture's nearest descriptor shows the same place.

Pictures: those under ``--pictures`` if given; else the simulator's renderings of
the default world's labelled places (thesis 5.3; for quality also on the room's
other days); without the simulator, synthesised scenes from its wall textures (a
textured back wall with doors, posters and shelves, a perspective tiled floor,
boxes) under changed light with sensor noise.

The pictures come from ``feature_pictures`` beside this script.

Usage: python scripts/bench_features.py [--json bench_features.json] [--reps 150]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from brain.extraction import FeatureExtractor
from brain.learning.phog import PhogSettings, phog_descriptor
from feature_pictures import SIZES, bench_pictures, rendered_shots, simulator_available, synthetic_scene, view_of

SETTINGS = PhogSettings()


# ---------------------------------------------------------------- pipelines


def floor_calls(image: np.ndarray) -> None:
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    smoothed = cv2.GaussianBlur(cv2.equalizeHist(gray), (5, 5), 1.25)
    cv2.Canny(smoothed, 1, 128)
    gx = cv2.Sobel(smoothed, cv2.CV_32F, 1, 0)
    gy = cv2.Sobel(smoothed, cv2.CV_32F, 0, 1)
    cv2.cartToPolar(gx, gy, angleInDegrees=True)


def straightforward_phog(image: np.ndarray) -> np.ndarray:
    """The same descriptor written plainly: polar gradients of the whole picture,
    then one masked histogram per cell of every level."""
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    smoothed = cv2.GaussianBlur(cv2.equalizeHist(gray), (5, 5), 1.25)
    edges = cv2.Canny(smoothed, 1, 128)
    gx = cv2.Sobel(smoothed, cv2.CV_32F, 1, 0, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(smoothed, cv2.CV_32F, 0, 1, borderType=cv2.BORDER_REPLICATE)
    magnitude, angle = cv2.cartToPolar(gx, -gy, angleInDegrees=True)
    bins = np.floor(angle / 45.0 + 0.5).astype(np.int64) % 8
    weights = np.where(edges > 0, magnitude, 0)
    height, width = gray.shape
    parts = []
    for n in (1, 2, 4):
        for r in range(n):
            for c in range(n):
                rows = slice(r * height // n, (r + 1) * height // n)
                cols = slice(c * width // n, (c + 1) * width // n)
                parts.append(np.bincount(bins[rows, cols].ravel(), weights=weights[rows, cols].ravel(), minlength=8))
    vector = np.concatenate(parts)
    return (vector / max(np.linalg.norm(vector), 1e-12)).astype(np.float32)


def skimage_pyramid(hog):
    def run(image: np.ndarray) -> None:
        gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        height, width = gray.shape
        for n in (1, 2, 4):
            hog(gray, orientations=8, pixels_per_cell=(height // n, width // n), cells_per_block=(1, 1), feature_vector=True)

    return run


def interleaved_ms(functions: dict, images: list[np.ndarray], reps: int) -> dict[str, dict[str, float]]:
    """Median per-picture time [ms] of each function, measured in turn on each
    picture and in a rotating order, so machine noise hits all alike; also the
    median of the per-measurement ratios to the first function."""
    names = list(functions)
    times = {name: [] for name in names}
    for rep in range(reps):
        for image in images:
            order = names[rep % len(names):] + names[: rep % len(names)]
            for name in order:
                start = time.perf_counter()
                functions[name](image)
                times[name].append(time.perf_counter() - start)
    base = times[names[0]]
    return {
        name: {
            "median_ms": 1e3 * statistics.median(values),
            "ratio_to_" + names[0]: statistics.median(v / b for v, b in zip(values, base)),
        }
        for name, values in times.items()
    }


# ---------------------------------------------------------------- sections


def timing_section(images_by_size: dict[tuple[int, int], list[np.ndarray]], reps: int) -> dict:
    cv2.setNumThreads(1)
    functions = {"floor": floor_calls, "phog": lambda im: phog_descriptor(im, SETTINGS), "straightforward": straightforward_phog}
    try:
        from skimage.feature import hog

        functions["skimage_hog_x3"] = skimage_pyramid(hog)
    except ImportError:
        print("scikit-image is not installed: skipping the skimage.feature.hog comparison (pip install scikit-image)")
    results = {}
    for width, height in SIZES:
        sized = images_by_size[(width, height)]
        check = np.abs(phog_descriptor(sized[0], SETTINGS) - straightforward_phog(sized[0])).max()
        edge_share = float(np.mean([np.count_nonzero(phog_stages_edges(im)) / (width * height) for im in sized]))
        slow = {k: v for k, v in functions.items() if k == "skimage_hog_x3"}
        fast = {k: v for k, v in functions.items() if k not in slow}
        figures = interleaved_ms(fast, sized, reps)
        if slow:
            paired = interleaved_ms({"phog": fast["phog"], **slow}, sized, max(3, reps // 10))
            figures["skimage_hog_x3"] = {"median_ms": paired["skimage_hog_x3"]["median_ms"],
                                         "times_slower_than_phog": paired["skimage_hog_x3"]["ratio_to_phog"]}
        figures["phog_vs_straightforward_max_abs_difference"] = float(check)
        figures["edge_pixel_share"] = edge_share
        results[f"{width}x{height}"] = figures
    return results


def phog_stages_edges(image: np.ndarray) -> np.ndarray:
    smoothed = cv2.GaussianBlur(cv2.equalizeHist(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)), (5, 5), 1.25)
    return cv2.Canny(smoothed, 1, 128)


def _burn(stop_at: float) -> None:
    while time.perf_counter() < stop_at:
        pass


def threads_section(images_by_size: dict[tuple[int, int], list[np.ndarray]], reps: int, default_threads: int, busy_cores: int) -> dict:
    """Canny with OpenCV's default thread pool vs one thread, idle and busy."""
    results = {"default_threads": default_threads}
    width, height = SIZES[1]
    smoothed = [cv2.GaussianBlur(cv2.equalizeHist(cv2.cvtColor(im, cv2.COLOR_BGR2GRAY)), (5, 5), 1.25)
                for im in images_by_size[(width, height)]]

    def canny_with(threads: int):
        def run(image):
            cv2.setNumThreads(threads)
            cv2.Canny(image, 1, 128)
        return run

    conditions = [("idle", 0)] + ([("busy", busy_cores)] if busy_cores > 0 else [])
    for label, burners in conditions:
        context = multiprocessing.get_context("spawn")
        stop_at = time.perf_counter() + 60.0
        workers = [context.Process(target=_burn, args=(stop_at,), daemon=True) for _ in range(burners)]
        for worker in workers:
            worker.start()
        try:
            figures = interleaved_ms({"one_thread": canny_with(1), "default_threads": canny_with(default_threads)}, smoothed, reps)
        finally:
            for worker in workers:
                worker.terminate()
                worker.join()
        results[f"{label}_{width}x{height}"] = {
            "one_thread_ms": figures["one_thread"]["median_ms"],
            "default_threads_ms": figures["default_threads"]["median_ms"],
            "default_over_one_thread": figures["default_threads"]["ratio_to_one_thread"],
            "extra_busy_processes": burners,
        }
    cv2.setNumThreads(1)
    return results


def extraction_section(images_by_size: dict[tuple[int, int], list[np.ndarray]], count: int) -> dict:
    """Seconds to describe ``count`` 320x240 PNG pictures: 1 and 2 workers, then cached."""
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        paths = []
        rng = np.random.default_rng(0)
        for i in range(count):
            images = images_by_size[SIZES[0]]
            image = images[i % len(images)]
            noisy = np.clip(image.astype(np.int16) + rng.integers(-2, 3, image.shape), 0, 255).astype(np.uint8)
            path = Path(folder) / f"{i:06d}.png"
            cv2.imwrite(str(path), noisy)
            paths.append(path)
        for workers in (1, 2):
            cache = Path(folder) / f"cache{workers}"
            extractor = FeatureExtractor(SETTINGS, cache_dir=cache, workers=workers)
            start = time.perf_counter()
            extractor.extract(paths)
            results[f"workers_{workers}_s"] = time.perf_counter() - start
            if workers == 2:
                start = time.perf_counter()
                extractor.extract(paths)
                results["cached_s"] = time.perf_counter() - start
    results["pictures"] = count
    results["workers_2_speedup"] = results["workers_1_s"] / results["workers_2_s"]
    return results


def quality_section(places: int, views: int) -> dict:
    """Leave-one-out nearest-neighbour place recognition: the fraction of pictures
    whose nearest other descriptor shows the same place, and the mean distance
    between places over the mean distance within one."""
    if simulator_available():
        names, pictures = rendered_shots(views, seed=11, size=SIZES[0], days=True)
        labels = np.unique(names, return_inverse=True)[1]
        results = {"pictures": "sim: the default world's labelled places, jittered, on its other days"}
    else:
        rng = np.random.default_rng(1)
        scenes = [synthetic_scene(1000 + p, 760, 570) for p in range(places)]
        pictures = [view_of(scenes[p], rng, *SIZES[0], shift=0.06, zoom_range=0.1) for p in range(places) for _ in range(views)]
        labels = np.repeat(np.arange(places), views)
        results = {"pictures": "synthesised scenes, shifted, zoomed and relit views"}
    results.update(places=int(labels.max() + 1), views_per_place=views)
    for source in ("smoothed", "edges"):
        settings = PhogSettings(gradient_source=source)
        X = np.stack([phog_descriptor(p, settings) for p in pictures]).astype(np.float64)
        distances = np.sqrt(np.maximum(((X[:, None, :] - X[None, :, :]) ** 2).sum(-1), 0))
        np.fill_diagonal(distances, np.inf)
        nearest = distances.argmin(axis=1)
        same = labels[:, None] == labels[None, :]
        np.fill_diagonal(same, False)
        other = labels[:, None] != labels[None, :]
        results[source] = {
            "nearest_neighbour_accuracy": float((labels[nearest] == labels).mean()),
            "between_over_within_distance": float(distances[other].mean() / distances[same].mean()),
        }
    return results


# ---------------------------------------------------------------- main


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", default="bench_features.json", help="where to write the figures")
    parser.add_argument("--reps", type=int, default=150, help="timing repetitions per picture")
    parser.add_argument("--images", type=int, default=6, help="pictures to time on")
    parser.add_argument("--pictures", default=None, help="a folder of real pictures to time on instead")
    parser.add_argument("--busy-cores", type=int, default=0, help="extra busy processes for the OpenCV threads test")
    parser.add_argument("--extract", type=int, default=320, help="pictures in the extraction test (0 = skip)")
    parser.add_argument("--places", type=int, default=30, help="places in the quality test without the simulator (0 = skip)")
    parser.add_argument("--views", type=int, default=8, help="pictures per place in the quality test")
    args = parser.parse_args()

    default_threads = cv2.getNumThreads()
    source, images = bench_pictures(args)
    load = os.getloadavg()[0]
    report = {"pictures": source, "cpu_count": os.cpu_count(), "load_average_1min_at_start": load,
              "opencv": cv2.__version__, "python": sys.version.split()[0], "settings": SETTINGS.to_dict()}
    print(f"pictures: {source}; OpenCV {cv2.__version__}, default threads {default_threads}, "
          f"{os.cpu_count()} cores, load average {load:.1f} at start")

    report["timing"] = timing_section(images, args.reps)
    for size, figures in report["timing"].items():
        print(f"\n{size} (edge pixels {100 * figures['edge_pixel_share']:.1f} %, single-threaded):")
        print(f"  floor (bare OpenCV calls)   {figures['floor']['median_ms']:7.3f} ms")
        print(f"  phog_descriptor             {figures['phog']['median_ms']:7.3f} ms   x{figures['phog']['ratio_to_floor']:.2f} floor (target <= 1.25)")
        print(f"  straightforward numpy       {figures['straightforward']['median_ms']:7.3f} ms   x{figures['straightforward']['ratio_to_floor']:.2f} floor"
              f"   (same vector within {figures['phog_vs_straightforward_max_abs_difference']:.1e})")
        if "skimage_hog_x3" in figures:
            print(f"  skimage.feature.hog x3      {figures['skimage_hog_x3']['median_ms']:7.3f} ms   "
                  f"{figures['skimage_hog_x3']['times_slower_than_phog']:.1f}x slower than phog (target >= 15)")

    report["opencv_threads"] = threads_section(images, max(20, args.reps // 3), default_threads, args.busy_cores)
    print(f"\nCanny 640x480, OpenCV default threads ({default_threads}) vs 1:")
    for key, figures in report["opencv_threads"].items():
        if isinstance(figures, dict):
            print(f"  {key:16s} 1 thread {figures['one_thread_ms']:.3f} ms, default {figures['default_threads_ms']:.3f} ms"
                  f"  -> default takes x{figures['default_over_one_thread']:.2f}")

    if args.extract:
        report["extraction"] = extraction_section(images, args.extract)
        e = report["extraction"]
        print(f"\nextraction of {e['pictures']} PNG pictures 320x240: 1 worker {e['workers_1_s']:.2f} s, "
              f"2 workers {e['workers_2_s']:.2f} s (x{e['workers_2_speedup']:.2f}), cached rerun {e['cached_s']:.2f} s")

    if args.places:
        report["quality"] = quality_section(args.places, args.views)
        q = report["quality"]
        print(f"\nplace recognition ({q['pictures']}), {q['places']} places x {q['views_per_place']} views, "
              "leave-one-out nearest neighbour:")
        for source_name in ("smoothed", "edges"):
            f = q[source_name]
            print(f"  gradients of {source_name:8s}: accuracy {f['nearest_neighbour_accuracy']:.3f}, "
                  f"between/within distance {f['between_over_within_distance']:.2f}")

    Path(args.json).write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"\nwrote {args.json}")


if __name__ == "__main__":
    main()

"""The pictures ``bench_features`` measures on: those of a folder, the simulator's
renderings of the default world's labelled places, or, without the simulator,
synthesised scenes from its wall textures under changed light with sensor noise.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import cv2
import numpy as np

SIZES = ((320, 240), (640, 480))  # (width, height) [px]


def synthetic_scene(seed: int, width: int, height: int) -> np.ndarray:
    """A room corner as a robot camera would see it, from the simulator's textures."""
    from sim.textures import texture_tile

    rng = np.random.default_rng(seed)
    horizon = int(height * rng.uniform(0.5, 0.62))
    wall_top = int(height * rng.uniform(0.12, 0.3))
    image = np.zeros((height, width, 3), np.uint8)
    beyond = texture_tile("shelves", _colour(rng), int(rng.integers(1000)))
    image[:wall_top] = _tiled(beyond, width, wall_top, 0.6)
    wall_kind = str(rng.choice(["brick", "wood", "plain", "fabric", "tiles"]))
    image[wall_top:horizon] = _tiled(texture_tile(wall_kind, _colour(rng), int(rng.integers(1000))), width, horizon - wall_top, 0.5)
    floor_tile = _tiled(texture_tile("tiles", _colour(rng), int(rng.integers(1000))), width * 2, height, 0.7)
    source = np.float32([[0, 0], [width * 2, 0], [width * 2, height], [0, height]])
    target = np.float32([[width * 0.3, horizon], [width * 0.7, horizon], [width * 1.6, height * 1.4], [-width * 0.6, height * 1.4]])
    floor = cv2.warpPerspective(floor_tile, cv2.getPerspectiveTransform(source, target), (width, height))
    image[horizon:] = floor[horizon:]
    for _ in range(int(rng.integers(2, 5))):
        kind = str(rng.choice(["poster", "door", "window", "shelves"]))
        tile = texture_tile(kind, _colour(rng), int(rng.integers(1000)))
        w = int(width * rng.uniform(0.1, 0.25))
        h = min(horizon - wall_top, int(w * tile.shape[0] / tile.shape[1]))
        x, y = int(rng.integers(0, width - w)), horizon - h - int(rng.integers(0, max(1, (horizon - wall_top - h) // 2 + 1)))
        image[y:y + h, x:x + w] = cv2.resize(tile, (w, h), interpolation=cv2.INTER_AREA)
    for _ in range(int(rng.integers(1, 4))):
        tile = texture_tile(str(rng.choice(["metal", "fabric", "wood"])), _colour(rng), int(rng.integers(1000)))
        w, h = int(width * rng.uniform(0.08, 0.2)), int(height * rng.uniform(0.1, 0.25))
        x, y = int(rng.integers(0, width - w)), int(rng.integers(horizon - h // 2, height - h))
        image[y:y + h, x:x + w] = cv2.resize(tile, (w, h), interpolation=cv2.INTER_AREA)
    shade = np.linspace(rng.uniform(0.7, 1.0), rng.uniform(0.7, 1.0), width, dtype=np.float32)[None, :, None]
    return np.clip(image * shade, 0, 255).astype(np.uint8)


def _colour(rng: np.random.Generator) -> tuple[int, int, int]:
    return tuple(int(c) for c in rng.integers(40, 220, 3))


def _tiled(tile: np.ndarray, width: int, height: int, scale: float) -> np.ndarray:
    tile = cv2.resize(tile, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    reps = (height // tile.shape[0] + 1, width // tile.shape[1] + 1, 1)
    return np.tile(tile, reps)[:height, :width]


def view_of(scene: np.ndarray, rng: np.random.Generator, width: int, height: int,
            shift: float = 0.02, zoom_range: float = 0.05) -> np.ndarray:
    """The scene seen from nearly the same pose: shifted sideways by ``shift`` of the
    width (standard deviation), closer or farther by up to ``zoom_range``, under
    other light, with sensor noise."""
    big_h, big_w = scene.shape[:2]
    zoom = rng.uniform(1 - zoom_range, 1 + zoom_range)
    crop_w, crop_h = int(big_w * 0.85 * zoom), int(big_h * 0.85 * zoom)
    x = int(np.clip((big_w - crop_w) / 2 + rng.normal(0, big_w * shift), 0, big_w - crop_w))
    y = int(np.clip((big_h - crop_h) / 2 + rng.normal(0, big_h * 0.01), 0, big_h - crop_h))
    view = cv2.resize(scene[y:y + crop_h, x:x + crop_w], (width, height), interpolation=cv2.INTER_AREA).astype(np.float32)
    view = view * rng.uniform(0.65, 1.3) + rng.uniform(-20, 20) + rng.normal(0, 3.0, view.shape)
    return np.clip(view, 0, 255).astype(np.uint8)


def simulator_available() -> bool:
    try:
        for module in ("sim.places", "sim.render"):
            importlib.import_module(module)
    except ImportError:
        return False
    return True


def rendered_shots(per_place: int, seed: int, size: tuple[int, int], days: bool) -> tuple[list[str], list[np.ndarray]]:
    """(place labels, pictures) of the thesis's labelled places (section 5.3) in the
    simulator's default world: each a little off its place, on the room's other days
    if ``days``."""
    from sim.places import day_worlds, plan_shots
    from sim.render import Renderer
    from sim.world import load_world

    worlds = day_worlds("default") if days else [load_world("default")]
    shots = plan_shots(worlds, per_place=per_place, seed=seed)
    renderers = [Renderer(world, width_px=size[0], height_px=size[1], seed=seed) for world in worlds]
    pictures = [renderers[shot.day].render(shot.pose, t_s=shot.t_s, rng=np.random.default_rng([seed, k]))
                for k, shot in enumerate(shots)]
    return [shot.label for shot in shots], pictures


def bench_pictures(args) -> tuple[str, dict[tuple[int, int], list[np.ndarray]]]:
    """(where they come from, {(width, height): BGR pictures})."""
    if args.pictures:
        paths = sorted(p for p in Path(args.pictures).rglob("*") if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
        images = [im for im in (cv2.imread(str(p)) for p in paths[: args.images]) if im is not None]
        if images:
            return f"{len(images)} pictures from {args.pictures}", {
                size: [cv2.resize(im, size, interpolation=cv2.INTER_AREA) for im in images] for size in SIZES}
    if simulator_available():
        by_size = {}
        for size in SIZES:
            _, pictures = rendered_shots(1, seed=7, size=size, days=False)
            by_size[size] = pictures[: args.images]
        return "sim.render pictures of the default world's labelled places", by_size
    scenes = [view_of(synthetic_scene(seed, 760, 570), np.random.default_rng(seed), *SIZES[1]) for seed in range(args.images)]
    return "synthesised scenes from sim.textures (no sim.render)", {
        size: [cv2.resize(im, size, interpolation=cv2.INTER_AREA) for im in scenes] for size in SIZES}


# ---------------------------------------------------------------- pipelines

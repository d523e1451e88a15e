"""``brain map show``: the pose map as a picture, against ground truth when there is one.

    brain map show MODEL -o map.png

draws every placed picture's map pose (blue, with a tick for its heading) and its
loop-closure-relaxed trajectory. When the datasets carry the simulator's
``truth.csv``, the map is rigidly aligned to the truth, the true poses are drawn in
grey with a red line from each true pose to its map pose, and the absolute
trajectory error is printed.
"""

from __future__ import annotations

import math
from pathlib import Path

import click
import cv2
import numpy as np

from brain.learning.errors import LearningError
from brain.model_store import load_pose_model
from brain.map_report import describe_pose_map, map_truth, world_to_map
from brain.learning.pose_graph import compose


def draw_pose_map(poses: np.ndarray, truth: np.ndarray | None, size_px: int = 800, margin_mm: float = 500.0
                  ) -> np.ndarray:
    """A top-down picture of map poses (N, 3) [mm, mm, rad] and, optionally, their
    true poses in the same frame; +y up."""
    points = poses[:, :2] if truth is None else np.vstack([poses[:, :2], truth[:, :2]])
    low = points.min(axis=0) - margin_mm
    high = points.max(axis=0) + margin_mm
    scale = (size_px - 1) / float(np.max(high - low))
    height = int(np.ceil((high[1] - low[1]) * scale)) + 1
    width = int(np.ceil((high[0] - low[0]) * scale)) + 1
    image = np.full((height, width, 3), 255, dtype=np.uint8)

    def px(xy: np.ndarray) -> np.ndarray:
        return np.column_stack([(xy[:, 0] - low[0]) * scale, height - 1 - (xy[:, 1] - low[1]) * scale]).astype(np.int32)

    grid_mm = 500.0
    for x in np.arange(math.floor(low[0] / grid_mm) * grid_mm, high[0], grid_mm):
        cv2.line(image, tuple(px(np.array([[x, low[1]]]))[0]), tuple(px(np.array([[x, high[1]]]))[0]), (235, 235, 235), 1)
    for y in np.arange(math.floor(low[1] / grid_mm) * grid_mm, high[1], grid_mm):
        cv2.line(image, tuple(px(np.array([[low[0], y]]))[0]), tuple(px(np.array([[high[0], y]]))[0]), (235, 235, 235), 1)
    mapped = px(poses[:, :2])
    if truth is not None:
        true = px(truth[:, :2])
        for a, b in zip(true, mapped):
            cv2.line(image, tuple(a), tuple(b), (80, 80, 230), 1, cv2.LINE_AA)
        for p in true:
            cv2.circle(image, tuple(p), 2, (150, 150, 150), -1, cv2.LINE_AA)
    cv2.polylines(image, [mapped.reshape(-1, 1, 2)], False, (230, 190, 150), 1, cv2.LINE_AA)
    ticks = px(compose(poses, np.broadcast_to([120.0, 0.0, 0.0], poses.shape))[:, :2])
    for a, b in zip(mapped, ticks):
        cv2.line(image, tuple(a), tuple(b), (200, 90, 20), 1, cv2.LINE_AA)
        cv2.circle(image, tuple(a), 2, (200, 90, 20), -1, cv2.LINE_AA)
    return image


@click.group("map")
def map_group():
    """The pose map that brain process builds."""


@map_group.command("show")
@click.argument("model_folder", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="PNG to write.")
def show(model_folder: Path, output: Path) -> None:
    """Draw MODEL's pose map (and its error against ground truth, if known)."""
    model = load_pose_model(model_folder)
    truth = map_truth(model)
    if truth is not None:
        poses, found = truth
        # drawn in the map's frame: the truth carried onto the map
        image = draw_pose_map(model.poses[found], compose(world_to_map(model, truth), poses[found]))
        click.echo(describe_pose_map(model, truth)["line"])
    else:
        image = draw_pose_map(model.poses, None)
        click.echo(f"{len(model.poses)} pictures; no ground truth beside the datasets")
    if not cv2.imwrite(str(output), image):
        raise LearningError(f"{output}: cannot write the picture (a .png path in an existing folder?)")
    click.echo(f"wrote {output}")

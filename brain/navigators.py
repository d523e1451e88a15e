"""The one place that turns the config's navigation section into a navigator,
and reads the goal picture it is given.

``navigation.navigator`` chooses between the pose map (odometry fused with
vision, ``brain.learning.pose_navigator``) and the thesis's cluster states
(``brain.learning.navigator``); the daemon, the standalone commands and the
experiments all open theirs here.

A goal picture must be of the training pictures' size: PHOG's edges and cells are
measured in pixels. One of the same shape but larger (640 x 480 for a 320 x 240
model) is scaled down to it, with a notice; any other size is refused.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import cv2
import numpy as np

from brain.config import BrainConfig, ConfigError
from brain.errors import GoalPictureError


def open_navigator(config: BrainConfig, model_folder: str | os.PathLike | None = None,
                   planner: str | None = None, rng: np.random.Generator | None = None, **pose_options):
    """A fresh navigator on the model folder (default: navigation.model)."""
    nav = config.navigation
    folder = model_folder or nav.model
    planner = planner or nav.planner
    if nav.navigator == "pose-map":
        from brain.model_store import has_pose_model, load_pose_model
        from brain.learning.pose_navigator import PLANNERS, PoseNavigator

        if planner not in PLANNERS:
            raise ConfigError(f"navigation.planner: {planner} works with navigation.navigator: clusters; "
                              f"the pose map plans with {' or '.join(PLANNERS)}")
        if not has_pose_model(folder):
            from brain.learning.errors import LearningError

            raise LearningError(f"{folder}: no pose map in this model; rebuild it with 'brain process' "
                                f"(or set navigation.navigator: clusters)")
        return PoseNavigator(load_pose_model(folder), epsilon=nav.epsilon, planner=planner, rng=rng, **pose_options)
    from brain.learning.navigator import Navigator
    from brain.model_store import load_model

    options = {**config.navigator_options(), "planner": planner}
    return Navigator(load_model(folder), rng=rng, **options)


def model_folder_of(config: BrainConfig, model_folder: str | os.PathLike | None = None) -> Path:
    return Path(model_folder or config.navigation.model)


def load_goal_picture(path: str | os.PathLike, model_folder: str | os.PathLike) -> tuple[np.ndarray, str | None]:
    """The goal picture file at the model's picture size, and a notice if it was resized."""
    from memory.dataset import load_picture

    return fit_goal_picture(load_picture(path), str(path), model_folder)


def fit_goal_picture(image: np.ndarray, where: str, model_folder: str | os.PathLike) -> tuple[np.ndarray, str | None]:
    """``image`` at the size of the pictures the model was learnt from: as it is,
    scaled down (same shape, larger; the notice says so), or GoalPictureError."""
    size = training_picture_size(model_folder)
    height, width = image.shape[:2]
    if size is None or (width, height) == size:
        return image, None
    model_width, model_height = size
    same_shape = abs(width * model_height - height * model_width) <= 0.01 * width * model_height
    if same_shape and width > model_width:
        resized = cv2.resize(image, (model_width, model_height), interpolation=cv2.INTER_AREA)
        return resized, (f"{where}: the goal picture is {width} x {height} px, the model's pictures "
                         f"{model_width} x {model_height} px: scaled down to {model_width} x {model_height}")
    raise GoalPictureError(f"{where}: the goal picture is {width} x {height} px but the model {model_folder} was "
                           f"learnt from {model_width} x {model_height} px pictures; take it with the training "
                           f"camera or scale it to {model_width} x {model_height}")


def training_picture_size(model_folder: str | os.PathLike) -> tuple[int, int] | None:
    """(width, height) [px] of the model's training pictures: recorded by
    ``brain process``, or, for older models, read from the first picture of the
    first dataset it names; None when neither is there."""
    from brain.model_store import MODEL_FILE, POSE_MODEL_FILE

    folder = Path(model_folder)
    for name in (POSE_MODEL_FILE, MODEL_FILE):
        try:
            provenance = json.loads((folder / name).read_text(encoding="utf-8")).get("provenance", {})
        except (OSError, UnicodeDecodeError, ValueError, AttributeError):
            continue
        size = provenance.get("picture_size_px") if isinstance(provenance, dict) else None
        if isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) and v > 0 for v in size):
            return size[0], size[1]
        for dataset in provenance.get("datasets", []) if isinstance(provenance, dict) else []:
            found = _first_picture_size(Path(str(dataset.get("folder", ""))) / "pictures")
            if found is not None:
                return found
    return None


def _first_picture_size(pictures: Path) -> tuple[int, int] | None:
    try:
        first = min((p for p in pictures.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg")), default=None)
    except OSError:
        return None
    image = None if first is None else cv2.imread(str(first), cv2.IMREAD_UNCHANGED)
    return None if image is None else (int(image.shape[1]), int(image.shape[0]))

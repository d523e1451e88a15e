"""The one place that turns the config's navigation section into a navigator.

``navigation.navigator`` chooses between the pose map (odometry fused with
vision, ``brain.learning.pose_navigator``) and the thesis's cluster states
(``brain.learning.navigator``); the daemon, the standalone commands and the
experiments all open theirs here.
"""

from __future__ import annotations

import os

import numpy as np

from brain.config import BrainConfig, ConfigError


def open_navigator(config: BrainConfig, model_folder: str | os.PathLike | None = None,
                   planner: str | None = None, rng: np.random.Generator | None = None, **pose_options):
    """A fresh navigator on the model folder (default: navigation.model)."""
    nav = config.navigation
    folder = model_folder or nav.model
    planner = planner or nav.planner
    if nav.navigator == "pose-map":
        from brain.learning.model_store import has_pose_model, load_pose_model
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

    options = {**config.navigator_options(), "planner": planner}
    return Navigator.load(folder, rng=rng, **options)

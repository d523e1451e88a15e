"""The pose map against ground truth: where the simulator says the pictures were
really taken (``truth.csv`` beside each dataset), and the figures SLAM benchmarks
report. For the experimenter and for people: nothing in the brain reads truth."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.map_quality import align_rigid
from brain.learning.pose_graph import inverse
from brain.learning.pose_map import PoseMapResult


def map_truth(model) -> tuple[np.ndarray, np.ndarray] | None:
    """The true poses (N, 3) [mm, mm, rad] of a pose model's pictures, from the
    truth.csv files the simulator wrote beside each dataset, and the mask of the
    pictures found there; None if fewer than three are (no dataset has truth).
    Read it once and hand it to ``describe_pose_map`` and ``world_to_map``."""
    return pictures_truth(model.pictures)


def pictures_truth(pictures) -> tuple[np.ndarray, np.ndarray] | None:
    """``map_truth`` of pictures given by their paths (dataset/pictures/NAME)."""
    truths: dict[str, tuple[float, float, float]] = {}
    for folder in {str(Path(p).parent.parent) for p in pictures}:
        path = Path(folder) / "truth.csv"
        if not path.is_file():
            continue
        with open(path, newline="") as handle:
            for row in csv.DictReader(handle):
                truths[str(Path(folder) / row["picture"])] = (
                    float(row["true_x_mm"]), float(row["true_y_mm"]), math.radians(float(row["true_theta_deg"])))
    found = np.array([p in truths for p in pictures], dtype=bool)
    if found.sum() < 3:  # too few to align a map on
        return None
    poses = np.array([truths.get(p, (np.nan, np.nan, np.nan)) for p in pictures])
    return poses, found


def truth_as_map(data, pictures) -> PoseMapResult:
    """The experimenter's map (``brain benchmark navigation --map-from-truth``):
    every picture where the simulator says it was taken, instead of where the
    pictures and odometry put it, so that what fails on it is localization or
    planning, not the map (as the oracle row leaves out localization). Pictures
    without truth are left out of the map; LearningError if none has any."""
    truth = pictures_truth(pictures)
    if truth is None:
        folders = sorted({str(Path(p).parent.parent) for p in pictures})
        raise LearningError(f"{', '.join(folders)}: no truth.csv beside the dataset (the simulator writes one): "
                            "a map from the truth needs a simulated dataset")
    poses, found = truth
    return PoseMapResult(np.where(found[:, None], poses, 0.0), found, np.zeros((0, 2), dtype=np.int64), 0, 0)


_READ = object()  # "read the truth files yourself"


def describe_pose_map(model, truth=_READ) -> dict:
    """The pose map's figures, against ground truth when the datasets have it."""
    from brain.learning.map_quality import trajectory_error

    provenance = model.provenance
    report = {"pictures": provenance.get("pictures"), "placed": provenance.get("placed"),
              "loop_closures": provenance.get("loop_closures"), "segments": provenance.get("segments"),
              "loops_closed": provenance.get("loops_closed"), "loops_refused": provenance.get("loops_refused"),
              "map_from": provenance.get("map_from", "pictures")}
    if report["map_from"] == "truth":
        line = f"made from the simulator's truth, not the pictures: {report['placed']} of {report['pictures']} pictures"
    else:
        line = (f"{report['placed']} of {report['pictures']} pictures placed ({report['segments']} odometry "
                f"segments), {report['loop_closures']} loop closures")
        if report["loops_closed"] is not None:
            line += (f" ({report['loops_closed']} loops closed by a vote, {report['loops_refused']} votes refused "
                     "as farther than the drift allows)")
    truth = map_truth(model) if truth is _READ else truth
    if truth is not None:
        poses, found = truth
        error = trajectory_error(model.poses[found], poses[found])
        report.update(ate_rmse_mm=error.rmse_mm, ate_median_mm=error.median_mm,
                      heading_rmse_deg=error.heading_rmse_deg, within_step=error.within_step)
        line += (f"; against ground truth: ATE {error.rmse_mm:.0f} mm RMS (median {error.median_mm:.0f} mm), "
                 f"heading {error.heading_rmse_deg:.1f} deg RMS, {100 * error.within_step:.1f}% within a step")
    report["line"] = line
    return report


def world_to_map(model, truth=_READ) -> np.ndarray | None:
    """The rigid transform from the simulator's world frame into the map's, fitted
    on the training pictures' true poses; None without ground truth."""
    truth = map_truth(model) if truth is _READ else truth
    if truth is None:
        return None
    poses, found = truth
    return inverse(align_rigid(model.poses[found], poses[found]))


def truth_frame(model, truth=_READ):
    """The world carried into the map through its nearest training pictures (``TruthFrame``: the oracle's
    pose, the check of every belief), fitted on the pictures' true poses; None without ground truth."""
    from brain.truth_frame import TruthFrame

    truth = map_truth(model) if truth is _READ else truth
    if truth is None:
        return None
    poses, found = truth
    return TruthFrame(model.poses[found], poses[found])

"""How good a map and a localizer are against ground truth, as SLAM benchmarks say it.

* Absolute trajectory error (Sturm et al. 2012, the TUM RGB-D benchmark): the map's
  poses rigidly aligned to the true ones (least squares, Umeyama 1991 without
  scale), then the RMS of the remaining position errors.
* Place recognition precision-recall: every candidate pair of pictures ranked by
  appearance distance; a pair is truly the same place when the pictures were taken
  within a step and 45 degrees of each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brain.learning.pose_graph import compose, wrap


def align_rigid(estimated: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """The rigid transform (x, y, theta) that best carries ``estimated`` poses (N, 3)
    onto ``truth`` (N, 3), positions in the least-squares sense."""
    e, t = np.asarray(estimated, float)[:, :2], np.asarray(truth, float)[:, :2]
    ce, ct = e.mean(axis=0), t.mean(axis=0)
    h = (e - ce).T @ (t - ct)
    angle = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(angle), math.sin(angle)
    shift = ct - np.array([[c, -s], [s, c]]) @ ce
    return np.array([shift[0], shift[1], angle])


@dataclass(frozen=True)
class TrajectoryError:
    rmse_mm: float
    median_mm: float
    heading_rmse_deg: float
    within_step: float  # share of poses within 500 mm and 45 deg of the truth
    alignment: tuple[float, float, float]  # map -> truth (mm, mm, rad)


def trajectory_error(estimated: np.ndarray, truth: np.ndarray, step_mm: float = 500.0) -> TrajectoryError:
    transform = align_rigid(estimated, truth)
    aligned = compose(transform, np.asarray(estimated, float))
    distance = np.hypot(*(aligned[:, :2] - truth[:, :2]).T)
    heading = np.abs(wrap(aligned[:, 2] - truth[:, 2]))
    within = float(np.mean((distance <= step_mm) & (heading <= math.radians(45.0))))
    return TrajectoryError(float(np.sqrt(np.mean(distance ** 2))), float(np.median(distance)),
                           float(np.degrees(np.sqrt(np.mean(heading ** 2)))), within,
                           tuple(float(v) for v in transform))


def same_place(a: np.ndarray, b: np.ndarray, step_mm: float = 500.0, max_deg: float = 45.0) -> np.ndarray:
    """True where true poses a and b (K, 3) lie within a step and ``max_deg``."""
    return (np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]) <= step_mm) & \
           (np.abs(wrap(a[:, 2] - b[:, 2])) <= math.radians(max_deg))


def precision_recall(distances: np.ndarray, correct: np.ndarray, total_positives: int | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(thresholds, precision, recall, AUC) of pairs ranked by ascending distance;
    recall counts against ``total_positives`` (default: the correct pairs given)."""
    order = np.argsort(distances, kind="stable")
    hits = np.cumsum(np.asarray(correct, bool)[order])
    ranks = np.arange(1, len(order) + 1)
    positives = int(total_positives if total_positives is not None else hits[-1] if len(hits) else 0)
    precision = hits / ranks
    recall = hits / max(positives, 1)
    auc = float(np.sum(np.diff(np.concatenate([[0.0], recall])) * precision)) if len(order) else 0.0
    return np.asarray(distances)[order], precision, recall, auc

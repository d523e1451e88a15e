"""States: the discrete places the transition model and the planners work on.

A state is a cluster of feature vectors (thesis 4.3). ``cluster_states`` groups the
training pictures' vectors (optionally PCA-projected first, thesis 5.3) with neural
gas or K-means; the resulting ``StateQuantizer`` tells, for a new picture's vector,
which state the robot is most likely in (its nearest centre) and how much to trust
that answer.

Confidence in [0, 1] is the product of two readings:

* familiarity: how the distance d1 to the nearest centre compares with that
  state's radius r (the root mean square distance of its training vectors to the
  centre): 1 while d1 <= r, then ``exp(-(d1 / r - 1))``, so a scene three radii away
  scores 0.14 and one ten radii away 1e-4: an unfamiliar scene;
* margin: ``1 - (d1 / d2)^2`` with d2 the distance to the second-nearest centre:
  1 when the vector sits on its centre, 0 when two states are equally near.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.kmeans import as_feature_matrix, fit_kmeans, nearest_centres
from brain.learning.neural_gas import fit_neural_gas
from brain.learning.pca import PCAProjection

METHODS = ("neural-gas", "kmeans")


def estimate_cluster_count(area_mm2: float, step_mm: float, headings: int = 4) -> int:
    """Number of states for an arena (thesis 4.3): one per step-sized square cell
    of the floor and per heading, i.e. ``area / step^2 * headings`` (the thesis
    writes "divide l x w by the step size", which only counts cells when the step
    is squared). 4 m x 4 m with 500 mm steps: 64 cells x 4 headings = 256."""
    if not (area_mm2 > 0 and math.isfinite(area_mm2)):
        raise LearningError(f"arena area must be a positive number of mm^2, not {area_mm2!r}")
    if not (step_mm > 0 and math.isfinite(step_mm)):
        raise LearningError(f"step size must be a positive number of mm, not {step_mm!r}")
    if isinstance(headings, bool) or not isinstance(headings, int) or headings < 1:
        raise LearningError(f"headings must be a whole number >= 1, not {headings!r}")
    return max(1, round(area_mm2 / (step_mm * step_mm) * headings))


def count_lattice_poses(poses: np.ndarray, step_mm: float, headings: int = 4) -> int:
    """Distinct step-sized cells x headings that ``poses`` (N, 3) (x_mm, y_mm,
    theta_rad) stand on: the explored extent in the thesis's unit of one state per
    cell and heading, measured instead of assumed."""
    if not (step_mm > 0 and math.isfinite(step_mm)):
        raise LearningError(f"step size must be a positive number of mm, not {step_mm!r}")
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    poses = poses[np.all(np.isfinite(poses), axis=1)]
    if len(poses) == 0:
        return 0
    cells = np.round(poses[:, :2] / step_mm).astype(np.int64)
    turns = np.round(poses[:, 2] / (2.0 * math.pi / headings)).astype(np.int64) % headings
    return int(len(np.unique(np.column_stack([cells, turns]), axis=0)))


@dataclass(frozen=True)
class Localization:
    state: int  # index of the nearest centre
    distance: float  # Euclidean distance to it, in the clustering space
    distances: np.ndarray  # (n_states,) float32 Euclidean distances to every centre
    confidence: float  # in [0, 1]: familiarity x margin (module docstring)


class StateQuantizer:
    """Nearest-centre quantizer over ``centres`` (k, d), in the PCA space when a
    ``projection`` is given; ``radii`` (k,) are the states' training radii (same
    space), used by the familiarity part of the confidence."""

    def __init__(
        self,
        centres: np.ndarray,
        projection: PCAProjection | None = None,
        radii: np.ndarray | None = None,
    ) -> None:
        self.centres = as_feature_matrix(centres, "state centres")
        self.projection = projection
        if projection is not None and projection.n_components != self.centres.shape[1]:
            raise LearningError(
                f"state centres have {self.centres.shape[1]} dimensions but the PCA projects on "
                f"{projection.n_components}; the model folder is damaged, rebuild it"
            )
        if radii is None:
            self.radii = None
        else:
            radii = np.asarray(radii, dtype=np.float64)
            if radii.shape != (self.centres.shape[0],) or not np.all(np.isfinite(radii)) or np.any(radii < 0):
                raise LearningError(
                    f"state radii must be {self.centres.shape[0]} non-negative numbers, not shape {radii.shape}"
                )
            self.radii = radii

    @property
    def n_states(self) -> int:
        return int(self.centres.shape[0])

    @property
    def input_dimension(self) -> int:
        """Length of the feature vectors this quantizer accepts."""
        if self.projection is not None:
            return int(self.projection.mean.shape[0])
        return int(self.centres.shape[1])

    def _space(self, X: np.ndarray) -> np.ndarray:
        array = np.asarray(X)
        if array.ndim != 2 or array.shape[1] != self.input_dimension:
            raise LearningError(
                f"the states were learnt from {self.input_dimension}-dimensional feature vectors, "
                f"not shape {array.shape}; extract features with the model's settings"
            )
        array = as_feature_matrix(array)
        return array if self.projection is None else self.projection.project(array)

    def embed(self, x: np.ndarray) -> np.ndarray:
        """One feature vector in the space the centres live in (after PCA, if any)."""
        return self._space(np.asarray(x).reshape(1, -1))[0]

    def assign(self, X: np.ndarray) -> np.ndarray:
        """(N,) int64 state of each row of ``X``."""
        labels, _ = nearest_centres(self._space(X), self.centres)
        return labels

    def localize(self, x: np.ndarray) -> Localization:
        """The state of one feature vector (D,) and how sure that is."""
        vector = np.asarray(x)
        if vector.ndim != 1:
            raise LearningError(f"localize takes one feature vector, not shape {vector.shape}")
        point = self._space(vector[None, :]).astype(np.float64)
        distances = np.sqrt(np.sum((self.centres.astype(np.float64) - point) ** 2, axis=1))
        state = int(np.argmin(distances))
        nearest = float(distances[state])
        return Localization(
            state=state,
            distance=nearest,
            distances=distances.astype(np.float32),
            confidence=self._confidence(state, distances),
        )

    def _confidence(self, state: int, distances: np.ndarray) -> float:
        nearest = float(distances[state])
        if self.n_states > 1:
            second = float(np.partition(distances, 1)[1])
            margin = 1.0 - (nearest / second) ** 2 if second > 0 else 0.0
        else:
            margin = 1.0
        familiarity = 1.0
        if self.radii is not None:
            radius = float(self.radii[state])
            if radius > 0:
                familiarity = math.exp(-max(0.0, nearest / radius - 1.0))
            else:
                familiarity = 1.0 if nearest == 0 else 0.0
        return float(min(1.0, max(0.0, margin * familiarity)))

    def to_arrays(self) -> dict[str, np.ndarray]:
        arrays = {"centres": self.centres}
        if self.radii is not None:
            arrays["radii"] = self.radii
        if self.projection is not None:
            arrays.update({f"pca_{name}": value for name, value in self.projection.to_arrays().items()})
        return arrays

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "StateQuantizer":
        if "centres" not in arrays:
            raise LearningError("state arrays lack 'centres'; the model folder is incomplete, rebuild it")
        pca_arrays = {name[4:]: value for name, value in arrays.items() if name.startswith("pca_")}
        projection = PCAProjection.from_arrays(pca_arrays) if pca_arrays else None
        return cls(arrays["centres"], projection=projection, radii=arrays.get("radii"))


def state_radii(X: np.ndarray, centres: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Root mean square distance of each state's training vectors to its centre; a
    state with fewer than two vectors borrows the median radius of the others."""
    k = centres.shape[0]
    diff = X.astype(np.float64) - centres[labels]
    sq = np.einsum("ij,ij->i", diff, diff)
    counts = np.bincount(labels, minlength=k)
    sums = np.bincount(labels, weights=sq, minlength=k)
    radii = np.sqrt(sums / np.maximum(counts, 1))
    reliable = counts >= 2
    if reliable.any():
        radii[~reliable] = np.median(radii[reliable])
    return radii


def cluster_states(
    X: np.ndarray,
    method: str = "neural-gas",
    k: int = 300,
    pca: int | None = None,
    seed: int = 0,
    **options,
) -> StateQuantizer:
    """Learn ``k`` states from feature vectors ``X`` (N, D) with ``method``
    ("neural-gas" or "kmeans"), optionally after projecting on ``pca`` principal
    components; ``options`` go to ``fit_neural_gas`` / ``fit_kmeans``."""
    if method not in METHODS:
        raise LearningError(f"clustering method must be one of {', '.join(METHODS)}, not {method!r}")
    X = as_feature_matrix(X)
    projection = None if pca is None else PCAProjection.fit(X, pca)
    space = X if projection is None else projection.project(X)
    fit = fit_neural_gas if method == "neural-gas" else fit_kmeans
    result = fit(space, k, seed, **options)
    return StateQuantizer(result.centres, projection=projection, radii=state_radii(space, result.centres, result.labels))


__all__ = [
    "Localization",
    "METHODS",
    "StateQuantizer",
    "cluster_states",
    "count_lattice_poses",
    "estimate_cluster_count",
    "state_radii",
]

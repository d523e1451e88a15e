"""Principal component projection of feature vectors before clustering (thesis 5.3:
168-dimensional PHOG vectors projected on the 20 eigenvectors with the largest
eigenvalues).

Fitted by the singular value decomposition of the centred data, which gives the
covariance eigenvectors without forming the D x D covariance matrix. Each
component's sign is fixed (its largest-magnitude loading is positive) so the same
data always give the same projection, whatever the LAPACK build.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brain.learning.errors import LearningError
from brain.learning.kmeans import as_feature_matrix


@dataclass(frozen=True)
class PCAProjection:
    mean: np.ndarray  # (D,) float64: the training data's mean vector
    components: np.ndarray  # (n_components, D) float64: orthonormal rows, largest variance first
    explained_variance: np.ndarray  # (n_components,) float64: variance along each component
    total_variance: float  # sum of the training data's per-dimension variances

    @classmethod
    def fit(cls, X: np.ndarray, n_components: int) -> "PCAProjection":
        X = as_feature_matrix(X).astype(np.float64)
        n_points, dims = X.shape
        most = min(n_points, dims)
        if isinstance(n_components, bool) or not isinstance(n_components, (int, np.integer)) or not 1 <= n_components <= most:
            raise LearningError(
                f"PCA needs a whole number of components from 1 to {most} for {n_points} vectors of "
                f"{dims} dimensions, not {n_components!r}"
            )
        mean = X.mean(axis=0)
        centred = X - mean
        _, singular, vt = np.linalg.svd(centred, full_matrices=False)
        components = vt[:n_components]
        signs = np.sign(components[np.arange(n_components), np.argmax(np.abs(components), axis=1)])
        components = components * np.where(signs == 0, 1.0, signs)[:, None]
        dof = max(n_points - 1, 1)
        variance = singular**2 / dof
        return cls(
            mean=mean,
            components=components,
            explained_variance=variance[:n_components],
            total_variance=float(variance.sum()),
        )

    @property
    def n_components(self) -> int:
        return int(self.components.shape[0])

    @property
    def explained_variance_ratio(self) -> np.ndarray:
        if self.total_variance <= 0:
            return np.zeros_like(self.explained_variance)
        return self.explained_variance / self.total_variance

    def project(self, X: np.ndarray) -> np.ndarray:
        """(N, n_components) float32 coordinates of the rows of ``X`` (or (n_components,)
        for a single vector)."""
        array = np.asarray(X, dtype=np.float64)
        single = array.ndim == 1
        if single:
            array = array[None, :]
        if array.ndim != 2 or array.shape[1] != self.mean.shape[0]:
            raise LearningError(
                f"PCA was fitted on {self.mean.shape[0]}-dimensional vectors, not shape {np.asarray(X).shape}"
            )
        projected = ((array - self.mean) @ self.components.T).astype(np.float32)
        return projected[0] if single else projected

    def reconstruct(self, projected: np.ndarray) -> np.ndarray:
        """Vectors in the original space from their coordinates."""
        return (np.asarray(projected, dtype=np.float64) @ self.components + self.mean).astype(np.float32)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "mean": self.mean,
            "components": self.components,
            "explained_variance": self.explained_variance,
            "total_variance": np.asarray(self.total_variance),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "PCAProjection":
        try:
            mean = np.asarray(arrays["mean"], dtype=np.float64)
            components = np.asarray(arrays["components"], dtype=np.float64)
            variance = np.asarray(arrays["explained_variance"], dtype=np.float64)
            total = float(np.asarray(arrays["total_variance"]))
        except KeyError as missing:
            raise LearningError(f"PCA arrays lack {missing}; the model folder is incomplete, rebuild it") from None
        if mean.ndim != 1 or components.ndim != 2 or components.shape[1] != mean.shape[0] or variance.shape != (components.shape[0],):
            raise LearningError(
                f"PCA arrays do not fit together (mean {mean.shape}, components {components.shape}, "
                f"variance {variance.shape}); the model folder is damaged, rebuild it"
            )
        return cls(mean=mean, components=components, explained_variance=variance, total_variance=total)
